/// \file morton_order.h
/// \brief Points in Morton (Z-curve) order: neighbouring work items touch the
/// same tree nodes and neighbours, which every per-point stage uses for speed
/// (the order never changes a per-point result).
/// \ingroup common
#pragma once

#include <pcl/common/point_tests.h>
#include <pcl/point_cloud.h>
#include <pcl/types.h>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace locus {
namespace detail {

/// The positions 0 .. count-1 sorted by the Morton code of `point(k)` (an
/// Eigen::Vector3f; 21 bits per axis over the finite bounding box; non-finite
/// points last; ties by position).
template <typename Point>
std::vector<std::size_t>
mortonOrderOf(std::size_t count, Point point)
{
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  for (std::size_t k = 0; k < count; ++k) {
    const Eigen::Vector3f p = point(k);
    if (!p.allFinite())
      continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d span = (hi - lo).cast<double>().cwiseMax(1e-30);
  const auto spread = [](std::uint64_t x) { // 21 bits -> every third bit
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffull;
    x = (x | x << 16) & 0x1f0000ff0000ffull;
    x = (x | x << 8) & 0x100f00f00f00f00full;
    x = (x | x << 4) & 0x10c30c30c30c30c3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
  };
  std::vector<std::pair<std::uint64_t, std::size_t>> keyed(count);
  for (std::size_t k = 0; k < count; ++k) {
    const Eigen::Vector3f p = point(k);
    std::uint64_t code = std::numeric_limits<std::uint64_t>::max();
    if (p.allFinite()) {
      const Eigen::Vector3d t =
          ((p - lo).template cast<double>().cwiseQuotient(span) * 2097151.0)
              .cwiseMax(0.0)
              .cwiseMin(2097151.0);
      code = spread(static_cast<std::uint64_t>(t.x())) |
             spread(static_cast<std::uint64_t>(t.y())) << 1 |
             spread(static_cast<std::uint64_t>(t.z())) << 2;
    }
    keyed[k] = {code, k};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::size_t> order(keyed.size());
  for (std::size_t k = 0; k < keyed.size(); ++k)
    order[k] = keyed[k].second;
  return order;
}

/// Positions of `indices` sorted by the Morton code of their points
/// (mortonOrderOf).
template <typename PointT>
std::vector<std::size_t>
mortonOrder(const pcl::PointCloud<PointT>& cloud, const pcl::Indices& indices)
{
  return mortonOrderOf(indices.size(), [&](std::size_t k) -> Eigen::Vector3f {
    const auto& p = cloud[static_cast<std::size_t>(indices[k])];
    if (!pcl::isXYZFinite(p))
      return Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    return p.getVector3fMap();
  });
}

/// The positions of `points` (double precision, rounded to float for the
/// code) in Morton order (mortonOrderOf).
inline std::vector<std::size_t>
mortonOrder(const std::vector<Eigen::Vector3d>& points)
{
  return mortonOrderOf(points.size(), [&](std::size_t k) -> Eigen::Vector3f {
    return points[k].cast<float>();
  });
}

} // namespace detail
} // namespace locus
