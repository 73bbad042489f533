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

/// Positions of `indices` sorted by the Morton code of their points (21 bits
/// per axis over the finite bounding box; non-finite points last; ties by
/// position).
template <typename PointT>
std::vector<std::size_t>
mortonOrder(const pcl::PointCloud<PointT>& cloud, const pcl::Indices& indices)
{
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = -lo;
  for (const auto i : indices) {
    const auto& p = cloud[static_cast<std::size_t>(i)];
    if (!pcl::isXYZFinite(p))
      continue;
    lo = lo.cwiseMin(p.getVector3fMap());
    hi = hi.cwiseMax(p.getVector3fMap());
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
  std::vector<std::pair<std::uint64_t, std::size_t>> keyed(indices.size());
  for (std::size_t k = 0; k < indices.size(); ++k) {
    const auto& p = cloud[static_cast<std::size_t>(indices[k])];
    std::uint64_t code = std::numeric_limits<std::uint64_t>::max();
    if (pcl::isXYZFinite(p)) {
      const Eigen::Vector3d t =
          ((p.getVector3fMap() - lo).template cast<double>().cwiseQuotient(span) *
           2097151.0)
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

} // namespace detail
} // namespace locus
