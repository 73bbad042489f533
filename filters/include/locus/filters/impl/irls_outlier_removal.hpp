/// \file irls_outlier_removal.hpp
/// \brief Template definitions of IRLSOutlierRemoval.
#pragma once

#include <locus/common/point_tests.h>

#include <locus/features/curvature_model_estimation.h>
#include <locus/filters/irls_outlier_removal.h>

#include <pcl/console/print.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>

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
bool
IRLSOutlierRemoval<PointT>::validate(std::string* message) const
{
  detail::OptionCheck check(getClassName());
  detail::checkOptions(options_, check);
  detail::checkCloudAndModel(check, input_, input_model_, false);
  if (input_ && this->use_indices_ && !this->fake_indices_)
    check.indices(indices_.get(), input_->size(), false);
  return check.result(message);
}

template <typename PointT>
CurvatureModel::ConstPtr
IRLSOutlierRemoval<PointT>::estimate(const pcl::Indices& points, int stage, int stages)
{
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  cloud->resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const PointT& p = (*input_)[static_cast<std::size_t>(points[i])];
    pcl::PointNormal& q = (*cloud)[i];
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.normal_x = p.normal_x;
    q.normal_y = p.normal_y;
    q.normal_z = p.normal_z;
    q.curvature = 0.f;
  }
  RobustCurvatureOptions curvature = options_.curvature_options;
  if (options_.spacing > 0 && !(curvature.spacing > 0))
    curvature.spacing = options_.spacing;
  const CurvatureModelResult result = estimateCurvatureModel(
      cloud,
      curvature,
      threads_,
      progress_,
      static_cast<double>(stage) / static_cast<double>(stages),
      static_cast<double>(stage + 1) / static_cast<double>(stages));
  ++report_.estimations;
  cancelled_ = result.cancelled;
  if (!result.model)
    report_.message = result.message;
  return result.model;
}

template <typename PointT>
void
IRLSOutlierRemoval<PointT>::countRemoval(OutlierReason reason)
{
  switch (reason) {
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

template <typename PointT>
bool
IRLSOutlierRemoval<PointT>::voteRounds(pcl::Indices& current,
                                       CurvatureModel::ConstPtr& model,
                                       int stages)
{
  const std::size_t n_input = input_->size();
  model = input_model_;
  bool model_is_input = static_cast<bool>(input_model_);
  bool model_of_current = false; // the model's records are `current`, in order
  for (int round = 0; round < options_.max_iterations && !current.empty(); ++round) {
    if (!model) {
      model = estimate(current, round, stages);
      if (!model)
        return false;
      model_is_input = false;
    }
    if (round == 0)
      first_model_ = model;
    // The model's cloud: the whole input (a model given) or `current`.
    std::vector<Eigen::Vector3f> positions;
    std::vector<std::uint8_t> active;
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
    std::vector<OutlierReason> reason(positions.size(), OutlierReason::Kept);
    const detail::OutlierRoundResult result =
        detail::classifyOutliers(*model, positions, active, options_, threads_, reason);
    report_.spacing = result.spacing;
    report_.components_removed += result.components_removed;
    ++report_.iterations;

    pcl::Indices next;
    next.reserve(current.size());
    for (std::size_t c = 0; c < current.size(); ++c) {
      const auto k = current[c];
      const OutlierReason r = reason[model_is_input ? static_cast<std::size_t>(k) : c];
      if (r == OutlierReason::Kept) {
        next.push_back(k);
        continue;
      }
      reasons_[static_cast<std::size_t>(k)] = r;
      countRemoval(r);
    }
    if (next.size() == current.size()) {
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
  if (!model_of_current)
    model.reset();
  return true;
}

template <typename PointT>
void
IRLSOutlierRemoval<PointT>::applyFilter(pcl::Indices& indices)
{
  const auto start = std::chrono::steady_clock::now();
  indices.clear();
  removed_indices_->clear();
  survivors_.clear();
  survivor_model_.reset();
  first_model_.reset();
  cancelled_ = false;
  report_ = IRLSOutlierReport();
  auto finish = [&](bool success) {
    report_.success = success;
    report_.cancelled = cancelled_;
    report_.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  reasons_.assign(input_ ? input_->size() : 0, OutlierReason::Kept);
  if (!validate(&report_.message))
    return finish(false);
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
  auto fail = [&]() {
    if (cancelled_) {
      report_.message = "cancelled";
      PCL_WARN("[locus::%s::applyFilter] cancelled\n", getClassName().c_str());
    } else
      PCL_ERROR("[locus::%s::applyFilter] %s\n",
                getClassName().c_str(),
                report_.message.c_str());
    survivors_.clear();
    survivor_model_.reset();
    reasons_.assign(input_->size(), OutlierReason::Kept);
    finish(false);
  };

  const int stages =
      options_.max_iterations + (options_.compute_survivor_model ? 1 : 0);
  CurvatureModel::ConstPtr model;
  if (!voteRounds(current, model, stages))
    return fail();
  // The model of the survivors.
  if (model)
    survivor_model_ = model;
  else if (options_.compute_survivor_model && !current.empty()) {
    survivor_model_ = estimate(current, stages - 1, stages);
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
  if (!negative_) {
    indices = survivors_;
    if (extract_removed_indices_)
      *removed_indices_ = std::move(removed);
  } else {
    indices = std::move(removed);
    if (extract_removed_indices_)
      *removed_indices_ = survivors_;
  }
  finish(true);
}

} // namespace locus

#define PCL_INSTANTIATE_IRLSOutlierRemoval(T) \
  template class locus::IRLSOutlierRemoval<T>;
