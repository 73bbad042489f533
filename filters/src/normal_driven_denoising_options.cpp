/// \file normal_driven_denoising_options.cpp
/// \brief The checks of NormalDenoisingOptions and CreaseTargetOptions.
#include <locus/filters/normal_driven_denoising_options.h>

#include <string>

namespace locus {
namespace detail {

void
checkOptions(const CreaseTargetOptions& o, OptionCheck& check, const char* prefix)
{
  const std::string outer = check.setPrefix(check.prefix() + prefix);
  check.positive("support_scales", o.support_scales);
  check.atLeast("rounds", o.rounds, 0);
  check.inRange("margin", o.margin, 0.0, 1.0, true);
  check.nonNegative("gate", o.gate);
  check.nonNegative("quadric_gate", o.quadric_gate);
  check.inRange("line_share", o.line_share, 0.0, 1.0);
  check.positive("line_band", o.line_band);
  check.atLeast("zone_support", o.zone_support, 0);
  check.inRange("zone_angle", o.zone_angle, 0.0, 90.0);
  check.inRange("zone_margin", o.zone_margin, 0.0, 1.0, true);
  check.atLeast("zone_hops", o.zone_hops, 0);
  check.atLeast("points", o.points, 0);
  check.positive("points_noise", o.points_noise);
  check.positive("refine_scale", o.refine_scale);
  check.positive("wedge_band", o.wedge_band);
  check.inRange("wedge_share", o.wedge_share, 0.0, 1.0);
  check.atLeast("fan_points", o.fan_points, 0);
  check.atLeast("fan_points_max", o.fan_points_max, 0);
  check.nonNegative("snap_reach", o.snap_reach);
  check.nonNegative("snap_limit", o.snap_limit);
  check.inRange("min_turn", o.min_turn, 0.0, 180.0);
  check.setPrefix(outer);
}

void
checkOptions(const NormalDenoisingOptions& o, OptionCheck& check)
{
  check.positive("epsilon", o.epsilon);
  check.nonNegative("degenerate_area", o.degenerate_area);
  check.inRange("min_angle", o.min_angle, 0.0, 180.0);
  check.inRange("max_angle", o.max_angle, 0.0, 180.0);
  check.require(o.min_angle <= o.max_angle, "max_angle", o.max_angle, ">= min_angle");
  check.atLeast("max_iterations", o.max_iterations, 0);
  check.nonNegative("function_tolerance", o.function_tolerance);
  check.nonNegative("gradient_tolerance", o.gradient_tolerance);
  check.nonNegative("parameter_tolerance", o.parameter_tolerance);
  check.atLeast("lbfgs_rank", o.lbfgs_rank, 1);
  check.atLeast("outer_iterations", o.outer_iterations, 1);
  check.inRange("normal_gate", o.normal_gate, 0.0, 180.0);
  check.positive("tangent_bound", o.tangent_bound);
  check.nonNegative("normal_bound", o.normal_bound);
  check.nonNegative("noise_scale", o.noise_scale);
  check.atLeast("noise_neighbours", o.noise_neighbours, 0);
  check.nonNegative("spacing", o.spacing);
  checkOptions(o.crease_options, check, "crease_options.");
  checkOptions(o.curvature_options, check, "curvature_options.");
}

} // namespace detail
} // namespace locus
