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
  check.atLeast("max_iterations", o.max_iterations, 1);
  check.nonNegative("tolerance", o.tolerance);
  check.positive("trim", o.trim);
  check.nonNegative("sigma_floor", o.sigma_floor);
  check.positive("geometric_floor", o.geometric_floor);
  check.inRange("umbilic_ratio", o.umbilic_ratio, 0.0, 1.0);
  check.nonNegative("flat_curvature", o.flat_curvature);
  check.positive("adaptive_max_factor", o.adaptive_max_factor);
  check.require(o.adaptive_growth > 1.0 && o.adaptive_growth < 1e6,
                "adaptive_growth",
                o.adaptive_growth,
                "> 1");
  check.nonNegative("adaptive_threshold", o.adaptive_threshold);
  check.atLeast("passes", o.passes, 1);
  check.nonNegative("spacing", o.spacing);
  check.setPrefix(outer);
}

} // namespace detail
} // namespace locus
