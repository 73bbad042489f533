/// \file robust_curvature_options.cpp
/// \brief The checks of RobustCurvatureOptions.
#include <locus/features/robust_curvature_options.h>

#include <string>

namespace locus {
namespace detail {

void
checkOptions(const RobustCurvatureOptions& o, OptionCheck& check, const char* prefix)
{
  const std::string p(prefix);
  const auto name = [&p](const char* field) {
    thread_local std::string text;
    text = p + field;
    return text.c_str();
  };
  check.atLeast(name("candidates"), o.candidates, 3);
  check.positive(name("boundary_radius"), o.boundary_radius);
  check.positive(name("region_factor"), o.region_factor);
  check.atLeast(name("max_iterations"), o.max_iterations, 1);
  check.nonNegative(name("tolerance"), o.tolerance);
  check.positive(name("trim"), o.trim);
  check.nonNegative(name("sigma_floor"), o.sigma_floor);
  check.positive(name("geometric_floor"), o.geometric_floor);
  check.inRange(name("umbilic_ratio"), o.umbilic_ratio, 0.0, 1.0);
  check.nonNegative(name("flat_curvature"), o.flat_curvature);
  check.positive(name("adaptive_max_factor"), o.adaptive_max_factor);
  check.require(o.adaptive_growth > 1.0 && o.adaptive_growth < 1e6,
                name("adaptive_growth"),
                o.adaptive_growth,
                "> 1");
  check.nonNegative(name("adaptive_threshold"), o.adaptive_threshold);
  check.atLeast(name("passes"), o.passes, 1);
  check.nonNegative(name("spacing"), o.spacing);
}

} // namespace detail
} // namespace locus
