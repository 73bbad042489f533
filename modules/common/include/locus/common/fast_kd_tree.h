/// \file fast_kd_tree.h
/// \brief locus::FastKdTree: pcl::search::KdTree's neighbours without its
/// per-query overhead.
#pragma once

#include <locus/common/export.h>

#include <pcl/point_cloud.h>
#include <pcl/search/search.h>
#include <pcl/types.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace locus {

namespace detail {

/// \brief The FLANN k-d tree (single index, 15 points per leaf: the index
/// pcl::KdTreeFLANN builds) over float xyz rows, queried one point at a time
/// through FLANN's own result sets, so every query returns exactly what
/// pcl::KdTreeFLANN returns for it (the same neighbours, ties, order and
/// distances). What it leaves out is PCL's per-query cost: an OpenMP region,
/// nested result vectors and their copies (4 to 7 times the search itself on
/// a 20k-point cloud at the radii of the curvature estimate).
class LOCUS_EXPORTS FlannPointIndex
{
public:
  FlannPointIndex();
  ~FlannPointIndex();
  FlannPointIndex(const FlannPointIndex&) = delete;
  FlannPointIndex& operator=(const FlannPointIndex&) = delete;

  /// Builds over `xyz` (3 floats per point) whose rows are the cloud indices
  /// `ids` (empty: row r is index r).
  void build(std::vector<float> xyz, std::vector<pcl::index_t> ids);
  /// The number of indexed points.
  std::size_t size() const { return rows_; }
  /// The `k` nearest (clamped to the size), sorted by distance; returns k.
  int nearestK(const float* q,
               unsigned int k,
               pcl::Indices& indices,
               std::vector<float>& sqr_distances) const;
  /// Every point nearer than `radius` (squared distance below the float of
  /// radius^2, FLANN's strict test), or only the nearest `max_nn` of them
  /// (0: all); sorted by distance if `sorted`.
  int radius(const float* q,
             double radius,
             unsigned int max_nn,
             bool sorted,
             pcl::Indices& indices,
             std::vector<float>& sqr_distances) const;
  /// As radius() with `max_nn` (unsorted), but among points tied at the
  /// largest distance kept, which are kept is unspecified: a buffer cut back
  /// by selection instead of FLANN's heap, several times cheaper per point
  /// found when `max_nn` is in the hundreds or thousands. The largest
  /// distance returned is the same as radius()'s.
  int nearestWithin(const float* q,
                    double radius,
                    unsigned int max_nn,
                    pcl::Indices& indices,
                    std::vector<float>& sqr_distances) const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t rows_{0};
};

} // namespace detail

/// \brief A drop-in pcl::search::Search for point types with x, y, z: the
/// same neighbours as pcl::search::KdTree<PointT>(sorted) (points with a
/// non-finite coordinate are left out of the tree, as PCL does), several
/// times faster per query because each query goes straight to FLANN.
/// The LOCUS stages use it unless setSearchMethod() gives another.
/// Queries must have finite coordinates (as PCL's tree asserts); a k-NN
/// query returns only the neighbours found, not PCL's padding.
///
/// \code
/// locus::FastKdTree<pcl::PointXYZ> tree;
/// tree.setInputCloud(cloud);
/// pcl::Indices idx;
/// std::vector<float> d2;
/// tree.radiusSearch((*cloud)[0], 0.05, idx, d2);
/// \endcode
template <typename PointT>
class FastKdTree : public pcl::search::Search<PointT>
{
public:
  using Ptr = std::shared_ptr<FastKdTree<PointT>>;
  using PointCloudConstPtr = typename pcl::search::Search<PointT>::PointCloudConstPtr;
  using IndicesConstPtr = typename pcl::search::Search<PointT>::IndicesConstPtr;
  using pcl::search::Search<PointT>::nearestKSearch;
  using pcl::search::Search<PointT>::radiusSearch;

  /// `sorted`: radius results sorted by distance (k-NN results always are);
  /// true by default, as pcl::search::KdTree.
  explicit FastKdTree(bool sorted = true) :
      pcl::search::Search<PointT>("FastKdTree", sorted)
  {}

  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override
  {
    this->input_ = cloud;
    this->indices_ = indices;
    std::vector<float> xyz;
    std::vector<pcl::index_t> ids;
    if (cloud && !cloud->empty()) {
      const std::size_t n = indices ? indices->size() : cloud->size();
      xyz.reserve(3 * n);
      bool identity = !indices;
      for (std::size_t r = 0; r < n; ++r) {
        const pcl::index_t i = indices ? (*indices)[r] : static_cast<pcl::index_t>(r);
        const PointT& p = (*cloud)[static_cast<std::size_t>(i)];
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) {
          identity = false;
          continue;
        }
        xyz.insert(xyz.end(), {p.x, p.y, p.z});
        ids.push_back(i);
      }
      if (identity)
        ids.clear();
    }
    index_.build(std::move(xyz), std::move(ids));
  }

  int nearestKSearch(const PointT& point,
                     int k,
                     pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override
  {
    const float q[3] = {point.x, point.y, point.z};
    return index_.nearestK(q, static_cast<unsigned int>(k), k_indices, k_sqr_distances);
  }

  int radiusSearch(const PointT& point,
                   double radius,
                   pcl::Indices& k_indices,
                   std::vector<float>& k_sqr_distances,
                   unsigned int max_nn = 0) const override
  {
    const float q[3] = {point.x, point.y, point.z};
    return index_.radius(
        q, radius, max_nn, this->sorted_results_, k_indices, k_sqr_distances);
  }

  /// The nearest `max_nn` of the points within `radius`, unsorted; the same
  /// as radiusSearch() with `max_nn` except among the points tied at the
  /// largest distance kept (see detail::FlannPointIndex::nearestWithin). For
  /// callers that only trust the neighbours strictly nearer than that
  /// distance (the curvature estimate's bounded regions).
  int nearestWithin(const PointT& point,
                    double radius,
                    unsigned int max_nn,
                    pcl::Indices& k_indices,
                    std::vector<float>& k_sqr_distances) const
  {
    const float q[3] = {point.x, point.y, point.z};
    return index_.nearestWithin(q, radius, max_nn, k_indices, k_sqr_distances);
  }

private:
  detail::FlannPointIndex index_;
};

} // namespace locus
