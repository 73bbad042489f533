/// \file robust_curvature_options.cpp
/// \brief The checks of RobustCurvatureOptions.
#include <locus/features/robust_curvature_options.h>

#include <string>

namespace locus {
namespace detail {

void
checkOptions(const RobustCurvatureOptions& o, OptionCheck& check, const char* prefix)
{
  const std::string outer = check.setPrefix(check.prefix() + prefix);
  check.atLeast("candidates", o.candidates, 3);
  check.positive("boundary_radius", o.boundary_radius);
  check.positive("region_factor", o.region_factor);
  check.inRange("max_opposed_normals", o.max_opposed_normals, 0.0, 1.0);
  check.atLeast("max_iterations", o.max_iterations, 1);
  check.nonNegative("tolerance", o.tolerance);
  check.positive("trim", o.trim);
  check.nonNegative("sigma_floor", o.sigma_floor);
  check.positive("geometric_floor", o.geometric_floor);
  check.require(o.umbilic_rule == UmbilicRule::Significance ||
                    o.umbilic_rule == UmbilicRule::Ratio ||
                    o.umbilic_rule == UmbilicRule::None,
                "umbilic_rule",
                static_cast<int>(o.umbilic_rule),
                "Significance, Ratio or None");
  check.require(o.umbilic_confidence > 0.0 && o.umbilic_confidence < 1.0,
                "umbilic_confidence",
                o.umbilic_confidence,
                "in (0, 1)");
  check.inRange("umbilic_floor", o.umbilic_floor, 0.0, 1.0);
  check.require(o.flat_confidence > 0.0 && o.flat_confidence < 1.0,
                "flat_confidence",
                o.flat_confidence,
                "in (0, 1)");
  check.positive("covariance_inflation", o.covariance_inflation);
  check.nonNegative("umbilic_max_factor", o.umbilic_max_factor);
  check.require(o.umbilic_growth > 1.0 && o.umbilic_growth < 1e6,
                "umbilic_growth",
                o.umbilic_growth,
                "> 1");
  check.inRange("umbilic_ratio", o.umbilic_ratio, 0.0, 1.0);
  check.nonNegative("flat_curvature", o.flat_curvature);
  check.require(o.scale_min_factor > 0.0 && o.scale_min_factor < 1e3,
                "scale_min_factor",
                o.scale_min_factor,
                "in (0, 1000)");
  check.require(o.scale_max_factor >= o.scale_min_factor && o.scale_max_factor < 1e3,
                "scale_max_factor",
                o.scale_max_factor,
                "at least scale_min_factor and below 1000");
  check.require(o.scale_count >= 1 && o.scale_count <= 16,
                "scale_count",
                o.scale_count,
                "in [1, 16]");
  check.positive("scale_threshold", o.scale_threshold);
  check.atLeast("scale_select_passes", o.scale_select_passes, 1);
  check.nonNegative("scale_difference_floor", o.scale_difference_floor);
  check.require(!o.first_order ||
                    (o.sample_equation == SampleEquation::ThreeRow && !o.select_scale),
                "first_order",
                o.first_order,
                "off with the two-row sample equation or select_scale");
  check.nonNegative("first_order_threshold", o.first_order_threshold);
  check.atLeast("passes", o.passes, 1);
  check.nonNegative("spacing", o.spacing);
  check.setPrefix(outer);
}

} // namespace detail
} // namespace locus
