/// \file normal_driven_denoising.cpp
/// \brief Explicit instantiations of NormalDrivenDenoising for common point
/// types. Users with other point types define PCL_NO_PRECOMPILE. The energy is
/// in normal_denoising_energy.cpp, its crease-aware targets in
/// crease_targets.cpp.
#include <locus/filters/impl/normal_driven_denoising.hpp>

#ifndef PCL_NO_PRECOMPILE
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

// clang-format off
PCL_INSTANTIATE(NormalDrivenDenoising,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif

#include <locus/common/point_tests.h>
#include <locus/common/robust_statistics.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/normal_denoising_energy.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace locus {

double
estimateDenoisingNoiseScale(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
                            const NormalDenoisingOptions& options,
                            std::size_t max_centres,
                            unsigned int threads,
                            std::string* message)
{
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto fail = [&](const std::string& why) {
    if (message)
      *message = why;
    return nan;
  };
  if (!cloud || cloud->empty())
    return fail("no points");
  // The centres: evenly strided finite points with a usable normal.
  pcl::Indices finite_points;
  for (std::size_t i = 0; i < cloud->size(); ++i)
    if (hasValidPointAndNormal((*cloud)[i]))
      finite_points.push_back(static_cast<pcl::index_t>(i));
  auto centres = std::make_shared<pcl::Indices>();
  const std::size_t m = finite_points.size();
  const std::size_t count = max_centres > 0 ? std::min(max_centres, m) : m;
  for (std::size_t c = 0; c < count; ++c)
    centres->push_back(finite_points[c * m / count]);
  if (centres->empty())
    return fail("no finite point with a normal");
  RobustCurvatureOptions curvature = options.curvature_options;
  if (options.spacing > 0)
    curvature.spacing = options.spacing;
  RobustCurvatureEstimation<pcl::PointNormal,
                            pcl::PointNormal,
                            pcl::PrincipalCurvatures>
      est(threads);
  est.setOptions(curvature);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.setIndices(centres);
  pcl::PointCloud<pcl::PrincipalCurvatures> out;
  est.compute(out);
  const CurvatureModel::ConstPtr model = est.getModel();
  if (!est.getReport().success || !model || model->size() != centres->size())
    return fail("curvature estimation failed: " + est.getReport().message);
  std::vector<Eigen::Vector3d> positions(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    positions[i] = (*cloud)[i].getVector3fMap().cast<double>();
  const std::size_t keep = options.noise_neighbours > 0
                               ? static_cast<std::size_t>(options.noise_neighbours)
                               : 0;
  std::vector<double> mad(model->size(), nan);
  const auto nc = static_cast<std::ptrdiff_t>(model->size());
#pragma omp parallel num_threads(threads == 0 ? omp_get_max_threads() \
                                              : static_cast <int>(threads))
  {
    std::vector<std::pair<double, double>> near;
    std::vector<double> r;
#pragma omp for schedule(dynamic, 256)
    for (std::ptrdiff_t cc = 0; cc < nc; ++cc) {
      const auto c = static_cast<std::size_t>(cc);
      const CurvatureRecord& rec = (*model)[c];
      const Eigen::Vector3d nrm = rec.corrected_normal.cast<double>();
      const double len = nrm.norm();
      if (!rec.estimated() || !std::isfinite(len) || len < 1e-12)
        continue;
      mad[c] =
          detail::regionHeightMad(positions,
                                  positions[static_cast<std::size_t>((*centres)[c])],
                                  nrm / len,
                                  model->regionIndices(c),
                                  keep,
                                  near,
                                  r);
    }
  }
  std::vector<double> all;
  for (double v : mad)
    if (std::isfinite(v))
      all.push_back(v);
  if (all.empty())
    return fail("no centre has an estimate");
  return std::max(1.4826 * detail::median(all), 0.05 * model->spacing());
}

} // namespace locus
