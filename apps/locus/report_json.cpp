#include "report_json.h"

#include "app.h"

namespace locus {
namespace app {

nlohmann::json
toJson(const StageStatus& s)
{
  nlohmann::json j = {
      {"success", s.success}, {"cancelled", s.cancelled}, {"seconds", s.seconds}};
  if (!s.message.empty())
    j["message"] = s.message;
  return j;
}

nlohmann::json
toJson(const CurvatureReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  j.update({{"points", r.points},
            {"estimated", r.estimated},
            {"not_estimated", r.not_estimated},
            {"boundary", r.boundary},
            {"umbilic", r.umbilic},
            {"flat", r.flat},
            {"umbilic_settled", r.umbilic_settled},
            {"passes", r.passes},
            {"candidates", r.candidates},
            {"spacing", r.spacing},
            {"opposed_normals", r.opposed_normals},
            {"points_per_second",
             r.seconds > 0 ? static_cast<double>(r.points) / r.seconds : 0.0}});
  return j;
}

nlohmann::json
toJson(const IRLSOutlierReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  j.update({{"input_points", r.input_points},
            {"removed", r.removed},
            {"non_finite", r.non_finite},
            {"voted_out", r.voted_out},
            {"isolated_boundary", r.isolated_boundary},
            {"unsupported", r.unsupported},
            {"small_components", r.small_components},
            {"components_removed", r.components_removed},
            {"iterations", r.iterations},
            {"estimations", r.estimations},
            {"converged", r.converged},
            {"spacing", r.spacing}});
  return j;
}

nlohmann::json
toJson(const DenoisingReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  j.update({{"points", r.points},
            {"fixed_points", r.fixed_points},
            {"triangles", r.triangles},
            {"retargeted", r.retargeted},
            {"edge_points", r.edge_points},
            {"crease_zone_points", r.zone_points},
            {"noise_scale", r.noise_scale},
            {"spacing", r.spacing},
            {"initial_energy", r.initial_energy},
            {"final_energy", r.final_energy},
            {"iterations", r.iterations},
            {"outer_iterations", r.outer_iterations},
            {"solver_summary", r.solver_summary}});
  return j;
}

nlohmann::json
toJson(const DirectionFieldReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  j.update({{"points", r.points},
            {"umbilic_points", r.umbilic_points},
            {"umbilic_regions", r.umbilic_regions},
            {"singularity_count", r.singularities},
            {"singularity_count_before_smoothing", r.singularities_before},
            {"index_sum", r.index_sum},
            {"smoothed", r.smoothed},
            {"initial_energy", r.initial_energy},
            {"final_energy", r.final_energy},
            {"iterations", r.iterations},
            {"solver_summary", r.solver_summary}});
  return j;
}

nlohmann::json
toJson(const CurvatureLineTracerReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  nlohmann::json stops = nlohmann::json::object();
  for (std::size_t k = 0; k < r.stops.size(); ++k)
    if (r.stops[k] > 0)
      stops[toString(static_cast<LineStop>(k))] = r.stops[k];
  j.update({{"points", r.points},
            {"lines", r.lines},
            {"lines_per_family", {r.lines_per_family[0], r.lines_per_family[1]}},
            {"closed_lines", r.closed_lines},
            {"samples", r.samples},
            {"total_length", r.total_length},
            {"steps", r.steps},
            {"retries", r.retries},
            {"lop_iterations", r.lop_iterations},
            {"stops", stops},
            {"coverage", {r.coverage[0], r.coverage[1]}},
            {"seeds_tried", r.seeds_tried},
            {"seeds_used", r.seeds_used},
            {"field_computed", r.field_computed},
            {"umbilic_regions", r.umbilic_regions},
            {"regions_crossed", r.regions_crossed},
            {"singularities", r.singularities},
            {"spacing", r.spacing},
            {"curvature_75", r.curvature_75},
            {"field_seconds", r.field_seconds},
            {"cells_seconds", r.cells_seconds},
            {"trace_seconds", r.trace_seconds}});
  return j;
}

nlohmann::json
toJson(const PipelineReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  j.update({{"input_points", r.input_points},
            {"normals_estimated", r.normals_estimated},
            {"outliers_removed", r.outliers_removed},
            {"output_points", r.output_points},
            {"normals_seconds", r.normals_seconds},
            {"outliers_seconds", r.outliers_seconds},
            {"denoising_seconds", r.denoising_seconds},
            {"field_seconds", r.field_seconds},
            {"outlier_removal", toJson(r.outliers)},
            {"denoising", toJson(r.denoising)},
            {"direction_field", toJson(r.field)}});
  return j;
}

nlohmann::json
toJson(const CurvatureLineTracerOptions& o)
{
  return {{"step_fraction", o.step_fraction},
          {"step_tolerance", o.step_tolerance},
          {"second_order", o.second_order},
          {"step_retries", o.step_retries},
          {"min_step_fraction", o.min_step_fraction},
          {"lop_iterations", o.lop_iterations},
          {"kernel_width", o.kernel_width},
          {"line_tolerance", o.line_tolerance},
          {"min_separation", o.min_separation},
          {"max_separation", o.max_separation},
          {"spacing", o.spacing},
          {"stop_fraction", o.stop_fraction},
          {"max_turn", o.max_turn},
          {"crease_angle", o.crease_angle},
          {"max_gap", o.max_gap},
          {"stop_at_boundary", o.stop_at_boundary},
          {"max_length", o.max_length},
          {"max_steps", o.max_steps},
          {"seed_fraction", o.seed_fraction},
          {"max_lines", o.max_lines},
          {"seed_region_radius", o.seed_region_radius},
          {"cross_smoothed_regions", o.cross_smoothed_regions},
          {"singularity_radius", o.singularity_radius},
          {"singular_region_reach", o.singular_region_reach},
          {"spacing_turn", o.spacing_turn},
          {"min_spacing", o.min_spacing},
          {"direction_options", toJson(o.direction_options)}};
}

nlohmann::json
toJson(const PipelineOptions& o)
{
  return {{"remove_outliers", o.remove_outliers},
          {"denoise", o.denoise},
          {"normal_k", o.normal_options.k},
          {"outlier_options", toJson(o.outlier_options)},
          {"denoising_options", toJson(o.denoising_options)},
          {"direction_options", toJson(o.direction_options)}};
}

nlohmann::json
toJson(const RobustCurvatureOptions& o)
{
  return {{"candidates", o.candidates},
          {"boundary_radius", o.boundary_radius},
          {"region_factor", o.region_factor},
          {"sample_equation",
           o.sample_equation == SampleEquation::ThreeRow ? "three-row" : "two-row"},
          {"max_iterations", o.max_iterations},
          {"tolerance", o.tolerance},
          {"trim", o.trim},
          {"sigma_floor", o.sigma_floor},
          {"geometric_floor", o.geometric_floor},
          {"umbilic_rule",
           o.umbilic_rule == UmbilicRule::Significance ? "significance"
           : o.umbilic_rule == UmbilicRule::Ratio      ? "ratio"
                                                       : "none"},
          {"umbilic_confidence", o.umbilic_confidence},
          {"flat_confidence", o.flat_confidence},
          {"umbilic_floor", o.umbilic_floor},
          {"covariance_inflation", o.covariance_inflation},
          {"umbilic_max_factor", o.umbilic_max_factor},
          {"umbilic_growth", o.umbilic_growth},
          {"umbilic_min_component", o.umbilic_min_component},
          {"umbilic_ratio", o.umbilic_ratio},
          {"flat_curvature", o.flat_curvature},
          {"max_pairs", o.max_pairs},
          {"select_scale", o.select_scale},
          {"first_order", o.first_order},
          {"first_order_threshold", o.first_order_threshold},
          {"scale_min_factor", o.scale_min_factor},
          {"scale_max_factor", o.scale_max_factor},
          {"scale_count", o.scale_count},
          {"scale_threshold", o.scale_threshold},
          {"scale_difference_floor", o.scale_difference_floor},
          {"warm_start", o.warm_start},
          {"passes", o.passes},
          {"spacing", o.spacing},
          {"max_opposed_normals", o.max_opposed_normals},
          {"output_corrected_normals", o.output_corrected_normals}};
}

nlohmann::json
toJson(const IRLSOutlierOptions& o)
{
  return {
      {"vote_fraction", o.vote_fraction},
      {"vote_scope", o.vote_scope == OutlierVoteScope::Mutual ? "mutual" : "used"},
      {"weighted_votes", o.weighted_votes},
      {"max_voter_scale", o.max_voter_scale},
      {"weight_threshold", o.weight_threshold},
      {"normal_tolerance", o.normal_tolerance},
      {"acceptance",
       o.acceptance == OutlierAcceptance::Weight   ? "weight"
       : o.acceptance == OutlierAcceptance::Height ? "height"
                                                   : "weight-and-height"},
      {"height_band", o.height_band},
      {"height_floor", o.height_floor},
      {"isolated_minimum_neighbourhood", o.isolated_minimum_neighbourhood},
      {"isolation_radius", o.isolation_radius},
      {"remove_unsupported", o.remove_unsupported},
      {"component_removal", o.component_removal},
      {"min_component_points", o.min_component_points},
      {"min_component_fraction", o.min_component_fraction},
      {"component_distance", o.component_distance},
      {"component_edges",
       o.component_edges == OutlierComponentEdges::Accepted ? "accepted" : "mutual"},
      {"spacing", o.spacing},
      {"max_iterations", o.max_iterations},
      {"compute_survivor_model", o.compute_survivor_model},
      {"curvature_options", toJson(o.curvature_options)}};
}

nlohmann::json
toJson(const CreaseTargetOptions& o)
{
  return {{"support_scales", o.support_scales},
          {"rounds", o.rounds},
          {"margin", o.margin},
          {"gate", o.gate},
          {"quadric_gate", o.quadric_gate},
          {"line_share", o.line_share},
          {"line_band", o.line_band},
          {"zones", o.zones},
          {"zone_support", o.zone_support},
          {"zone_angle", o.zone_angle},
          {"zone_margin", o.zone_margin},
          {"zone_hops", o.zone_hops},
          {"points", o.points},
          {"points_noise", o.points_noise},
          {"anchor", o.anchor},
          {"refine", o.refine},
          {"refine_scale", o.refine_scale},
          {"wedge", o.wedge},
          {"wedge_band", o.wedge_band},
          {"wedge_share", o.wedge_share},
          {"two_face", o.two_face},
          {"fan_points", o.fan_points},
          {"fan_grows", o.fan_grows},
          {"fan_points_max", o.fan_points_max},
          {"snap", o.snap},
          {"snap_reach", o.snap_reach},
          {"snap_limit", o.snap_limit},
          {"min_turn", o.min_turn},
          {"input_candidates", o.input_candidates}};
}

nlohmann::json
toJson(const NormalDenoisingOptions& o)
{
  return {{"epsilon", o.epsilon},
          {"degenerate_area", o.degenerate_area},
          {"min_angle", o.min_angle},
          {"max_angle", o.max_angle},
          {"max_iterations", o.max_iterations},
          {"function_tolerance", o.function_tolerance},
          {"gradient_tolerance", o.gradient_tolerance},
          {"parameter_tolerance", o.parameter_tolerance},
          {"lbfgs_rank", o.lbfgs_rank},
          {"outer_iterations", o.outer_iterations},
          {"use_fit_weights", o.use_fit_weights},
          {"normal_gate", o.normal_gate},
          {"motion",
           o.motion == DenoisingMotion::Free          ? "free"
           : o.motion == DenoisingMotion::AlongNormal ? "along-normal"
                                                      : "bounded"},
          {"tangent_bound", o.tangent_bound},
          {"normal_bound", o.normal_bound},
          {"crease_targets", o.crease_targets},
          {"crease_options", toJson(o.crease_options)},
          {"noise_scale", o.noise_scale},
          {"transport_targets", o.transport_targets},
          {"noise_neighbours", o.noise_neighbours},
          {"spacing", o.spacing},
          {"curvature_options", toJson(o.curvature_options)}};
}

nlohmann::json
toJson(const DirectionFieldOptions& o)
{
  return {{"min_region_size", o.min_region_size},
          {"region_normal_angle", o.region_normal_angle},
          {"degenerate_ratio", o.degenerate_ratio},
          {"boundary_agreement", o.boundary_agreement},
          {"smoothing", o.smoothing},
          {"anisotropy_clamp", o.anisotropy_clamp},
          {"max_iterations", o.max_iterations},
          {"function_tolerance", o.function_tolerance},
          {"gradient_tolerance", o.gradient_tolerance},
          {"parameter_tolerance", o.parameter_tolerance},
          {"lbfgs_rank", o.lbfgs_rank},
          {"curvature_options", toJson(o.curvature_options)}};
}

void
requireValid(const detail::OptionCheck& check, std::initializer_list<FlagName> flags)
{
  if (check.ok())
    return;
  // The checks say "option FIELD = VALUE: must be ...".
  std::string message = check.message();
  const std::string prefix = "option ";
  const auto eq = message.find(" = ");
  if (message.rfind(prefix, 0) == 0 && eq != std::string::npos) {
    const std::string field = message.substr(prefix.size(), eq - prefix.size());
    for (const FlagName& f : flags)
      if (field == f.field)
        throw UsageError(std::string(f.flag) + " (" + field + ")" + message.substr(eq));
  }
  throw UsageError(message);
}

nlohmann::json
toJson(const CurvatureQuadMesherReport& r)
{
  nlohmann::json j = toJson(static_cast<const StageStatus&>(r));
  nlohmann::json holes = nlohmann::json::array();
  for (const QuadMeshHole& h : r.holes)
    holes.push_back({{"degree", h.degree},
                     {"length", h.length},
                     {"centre", {h.centre.x(), h.centre.y(), h.centre.z()}},
                     {"scan_boundary", h.scan_boundary}});
  j.update({{"points", r.points},
            {"lines", r.lines},
            {"lines_traced", r.lines_traced},
            {"crossings", r.crossings},
            {"snapped_ends", r.snapped_ends},
            {"merged_crossings", r.merged_crossings},
            {"trimmed_ends", r.trimmed_ends},
            {"pruned_edges", r.pruned_edges},
            {"vertices", r.vertices},
            {"edges", r.edges},
            {"faces", r.faces},
            {"faces_by_degree",
             {{"3", r.faces_by_degree[0]},
              {"4", r.faces_by_degree[1]},
              {"5", r.faces_by_degree[2]},
              {"more", r.faces_by_degree[3]}}},
            {"quad_ratio", r.quad_ratio},
            {"interior_vertices", r.interior_vertices},
            {"irregular_vertices", r.irregular_vertices},
            {"boundary_loops", r.boundary_loops},
            {"holes", holes},
            {"filled_gaps", r.filled_gaps},
            {"split_vertices", r.split_vertices},
            {"dropped_faces", r.dropped_faces},
            {"non_manifold_edges", r.non_manifold_edges},
            {"euler_characteristic", r.euler_characteristic},
            {"output_faces", r.output_faces},
            {"lines_seconds", r.lines_seconds},
            {"crossings_seconds", r.crossings_seconds},
            {"mesh_seconds", r.mesh_seconds},
            {"output_seconds", r.output_seconds}});
  return j;
}

nlohmann::json
toJson(const CurvatureQuadMesherOptions& o)
{
  return {{"merge_radius", o.merge_radius},
          {"max_crossing_gap", o.max_crossing_gap},
          {"snap_distance", o.snap_distance},
          {"normal_angle", o.normal_angle},
          {"max_face_degree", o.max_face_degree},
          {"fill_gaps", o.fill_gaps},
          {"max_gap_degree", o.max_gap_degree},
          {"max_gap_perimeter", o.max_gap_perimeter},
          {"triangulate", o.triangulate},
          {"line_options", toJson(o.line_options)}};
}

} // namespace app
} // namespace locus
