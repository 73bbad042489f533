/// \file irls_outlier_removal.hpp
/// \brief Template definitions of IRLSOutlierRemoval.
#pragma once

#include <locus/common/point_tests.h>

#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/irls_outlier_removal.h>

#include <pcl/console/print.h>

#include <cmath>
#include <memory>

namespace locus {

namespace detail {

/// A point the stage can use (locus::hasValidPointAndNormal).
template <typename PointT>
inline bool
isValidOutlierInput(const PointT& p)
{
  return hasValidPointAndNormal(p);
}

} // namespace detail

template <typename PointT>
bool
IRLSOutlierRemoval<PointT>::setCurvatureModel(const CurvatureModel::ConstPtr& model)
{
  if (!modelFitsCloud(model, input_, getClassName()))
    return false;
  input_model_ = model;
  return true;
}

template <typename PointT>
CurvatureModel::ConstPtr
IRLSOutlierRemoval<PointT>::estimate(
    const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, int stage, int stages)
{
  RobustCurvatureEstimation<pcl::PointNormal,
                            pcl::PointNormal,
                            pcl::PrincipalCurvatures>
      est(threads_);
  est.setOptions(curvature_options_);
  est.setPasses(curvature_passes_);
  if (rules_.spacing > 0)
    est.setSpacing(rules_.spacing);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  if (progress_)
    est.setProgressCallback([this, stage, stages](double f) {
      return progress_((static_cast<double>(stage) + f) / static_cast<double>(stages));
    });
  pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
  est.compute(curvatures);
  ++report_.estimations;
  if (est.wasCancelled()) {
    cancelled_ = true;
    return nullptr;
  }
  CurvatureModel::ConstPtr model = est.getModel();
  if (!model || model->size() != cloud->size())
    return nullptr;
  return model;
}

template <typename PointT>
void
IRLSOutlierRemoval<PointT>::applyFilter(pcl::Indices& indices)
{
  indices.clear();
  removed_indices_->clear();
  survivors_.clear();
  survivor_model_.reset();
  first_model_.reset();
  cancelled_ = false;
  report_ = IRLSOutlierReport();
  const std::size_t n_input = input_->size();
  reasons_.assign(n_input, OutlierReason::Kept);

  const auto& ru = rules_;
  if (!(ru.vote_fraction >= 0.0 && ru.vote_fraction < 1.0) || max_iterations_ < 1 ||
      curvature_passes_ < 1 || !(ru.weight_threshold >= 0.0) ||
      !(ru.normal_tolerance >= 0.0 && ru.normal_tolerance < 90.0) ||
      !(ru.position_band > 0.0) || !(ru.position_floor >= 0.0) ||
      !(ru.isolation_radius >= 0.0) || ru.isolated_minimum < 0 ||
      !(ru.component_distance >= 0.0) ||
      !(ru.component_fraction >= 0.0 && ru.component_fraction <= 1.0) ||
      !(ru.spacing >= 0.0) || !std::isfinite(ru.spacing)) {
    PCL_ERROR("[locus::%s::applyFilter] invalid options (vote fraction in [0, 1), "
              "iterations and passes >= 1, normal tolerance in [0, 90) degrees, "
              "height band > 0, weight threshold, radii, distances and spacing "
              ">= 0, component fraction in [0, 1])\n",
              getClassName().c_str());
    return;
  }
  if (input_model_ && !input_model_->matches(*input_)) {
    PCL_ERROR("[locus::%s::applyFilter] the curvature model (%zu records) was not "
              "computed on the input cloud (%zu points)\n",
              getClassName().c_str(),
              input_model_->size(),
              n_input);
    return;
  }
  report_.input_points = indices_->size();

  // Valid points of the indices, in index order.
  pcl::Indices current;
  current.reserve(indices_->size());
  for (const auto k : *indices_) {
    if (detail::isValidOutlierInput((*input_)[static_cast<std::size_t>(k)]))
      current.push_back(k);
    else if (reasons_[static_cast<std::size_t>(k)] == OutlierReason::Kept) {
      reasons_[static_cast<std::size_t>(k)] = OutlierReason::NonFinite;
      ++report_.non_finite;
    }
  }

  auto makeCloud = [this](const pcl::Indices& idx) {
    auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    cloud->resize(idx.size());
    for (std::size_t i = 0; i < idx.size(); ++i) {
      const PointT& p = (*input_)[static_cast<std::size_t>(idx[i])];
      pcl::PointNormal& q = (*cloud)[i];
      q.x = p.x;
      q.y = p.y;
      q.z = p.z;
      q.normal_x = p.normal_x;
      q.normal_y = p.normal_y;
      q.normal_z = p.normal_z;
      q.curvature = 0.f;
    }
    return cloud;
  };
  auto fail = [this]() {
    if (cancelled_)
      PCL_WARN("[locus::%s::applyFilter] cancelled\n", getClassName().c_str());
    else
      PCL_ERROR("[locus::%s::applyFilter] the curvature estimate failed\n",
                getClassName().c_str());
    survivors_.clear();
    survivor_model_.reset();
    reasons_.assign(input_->size(), OutlierReason::Kept);
    report_.ok = false;
  };

  const int stages = max_iterations_ + (survivor_model_wanted_ ? 1 : 0);
  CurvatureModel::ConstPtr model = input_model_;
  bool model_is_input = static_cast<bool>(input_model_);
  bool model_of_current = false; // the model's records are `current`, in order
  for (int round = 0; round < max_iterations_ && !current.empty(); ++round) {
    if (!model) {
      model = estimate(makeCloud(current), round, stages);
      if (!model)
        return fail();
      model_is_input = false;
    }
    if (round == 0)
      first_model_ = model;
    // The model's cloud: the whole input (a model given) or `current`.
    std::vector<Eigen::Vector3f> positions;
    std::vector<std::uint8_t> active;
    std::vector<OutlierReason> reason;
    if (model_is_input) {
      positions.resize(n_input);
      for (std::size_t i = 0; i < n_input; ++i)
        positions[i] = (*input_)[i].getVector3fMap();
      active.assign(n_input, 0);
      for (const auto k : current)
        active[static_cast<std::size_t>(k)] = 1;
    } else {
      positions.resize(current.size());
      for (std::size_t i = 0; i < current.size(); ++i)
        positions[i] = (*input_)[static_cast<std::size_t>(current[i])].getVector3fMap();
      active.assign(current.size(), 1);
    }
    reason.assign(positions.size(), OutlierReason::Kept);
    const detail::OutlierRoundResult result =
        detail::classifyOutliers(*model, positions, active, rules_, threads_, reason);
    report_.spacing = result.spacing;
    report_.components_removed += result.components_removed;
    ++report_.iterations;

    pcl::Indices next;
    next.reserve(current.size());
    std::size_t removed_now = 0;
    for (std::size_t c = 0; c < current.size(); ++c) {
      const auto k = current[c];
      const OutlierReason r = reason[model_is_input ? static_cast<std::size_t>(k) : c];
      if (r == OutlierReason::Kept) {
        next.push_back(k);
        continue;
      }
      ++removed_now;
      reasons_[static_cast<std::size_t>(k)] = r;
      switch (r) {
      case OutlierReason::Voted:
        ++report_.voted_out;
        break;
      case OutlierReason::IsolatedBoundary:
        ++report_.isolated_boundary;
        break;
      case OutlierReason::Unsupported:
        ++report_.unsupported;
        break;
      case OutlierReason::SmallComponent:
        ++report_.small_components;
        break;
      default:
        break;
      }
    }
    if (removed_now == 0) {
      report_.converged = true;
      // The model covers exactly the survivors when it was computed on them,
      // or when a given model's cloud is the survivors (all of the input).
      model_of_current = !model_is_input || current.size() == n_input;
      if (model_of_current && model_is_input)
        for (std::size_t c = 0; c < current.size(); ++c)
          if (static_cast<std::size_t>(current[c]) != c) {
            model_of_current = false;
            break;
          }
      break;
    }
    current.swap(next);
    model.reset();
    model_is_input = false;
  }
  if (current.empty())
    report_.converged = true;

  // The model of the survivors.
  if (model_of_current)
    survivor_model_ = model;
  else if (survivor_model_wanted_ && !current.empty()) {
    survivor_model_ = estimate(makeCloud(current), stages - 1, stages);
    if (!survivor_model_)
      return fail();
  }
  if (progress_)
    progress_(1.0);

  survivors_ = current;
  pcl::Indices removed;
  removed.reserve(indices_->size() - current.size());
  for (const auto k : *indices_)
    if (reasons_[static_cast<std::size_t>(k)] != OutlierReason::Kept)
      removed.push_back(k);
  report_.removed = removed.size();
  report_.ok = true;
  if (!negative_) {
    indices = survivors_;
    if (extract_removed_indices_)
      *removed_indices_ = std::move(removed);
  } else {
    indices = std::move(removed);
    if (extract_removed_indices_)
      *removed_indices_ = survivors_;
  }
}

} // namespace locus

#define PCL_INSTANTIATE_IRLSOutlierRemoval(T) \
  template class locus::IRLSOutlierRemoval<T>;
