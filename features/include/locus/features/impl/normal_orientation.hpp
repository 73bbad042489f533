/// \file normal_orientation.hpp
/// \brief Template definitions of NormalOrientation and estimateOrientedNormals.
/// \ingroup features
#pragma once

#include <locus/common/spacing.h>
#include <locus/features/normal_orientation.h>

#include <locus/common/fast_kd_tree.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/search/kdtree.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>
#include <limits>

namespace locus {

template <typename PointT>
bool
NormalOrientation<PointT>::orient(PointCloud& cloud)
{
  skipped_ = components_ = flipped_ = 0;
  if (cloud.empty()) {
    PCL_ERROR("[locus::%s::orient] The input cloud is empty.\n",
              getClassName().c_str());
    return false;
  }
  const bool mst = mode_ == Mode::MinimumSpanningTree;
  if (mst && k_ < 1) {
    PCL_ERROR(
        "[locus::%s::orient] k must be >= 1 (got %d).\n", getClassName().c_str(), k_);
    return false;
  }
  if (mst && !seed_from_viewpoint_ &&
      (!seed_direction_.allFinite() || seed_direction_.squaredNorm() == 0.f)) {
    PCL_ERROR("[locus::%s::orient] The seed direction must be finite and non-zero.\n",
              getClassName().c_str());
    return false;
  }
  const Eigen::Vector3f viewpoint =
      has_viewpoint_ ? viewpoint_
                     : Eigen::Vector3f(cloud.sensor_origin_.template head<3>());
  if ((!mst || seed_from_viewpoint_) && !viewpoint.allFinite()) {
    PCL_ERROR("[locus::%s::orient] The viewpoint is not finite.\n",
              getClassName().c_str());
    return false;
  }

  // Valid points, in cloud order.
  std::vector<std::size_t> index;
  std::vector<Eigen::Vector3f> positions, normals;
  index.reserve(cloud.size());
  positions.reserve(cloud.size());
  normals.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const PointT& p = cloud[i];
    const Eigen::Vector3f x(p.x, p.y, p.z);
    const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z);
    if (!x.allFinite() || !n.allFinite() ||
        n.template cast<double>().squaredNorm() == 0.0)
      continue;
    index.push_back(i);
    positions.push_back(x);
    normals.push_back(n);
  }
  skipped_ = cloud.size() - index.size();
  if (index.empty())
    return true;

  std::vector<std::uint8_t> flip(index.size(), 0);
  if (mst) {
    detail::MstOrientationParams params;
    params.k = k_;
    params.threads = threads_;
    params.seed_direction = seed_direction_;
    params.seed_from_viewpoint = seed_from_viewpoint_;
    params.viewpoint = viewpoint;
    components_ = detail::orientByMinimumSpanningTree(positions, normals, params, flip);
  } else {
    for (std::size_t j = 0; j < index.size(); ++j)
      flip[j] = (viewpoint - positions[j]).dot(normals[j]) < 0.f ? 1 : 0;
  }

  for (std::size_t j = 0; j < index.size(); ++j) {
    if (!flip[j])
      continue;
    PointT& p = cloud[index[j]];
    p.normal_x = -p.normal_x;
    p.normal_y = -p.normal_y;
    p.normal_z = -p.normal_z;
    ++flipped_;
  }
  return true;
}

template <typename PointInT>
bool
estimateOrientedNormals(const pcl::PointCloud<PointInT>& in,
                        pcl::PointCloud<pcl::PointNormal>& out,
                        const OrientedNormalsOptions& opt)
{
  if (in.empty()) {
    PCL_ERROR("[locus::estimateOrientedNormals] The input cloud is empty.\n");
    out.clear();
    return false;
  }

  // Finite positions, and where they come from.
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<std::size_t> index;
  xyz->reserve(in.size());
  index.reserve(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    const PointInT& p = in[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
      index.push_back(i);
    }
  }

  // The output: input xyz, NaN normals until estimated.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto width = in.width;
  const auto height = in.height;
  const Eigen::Vector4f origin = in.sensor_origin_;
  const Eigen::Quaternionf sensor_orientation = in.sensor_orientation_;
  const pcl::PCLHeader header = in.header;
  {
    pcl::PointCloud<pcl::PointNormal> fresh;
    fresh.resize(in.size());
    for (std::size_t i = 0; i < in.size(); ++i) {
      pcl::PointNormal& q = fresh[i];
      q.x = in[i].x;
      q.y = in[i].y;
      q.z = in[i].z;
      q.normal_x = q.normal_y = q.normal_z = nan;
      q.curvature = nan;
    }
    out.swap(fresh);
  }
  out.header = header;
  out.width = width;
  out.height = height;
  out.sensor_origin_ = origin;
  out.sensor_orientation_ = sensor_orientation;
  out.is_dense = false;

  if (opt.k < 1) {
    PCL_ERROR("[locus::estimateOrientedNormals] k must be >= 1 (got %d).\n", opt.k);
    return false;
  }
  if (xyz->empty()) {
    PCL_ERROR("[locus::estimateOrientedNormals] No finite point.\n");
    return false;
  }

#ifdef _OPENMP
  const unsigned int threads =
      opt.threads > 0 ? opt.threads : static_cast<unsigned int>(omp_get_max_threads());
#else
  const unsigned int threads = 1;
#endif
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
  ne.setInputCloud(xyz);
  ne.setSearchMethod(std::make_shared<FastKdTree<pcl::PointXYZ>>(true));
  if (opt.radius_h > 0.0) {
    const double h = meanSpacing(*xyz, 0, threads);
    if (!std::isfinite(h) || !(h > 0.0)) {
      PCL_ERROR("[locus::estimateOrientedNormals] The spacing is undefined (fewer than "
                "two distinct finite points).\n");
      return false;
    }
    ne.setRadiusSearch(opt.radius_h * h);
  } else {
    ne.setKSearch(opt.k);
  }
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);

  std::size_t estimated = 0;
  for (std::size_t j = 0; j < index.size() && j < normals.size(); ++j) {
    const pcl::Normal& n = normals[j];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) ||
        !std::isfinite(n.normal_z))
      continue;
    pcl::PointNormal& q = out[index[j]];
    q.normal_x = n.normal_x;
    q.normal_y = n.normal_y;
    q.normal_z = n.normal_z;
    q.curvature = n.curvature;
    ++estimated;
  }
  out.is_dense = estimated == in.size();
  if (estimated == 0) {
    PCL_ERROR("[locus::estimateOrientedNormals] No normal could be estimated.\n");
    return false;
  }

  NormalOrientation<pcl::PointNormal> orientation(threads);
  orientation.setKSearch(opt.k);
  orientation.setMode(opt.mode);
  orientation.setSeedDirection(opt.seed_direction);
  if (opt.viewpoint)
    orientation.setViewpoint(*opt.viewpoint);
  return orientation.orient(out);
}

} // namespace locus

#define PCL_INSTANTIATE_NormalOrientation(T) template class locus::NormalOrientation<T>;
#define LOCUS_INSTANTIATE_ESTIMATE_ORIENTED_NORMALS(T)           \
  template LOCUS_EXPORTS bool locus::estimateOrientedNormals<T>( \
      const pcl::PointCloud<T>&,                                 \
      pcl::PointCloud<pcl::PointNormal>&,                        \
      const locus::OrientedNormalsOptions&);
