/// \file point_tests.h
/// \brief Which points a stage can use.
/// \ingroup common
#pragma once

#include <cmath>

namespace locus {

/// \brief Finite xyz and a finite, non-zero normal: the test every stage
/// applies before it uses a point (the estimator's own test of a usable normal).
template <typename PointT>
inline bool
hasValidPointAndNormal(const PointT& p)
{
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
    return false;
  const double n2 = static_cast<double>(p.normal_x) * p.normal_x +
                    static_cast<double>(p.normal_y) * p.normal_y +
                    static_cast<double>(p.normal_z) * p.normal_z;
  return std::isfinite(n2) && n2 > 1e-24;
}

} // namespace locus
