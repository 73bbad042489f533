// locus normals IN OUT and locus curvature IN OUT.
#include "app.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/common/point_types.h>
#include <locus/common/spacing.h>
#include <locus/features/normal_orientation.h>
#include <locus/features/robust_curvature_estimation.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

namespace locus {
namespace app {

void
registerNormals(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string input, output, mode{"mst"};
    int k{OrientedNormalsOptions{}.k};
    double radius{OrientedNormalsOptions{}.radius_h};
    std::vector<double> viewpoint;
    bool ascii{false};
    Common common;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "normals", "oriented PCA normals (minimum spanning tree, Hoppe et al. 1992)");
  cmd->add_option("IN", opt->input, "input cloud")->required();
  cmd->add_option("OUT", opt->output, "output cloud (.pcd .ply .xyz)")->required();
  cmd->add_option("--k", opt->k, "neighbours of the PCA and of the orientation graph")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000));
  cmd->add_option("--radius",
                  opt->radius,
                  "PCA over the neighbours within this many spacings h instead of k")
      ->capture_default_str();
  cmd->add_option("--mode",
                  opt->mode,
                  "mst: propagate along a minimum spanning tree, seeded at the highest "
                  "point pointing up (or facing --viewpoint); viewpoint: every normal "
                  "faces the viewpoint (the file's VIEWPOINT unless --viewpoint)")
      ->check(CLI::IsMember({"mst", "viewpoint"}))
      ->default_val("mst");
  cmd->add_option("--viewpoint", opt->viewpoint, "viewpoint X Y Z")->expected(3);
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      if (!(std::isfinite(opt->radius) && opt->radius >= 0.0))
        throw UsageError("--radius (radius_h) = " + std::to_string(opt->radius) +
                         ": must be finite and >= 0");
      io::CloudData data = readInput(opt->input, opt->common);
      requireMemory(
          opt->input, data.cloud->size(), "normals", opt->common.memory_limit_gb);
      const auto start = std::chrono::steady_clock::now();
      Progress progress(opt->common, "normals");
      OrientedNormalsOptions o;
      o.k = opt->k;
      o.radius_h = opt->radius;
      o.threads = static_cast<unsigned int>(opt->common.threads);
      o.mode = opt->mode == "viewpoint" ? NormalOrientationMode::Viewpoint
                                        : NormalOrientationMode::MinimumSpanningTree;
      if (opt->viewpoint.size() == 3) // given in the original frame
        o.viewpoint =
            (Eigen::Vector3d(opt->viewpoint[0], opt->viewpoint[1], opt->viewpoint[2]) -
             opt->common.shift)
                .cast<float>();
      pcl::PointCloud<pcl::PointNormal> out;
      if (!estimateOrientedNormals(*data.cloud, out, o))
        throw Error(opt->input + ": cannot estimate normals (too few valid points?)");
      progress.done();
      std::size_t failed = 0;
      for (const auto& p : out.points)
        failed += std::isfinite(p.normal_x) ? 0 : 1;
      std::string err;
      pcl::PCLPointCloud2 extra;
      io::dropFields(data.extra, {"curvature"}, extra);
      pcl::PointCloud<pcl::PointNormal> plain = out;
      const OutputGuard output_guard(opt->output); // its temporary file, if stopped
      if (!io::writeCloud(
              opt->output, plain, &extra, &err, !opt->ascii, opt->common.shift))
        throw Error(err);
      std::printf(
          "%s: %zu points with oriented normals (%zu could not be estimated)%s\n",
          opt->output.c_str(),
          out.size(),
          failed,
          data.has_normals ? "; the input's normals were replaced" : "");
      writeReport(
          opt->common,
          {{"command", "normals"},
           {"input", opt->input},
           {"output", opt->output},
           {"points", out.size()},
           {"not_estimated", failed},
           {"success", true},
           {"cancelled", false},
           {"k", opt->k},
           {"mode", opt->mode},
           {"options",
            {{"k", o.k},
             {"radius_h", o.radius_h},
             {"mode", opt->mode},
             {"viewpoint",
              o.viewpoint ? nlohmann::json::array(
                                {o.viewpoint->x(), o.viewpoint->y(), o.viewpoint->z()})
                          : nlohmann::json()}}},
           {"seconds", secondsSince(start)}});
    };
  });
}

void
ensureNormals(io::CloudData& data, const Common& common, const std::string& input)
{
  std::size_t bad = 0;
  if (data.has_normals)
    for (const auto& p : data.cloud->points) {
      const float n2 =
          p.normal_x * p.normal_x + p.normal_y * p.normal_y + p.normal_z * p.normal_z;
      bad += (std::isfinite(n2) && n2 > 1e-12f) ? 0 : 1;
    }
  if (data.has_normals && bad == 0)
    return;
  if (data.has_normals && !common.quiet)
    std::fprintf(stderr,
                 "locus: %s: %zu points have zero or non-finite normals: they are not "
                 "estimated\n",
                 input.c_str(),
                 bad);
  if (data.has_normals)
    return;
  OrientedNormalsOptions o;
  if (!common.quiet)
    std::fprintf(stderr,
                 "locus: %s has no normals: estimating oriented PCA normals (k = %d)\n",
                 input.c_str(),
                 o.k);
  o.threads = static_cast<unsigned int>(common.threads);
  pcl::PointCloud<pcl::PointNormal> out;
  if (!estimateOrientedNormals(*data.cloud, out, o))
    throw Error(input + ": cannot estimate normals (too few valid points?)");
  *data.cloud = out;
  data.has_normals = true;
}

namespace {

/// The umbilic rule and its settings (RobustCurvatureOptions).
void
addUmbilicOptions(CLI::App& cmd, RobustCurvatureOptions& o)
{
  const std::map<std::string, UmbilicRule> rules = {
      {"significance", UmbilicRule::Significance},
      {"ratio", UmbilicRule::Ratio},
      {"none", UmbilicRule::None}};
  cmd.add_option("--umbilic-rule",
                 o.umbilic_rule,
                 "significance (default: the anisotropy tested against the fit's "
                 "error), ratio (the paper's k2/k1 > ratio or flat below c/h) or "
                 "none (no umbilic or flat flag and no covariance: faster)")
      ->transform(CLI::CheckedTransformer(rules, CLI::ignore_case));
  cmd.add_option("--umbilic-confidence",
                 o.umbilic_confidence,
                 "significance rule: umbilic unless the anisotropy is significant at "
                 "this confidence")
      ->capture_default_str();
  cmd.add_option("--flat-confidence",
                 o.flat_confidence,
                 "significance rule: flat unless the curvature is significant at this "
                 "confidence")
      ->capture_default_str();
  cmd.add_option("--umbilic-floor",
                 o.umbilic_floor,
                 "significance rule: umbilic when k1 - k2 <= this times max |k|")
      ->capture_default_str();
  cmd.add_option("--umbilic-max",
                 o.umbilic_max_factor,
                 "significance rule: test again over regions up to this many h_i "
                 "(0 = the operating region only)")
      ->capture_default_str();
  cmd.add_option(
         "--umbilic-ratio", o.umbilic_ratio, "ratio rule: the min/max |k| ratio")
      ->capture_default_str();
  cmd.add_option("--flat-curvature",
                 o.flat_curvature,
                 "ratio rule: flat when max |k| < this / h")
      ->capture_default_str();
}

} // namespace

namespace {

struct CurvatureCommandOptions
{
  std::string input, output;
  bool two_row{false}, ascii{false};
  RobustCurvatureOptions stage; ///< the defaults are the estimator's
  std::string scale{RobustCurvatureOptions().select_scale ? "select" : "fixed"};
  Common common;
};

/// The action of `locus curvature` (registered below).
void
runCurvature(const std::shared_ptr<CurvatureCommandOptions>& opt)
{
  applyCommon(opt->common);
  if (opt->two_row)
    opt->stage.sample_equation = SampleEquation::TwoRowSymmetric;
  opt->stage.select_scale = opt->scale == "select";
  detail::OptionCheck check("curvature");
  detail::checkOptions(opt->stage, check);
  requireValid(check,
               {{"passes", "--passes"},
                {"candidates", "--candidates"},
                {"region_factor", "--region"},
                {"boundary_radius", "--boundary-radius"},
                {"scale_min_factor", "--scale-min"},
                {"scale_max_factor", "--scale-max"},
                {"first_order", "--first-order"},
                {"first_order_threshold", "--first-order-threshold"},
                {"tolerance", "--tolerance"},
                {"spacing", "--spacing"},
                {"max_opposed_normals", "--max-opposed-normals"},
                {"umbilic_confidence", "--umbilic-confidence"},
                {"flat_confidence", "--flat-confidence"},
                {"umbilic_floor", "--umbilic-floor"},
                {"umbilic_max_factor", "--umbilic-max"},
                {"umbilic_ratio", "--umbilic-ratio"},
                {"flat_curvature", "--flat-curvature"}});
  requireCloudOutput(opt->output);
  io::CloudData data = readInput(opt->input, opt->common);
  requireMemory(
      opt->input, data.cloud->size(), "curvature", opt->common.memory_limit_gb);
  const TileContext tile =
      loadTileContext(opt->common.manifest, opt->input, data.shift);
  applyTile(tile, opt->stage);
  const auto start = std::chrono::steady_clock::now();
  ensureNormals(data, opt->common, opt->input);
  Progress progress(opt->common, "curvature");
  pcl::PointCloud<PointCurvature> out;
  CurvatureReport report;
  {
    // The estimator, with its model and search tree, goes before the output
    // is converted and written (the peak memory of a large cloud).
    RobustCurvatureEstimation<pcl::PointNormal, pcl::PointNormal, PointCurvature> est(
        static_cast<unsigned int>(opt->common.threads));
    est.setInputCloud(data.cloud);
    est.setInputNormals(data.cloud);
    est.setOptions(opt->stage);
    est.setProgressCallback(progress.callback());
    est.compute(out);
    report = est.getReport();
  }
  if (!report.success || out.size() != data.cloud->size())
    throw Error(opt->input + ": curvature estimation failed: " + report.message);
  progress.done();
  out.width = data.cloud->width;
  out.height = data.cloud->height;
  out.sensor_origin_ = data.cloud->sensor_origin_;
  out.sensor_orientation_ = data.cloud->sensor_orientation_;
  std::string err;
  const OutputGuard output_guard(opt->output); // its temporary file, if stopped
  if (!io::writeCloud(
          opt->output, out, &data.extra, &err, !opt->ascii, opt->common.shift))
    throw Error(err);
  const double seconds = secondsSince(start);
  std::printf("%s: %zu points, %zu estimated, %zu boundary, %zu umbilic, %zu flat "
              "(%.2f s)\n",
              opt->output.c_str(),
              report.points,
              report.estimated,
              report.boundary,
              report.umbilic,
              report.flat,
              seconds);
  nlohmann::json json = toJson(report);
  json.update({{"command", "curvature"},
               {"input", opt->input},
               {"output", opt->output},
               {"options", toJson(opt->stage)},
               {"tile", toJson(tile)},
               {"seconds", seconds}});
  writeReport(opt->common, json);
}

} // namespace

void
registerCurvature(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<CurvatureCommandOptions>();
  RobustCurvatureOptions& o = opt->stage;
  CLI::App* cmd = root.add_subcommand(
      "curvature",
      "robust curvature (IRLS with Geman-McClure weights, Kalogerakis et al.)");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option(
         "OUT",
         opt->output,
         "output cloud (.pcd .ply .xyz): x y z normal k1 k2 d1 d2 confidence flags "
         "aniso_sigma scale")
      ->required();
  cmd->add_flag("--corrected-normals",
                o.output_corrected_normals,
                "write the robustly corrected normals instead of the input ones");
  cmd->add_option(
         "--passes", o.passes, "re-estimate on the corrected normals N-1 times")
      ->capture_default_str();
  cmd->add_option(
         "--candidates", o.candidates, "k-NN candidates of the minimum neighbourhood")
      ->capture_default_str();
  cmd->add_option("--region", o.region_factor, "operating region radius in h_i")
      ->capture_default_str();
  cmd->add_option("--boundary-radius",
                  o.boundary_radius,
                  "sector-emptiness radius of the boundary test, in h")
      ->capture_default_str();
  cmd->add_option("--scale",
                  opt->scale,
                  "operating region: 'select' (per point, from --scale-min to "
                  "--scale-max h_i) or 'fixed' (the paper's --region h_i)")
      ->check(CLI::IsMember({"select", "fixed"}))
      ->capture_default_str();
  cmd->add_option("--scale-min",
                  o.scale_min_factor,
                  "smallest region of the per-point scale, in h_i")
      ->capture_default_str();
  cmd->add_option("--scale-max",
                  o.scale_max_factor,
                  "largest region of the per-point scale, in h_i")
      ->capture_default_str();
  cmd->add_option("--max-pairs",
                  o.max_pairs,
                  "at most this many pairs per operating region (0 = all)")
      ->capture_default_str();
  cmd->add_option("--tolerance",
                  o.tolerance,
                  "IRLS tolerance (relative change of the shape operator)")
      ->capture_default_str();
  cmd->add_option("--spacing", o.spacing, "the spacing h (0 = computed)")
      ->capture_default_str();
  cmd->add_option("--max-opposed-normals",
                  o.max_opposed_normals,
                  "refuse input normals with more than this fraction of neighbour "
                  "pairs opposed (not consistently oriented; 1 = no check)")
      ->capture_default_str();
  addUmbilicOptions(*cmd, o);
  cmd->add_flag(
      "--two-row",
      opt->two_row,
      "the symmetric two-row sample equation instead of the paper's three rows");
  cmd->add_flag("--first-order",
                opt->stage.first_order,
                "the tensor varies linearly over the region (each pair at its "
                "midpoint), kept where it differs significantly from the constant "
                "one: less bias where the curvature varies; not with --scale select or "
                "--two-row");
  cmd->add_option("--first-order-threshold",
                  o.first_order_threshold,
                  "with --first-order: the Wald statistic above which the first-order "
                  "estimate is kept (0 = everywhere)")
      ->capture_default_str();
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  addManifestOption(*cmd, opt->common.manifest);
  cmd->callback([opt, &action]() { action = [opt]() { runCurvature(opt); }; });
}

} // namespace app
} // namespace locus
