/// \file spacing.h
/// \brief The cloud spacing `h` (mean nearest-neighbour distance) and bounds.
/// \ingroup common
#pragma once

#include <locus/common/export.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>

#include <cstddef>

namespace locus {

/// \brief Mean distance from each finite point to its nearest distinct
/// neighbour: the spacing `h`, the unit of every LOCUS length option.
/// \details Exact duplicates (distance 0) are skipped so that they do not pull
/// `h` to zero. With `max_samples > 0` only an evenly strided subset of the
/// points is queried (the k-d tree still holds every point), which keeps
/// `locus info` fast on large scans. Returns NaN when fewer than two finite
/// distinct points exist. The queries run on `threads` threads (0 = OpenMP's
/// default); the value is the same for any count.
/// \code
/// double h = locus::meanSpacing(*cloud);  // about 0.014 on the reference torus
/// \endcode
template <typename PointT>
LOCUS_EXPORTS double meanSpacing(const pcl::PointCloud<PointT>& cloud,
                                 std::size_t max_samples = 0,
                                 unsigned int threads = 0);

/// \brief The spacing of a raw scan's surface: the mean distance to the
/// nearest distinct neighbour over the points whose distance is at most `cut`
/// times the median one. Isolated outliers, far from everything, inflate
/// meanSpacing (5% of uniform outliers in the bounding box of the reference
/// torus: by 45%); this is about the spacing of the points an outlier filter
/// keeps (IRLSOutlierRemoval's `spacing` rule: within 3% there). NaN when
/// fewer than two finite distinct points exist. Threads as meanSpacing.
template <typename PointT>
LOCUS_EXPORTS double robustSpacing(const pcl::PointCloud<PointT>& cloud,
                                   double cut = 6.0,
                                   unsigned int threads = 0);

/// Bounds of the finite points (an empty box when there are none).
template <typename PointT>
LOCUS_EXPORTS Eigen::AlignedBox3f finiteBounds(const pcl::PointCloud<PointT>& cloud);

/// Number of points whose x, y and z are all finite.
template <typename PointT>
LOCUS_EXPORTS std::size_t countFinite(const pcl::PointCloud<PointT>& cloud);

} // namespace locus
