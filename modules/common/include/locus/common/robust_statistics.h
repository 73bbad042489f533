/// \file robust_statistics.h
/// \brief The robust statistics every stage shares: one median, one quantile,
/// one pi.
/// \ingroup common
#pragma once

#include <locus/common/export.h>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace locus {

/// Pi, once for the library.
constexpr double kPi = 3.14159265358979323846;

namespace detail {

/// \brief The median of `values` by selection (reorders them): the middle
/// value of an odd count, the mean of the two middle values of an even count,
/// 0 for none.
template <typename T>
T
median(std::vector<T>& values)
{
  if (values.empty())
    return T(0);
  const std::size_t mid = values.size() / 2;
  const auto at = values.begin() + static_cast<std::ptrdiff_t>(mid);
  std::nth_element(values.begin(), at, values.end());
  const T hi = *at;
  if (values.size() % 2)
    return hi;
  const T lo = *std::max_element(values.begin(), at);
  return T(0.5) * (lo + hi);
}

/// \brief The value of rank `min(n - 1, floor(q n))` of the `n` values by
/// selection (reorders them; `q` in [0, 1]), 0 for none: the lower quartile is
/// `q = 0.25`.
template <typename T>
T
quantile(std::vector<T>& values, double q)
{
  if (values.empty())
    return T(0);
  const auto r = std::min(values.size() - 1,
                          static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) *
                                                   static_cast<double>(values.size())));
  const auto at = values.begin() + static_cast<std::ptrdiff_t>(r);
  std::nth_element(values.begin(), at, values.end());
  return *at;
}

/// \brief The chi-square distribution function with `dof` degrees of
/// freedom (1, 2 or 3, the cases LOCUS tests: closed forms), at `x >= 0`.
LOCUS_EXPORTS double chiSquareCdf(double x, int dof);

/// \brief The chi-square quantile of probability `p` in (0, 1) with `dof` in
/// {1, 2, 3} degrees of freedom (closed form for 2, bisection otherwise;
/// relative accuracy 1e-12).
LOCUS_EXPORTS double chiSquareQuantile(double p, int dof);

} // namespace detail
} // namespace locus
