/// \file principal_direction_field.hpp
/// \brief Template definitions of PrincipalDirectionField.
#pragma once

#include <locus/common/point_tests.h>
#include <locus/common/threads.h>

#include <locus/features/curvature_model_estimation.h>
#include <locus/features/principal_direction_field.h>

#include <pcl/common/io.h>

#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <string>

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
bool
PrincipalDirectionField<PointT>::validate(std::string* message) const
{
  detail::OptionCheck check("PrincipalDirectionField");
  detail::checkOptions(options_, check);
  detail::checkCloudAndModel(check, input_, input_model_, true);
  return check.result(message);
}

template <typename PointT>
CurvatureModel::ConstPtr
PrincipalDirectionField<PointT>::modelOfInput()
{
  if (input_model_)
    return input_model_;
  auto working = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(*input_, *working); // xyz and normals (curvature 0)
  const CurvatureModelResult result =
      estimateCurvatureModel(working, options_.curvature_options, threads_);
  if (!result.model)
    report_.message = result.message;
  return result.model;
}

template <typename PointT>
void
PrincipalDirectionField<PointT>::countResults()
{
  report_.points = input_->size();
  report_.umbilic_regions = regions_.size();
  report_.singularities = singularities_.size();
  report_.singularities_before = singularities_before_.size();
  report_.index_sum = 0.0;
  for (const Singularity& s : singularities_)
    report_.index_sum += s.index;
  if (model_)
    for (std::size_t i = 0; i < model_->size(); ++i)
      report_.umbilic_points +=
          (*model_)[i].estimated() && ((*model_)[i].flags & FLAG_UMBILIC);
}

template <typename PointT>
bool
PrincipalDirectionField<PointT>::compute(CurvatureModel& output)
{
  const auto start = std::chrono::steady_clock::now();
  report_ = DirectionFieldReport();
  model_.reset();
  regions_.clear();
  singularities_.clear();
  singularities_before_.clear();
  auto finish = [&](bool ok) {
    if (ok)
      countResults();
    report_.success = ok;
    report_.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return ok;
  };
  auto cancelled = [&]() {
    PCL_WARN("[locus::PrincipalDirectionField::compute] cancelled\n");
    regions_.clear();
    singularities_before_.clear();
    report_.cancelled = true;
    report_.message = "cancelled";
    return finish(false);
  };
  if (!validate(&report_.message))
    return finish(false);
  const std::size_t n = input_->size();
  const CurvatureModel::ConstPtr given = modelOfInput();
  if (!given) {
    PCL_ERROR("[locus::PrincipalDirectionField::compute] %s\n",
              report_.message.c_str());
    return finish(false);
  }
  if (given->countFlag(FLAG_NOT_ESTIMATED) == n) {
    report_.message = "no point has a curvature estimate (missing normals or too few "
                      "valid points?)";
    PCL_ERROR("[locus::PrincipalDirectionField::compute] %s\n",
              report_.message.c_str());
    return finish(false);
  }
  if (progress_ && !progress_(0.1))
    return cancelled();

  std::vector<Eigen::Vector3d> positions(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = (*input_)[i];
    positions[i] = Eigen::Vector3d(p.x, p.y, p.z);
  }
  auto model = std::make_shared<CurvatureModel>(*given);
  model->setDirectionsSmoothed(false);
  std::vector<std::int32_t> labels;
  const std::size_t count =
      detail::labelUmbilicRegions(positions,
                                  *model,
                                  labels,
                                  options_.region_normal_angle,
                                  options_.region_surface_tolerance,
                                  options_.region_surface_angle);
  model->setUmbilicRegions(labels, count);
  regions_ = detail::assignUmbilicDirections(positions, *model, options_);
  singularities_before_ =
      detail::findSingularities(positions, *model, regions_, true, threads_, nullptr);
  std::vector<std::uint8_t> singular(count, 0);
  for (const Singularity& s : singularities_before_)
    if (s.umbilic_region >= 0 && static_cast<std::size_t>(s.umbilic_region) < count)
      singular[static_cast<std::size_t>(s.umbilic_region)] = 1;
  model->setSingularRegions(std::move(singular));
  if (progress_ && !progress_(0.3))
    return cancelled();

  if (options_.smoothing > 0.0) {
    const detail::DirectionSmoothingEnergy energy(
        positions, *model, options_, threads_);
    if (!energy.usable())
      PCL_WARN("[locus::PrincipalDirectionField::compute] more neighbour pairs than "
               "32-bit indices hold: the unsmoothed field is kept\n");
    std::vector<double> x = energy.initialAngles();
    std::function<bool(double)> progress;
    if (progress_)
      progress = [this](double f) { return progress_(0.3 + 0.6 * f); };
    const detail::DirectionSmoothingResult result =
        detail::solveDirectionSmoothing(energy, options_, x, progress);
    if (result.cancelled)
      return cancelled();
    const bool smoothed = result.usable && energy.usable();
    if (!result.usable)
      PCL_WARN("[locus::PrincipalDirectionField::compute] the smoothing solve "
               "failed (%s): the unsmoothed field is kept\n",
               result.summary.c_str());
    else if (smoothed)
      energy.apply(x.data(), *model);
    report_.smoothed = smoothed;
    model->setDirectionsSmoothed(smoothed);
    report_.initial_energy = result.initial_energy;
    report_.final_energy = smoothed ? result.final_energy : result.initial_energy;
    report_.iterations = result.iterations;
    report_.solver_summary = result.summary;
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
