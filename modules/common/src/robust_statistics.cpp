/// \file robust_statistics.cpp
/// \brief The chi-square distribution and quantiles of the significance tests.
#include <locus/common/robust_statistics.h>

#include <cmath>
#include <limits>

namespace locus {
namespace detail {

double
chiSquareCdf(double x, int dof)
{
  if (!(x > 0.0))
    return 0.0;
  if (std::isinf(x))
    return 1.0;
  switch (dof) {
  case 1:
    return std::erf(std::sqrt(0.5 * x));
  case 2:
    return -std::expm1(-0.5 * x);
  case 3:
    return std::erf(std::sqrt(0.5 * x)) - std::sqrt(2.0 * x / kPi) * std::exp(-0.5 * x);
  default:
    return std::numeric_limits<double>::quiet_NaN();
  }
}

double
chiSquareQuantile(double p, int dof)
{
  if (!(p > 0.0 && p < 1.0) || dof < 1 || dof > 3)
    return std::numeric_limits<double>::quiet_NaN();
  if (dof == 2)
    return -2.0 * std::log1p(-p);
  // The distribution function is increasing: bisect on [0, hi] with hi past p.
  double lo = 0.0, hi = 1.0;
  while (chiSquareCdf(hi, dof) < p)
    hi *= 2.0;
  for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (chiSquareCdf(mid, dof) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

} // namespace detail
} // namespace locus
