/// \file principal_direction_field.hpp
/// \brief Template definitions of PrincipalDirectionField.
#pragma once

#include <locus/common/point_tests.h>
#include <locus/common/threads.h>

#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/principal_direction_field.h>

#include <pcl/common/io.h>

#include <pcl/point_types.h>

#include <chrono>
#include <cmath>

namespace locus {

template <typename PointT>
void
PrincipalDirectionField<PointT>::setNumberOfThreads(unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

template <typename PointT>
bool
PrincipalDirectionField<PointT>::setCurvatureModel(
    const CurvatureModel::ConstPtr& model)
{
  if (!modelFitsCloud(model, input_, std::string("PrincipalDirectionField")))
    return false;
  input_model_ = model;
  return true;
}

template <typename PointT>
double
PrincipalDirectionField<PointT>::getIndexSum() const
{
  double sum = 0.0;
  for (const Singularity& s : singularities_)
    sum += s.index;
  return sum;
}

template <typename PointT>
bool
PrincipalDirectionField<PointT>::compute(CurvatureModel& output)
{
  const auto start = std::chrono::steady_clock::now();
  auto finish = [&](bool ok) {
    seconds_ =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return ok;
  };
  model_.reset();
  regions_.clear();
  singularities_.clear();
  singularities_before_.clear();
  initial_energy_ = final_energy_ = 0.0;
  iterations_ = 0;
  summary_.clear();

  if (!input_ || input_->empty()) {
    PCL_ERROR("[locus::PrincipalDirectionField::compute] no input cloud, or an "
              "empty one\n");
    return finish(false);
  }
  if (!(options_.alpha >= 0.0 && options_.alpha < 1.0)) {
    PCL_ERROR("[locus::PrincipalDirectionField::compute] the smoothing weight alpha "
              "must be in [0, 1) (got %g)\n",
              options_.alpha);
    return finish(false);
  }
  if (!(options_.anisotropy_clamp >= 1.0)) {
    PCL_ERROR("[locus::PrincipalDirectionField::compute] the anisotropy clamp must "
              "be at least 1 (got %g)\n",
              options_.anisotropy_clamp);
    return finish(false);
  }
  const std::size_t n = input_->size();
  CurvatureModel::ConstPtr given = input_model_;
  if (given && !given->matches(*input_)) {
    PCL_ERROR("[locus::PrincipalDirectionField::compute] the curvature model (%zu "
              "records) does not match the input cloud (%zu points)\n",
              given->size(),
              n);
    return finish(false);
  }
  if (!given) {
    auto working = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    pcl::copyPointCloud(*input_, *working); // xyz and normals (curvature 0)
    RobustCurvatureEstimation<pcl::PointNormal,
                              pcl::PointNormal,
                              pcl::PrincipalCurvatures>
        est(threads_);
    est.setOptions(curvature_options_);
    est.setInputCloud(working);
    est.setInputNormals(working);
    pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
    est.compute(curvatures);
    given = est.getModel();
    if (!given || given->size() != n) {
      PCL_ERROR("[locus::PrincipalDirectionField::compute] curvature estimation "
                "failed\n");
      return finish(false);
    }
  }
  if (given->countFlag(FLAG_NOT_ESTIMATED) == n) {
    PCL_ERROR("[locus::PrincipalDirectionField::compute] no point has a curvature "
              "estimate (missing normals or too few valid points?)\n");
    return finish(false);
  }
  if (progress_ && !progress_(0.1)) {
    PCL_WARN("[locus::PrincipalDirectionField::compute] cancelled\n");
    return finish(false);
  }

  std::vector<Eigen::Vector3d> positions(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = (*input_)[i];
    positions[i] = Eigen::Vector3d(p.x, p.y, p.z);
  }
  auto model = std::make_shared<CurvatureModel>(*given);
  std::vector<std::int32_t> labels;
  const std::size_t count =
      detail::labelUmbilicRegions(*model, labels, options_.region_normal_angle);
  model->setUmbilicRegions(labels, count);
  regions_ = detail::assignUmbilicDirections(positions, *model, options_);
  singularities_before_ =
      detail::findSingularities(positions, *model, regions_, true, threads_, nullptr);
  if (progress_ && !progress_(0.3)) {
    PCL_WARN("[locus::PrincipalDirectionField::compute] cancelled\n");
    regions_.clear();
    singularities_before_.clear();
    return finish(false);
  }

  if (options_.alpha > 0.0) {
    const detail::DirectionSmoothingEnergy energy(
        positions, *model, options_, threads_);
    std::vector<double> x = energy.initialAngles();
    std::function<bool(double)> progress;
    if (progress_)
      progress = [this](double f) { return progress_(0.3 + 0.6 * f); };
    const detail::DirectionSmoothingResult result =
        detail::solveDirectionSmoothing(energy, options_, x, progress);
    if (result.cancelled) {
      PCL_WARN("[locus::PrincipalDirectionField::compute] cancelled\n");
      regions_.clear();
      singularities_before_.clear();
      return finish(false);
    }
    if (!result.usable)
      PCL_WARN("[locus::PrincipalDirectionField::compute] the smoothing solve "
               "failed (%s): the unsmoothed field is kept\n",
               result.summary.c_str());
    else
      energy.apply(x.data(), *model);
    initial_energy_ = result.initial_energy;
    final_energy_ = result.usable ? result.final_energy : result.initial_energy;
    iterations_ = result.iterations;
    summary_ = result.summary;
    singularities_ = detail::findSingularities(
        positions, *model, regions_, false, threads_, nullptr);
  } else
    singularities_ = singularities_before_;
  if (progress_)
    progress_(1.0);
  model_ = model;
  output = *model;
  return finish(true);
}

} // namespace locus

#define PCL_INSTANTIATE_PrincipalDirectionField(T) \
  template class LOCUS_EXPORTS locus::PrincipalDirectionField<T>;
