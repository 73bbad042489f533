/// \file normal_driven_denoising.hpp
/// \brief Template definitions of NormalDrivenDenoising.
#pragma once

#include <locus/common/threads.h>

#include <locus/common/morton_order.h>
#include <locus/common/point_tests.h>

#include <locus/features/curvature_model_estimation.h>
#include <locus/filters/normal_denoising_energy.h>
#include <locus/filters/normal_driven_denoising.h>

#include <pcl/common/io.h>

#include <pcl/common/point_tests.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <tuple>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {

namespace detail {

/// A point the stage can use (locus::hasValidPointAndNormal).
template <typename PointT>
inline bool
isValidDenoisingInput(const PointT& p)
{
  return hasValidPointAndNormal(p);
}

} // namespace detail

template <typename PointT>
void
NormalDrivenDenoising<PointT>::setNumberOfThreads(unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

template <typename PointT>
bool
NormalDrivenDenoising<PointT>::setCurvatureModel(const CurvatureModel::ConstPtr& model)
{
  if (!modelFitsCloud(model, input_, this->getClassName()))
    return false;
  input_model_ = model;
  return true;
}

template <typename PointT>
bool
NormalDrivenDenoising<PointT>::validate(std::string* message) const
{
  detail::OptionCheck check(this->getClassName());
  detail::checkOptions(options_, check);
  detail::checkCloudAndModel(check, input_, input_model_, false);
  if (input_ && this->use_indices_ &&
      !this->fake_indices_) // a set: repeats are harmless
    check.indices(indices_.get(), input_->size(), true);
  return check.result(message);
}

template <typename PointT>
bool
NormalDrivenDenoising<PointT>::prepare(Working& work)
{
  const std::size_t n = input_->size();
  work.valid.assign(n, 0);
  work.in_indices.assign(n, 0);
  work.duplicate.assign(n, 0);
  for (const auto idx : *indices_)
    if (idx >= 0 && static_cast<std::size_t>(idx) < n)
      work.in_indices[static_cast<std::size_t>(idx)] = 1;
  std::vector<std::uint32_t> order;
  for (std::size_t i = 0; i < n; ++i)
    if (detail::isValidDenoisingInput((*input_)[i])) {
      work.valid[i] = 1;
      order.push_back(static_cast<std::uint32_t>(i));
    }
  // Exact duplicates: every copy but the first (lowest index) is held fixed.
  auto key = [&](std::uint32_t i) {
    const auto& p = (*input_)[i];
    return std::make_tuple(p.x, p.y, p.z, i);
  };
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return key(a) < key(b);
  });
  std::size_t usable = order.empty() ? 0 : 1;
  for (std::size_t k = 1; k < order.size(); ++k) {
    const auto& a = (*input_)[order[k - 1]];
    const auto& b = (*input_)[order[k]];
    if (a.x == b.x && a.y == b.y && a.z == b.z)
      work.duplicate[order[k]] = 1;
    else
      ++usable;
  }
  if (usable < 7) {
    report_.message = std::to_string(usable) +
                      " distinct valid points (finite xyz and a non-zero normal); at "
                      "least 7 are needed: the output is the input";
    PCL_ERROR("[locus::%s::applyFilter] %s\n",
              this->getClassName().c_str(),
              report_.message.c_str());
    return false;
  }
  // The working cloud the estimator sees: xyz and normals of the input, in
  // Morton order (neighbours near in memory and on the same pages). Every
  // per-point array below is in this order.
  pcl::Indices all(n);
  std::iota(all.begin(), all.end(), 0);
  const std::vector<std::size_t> morton = detail::mortonOrder(*input_, all);
  work.order.resize(n);
  for (std::size_t k = 0; k < n; ++k)
    work.order[k] = static_cast<std::uint32_t>(morton[k]);
  auto permute = [&](std::vector<std::uint8_t>& v) {
    std::vector<std::uint8_t> out(n);
    for (std::size_t k = 0; k < n; ++k)
      out[k] = v[work.order[k]];
    v.swap(out);
  };
  permute(work.valid);
  permute(work.in_indices);
  permute(work.duplicate);
  work.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  work.cloud->resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const PointT& p = (*input_)[work.order[k]];
    pcl::PointNormal& q = (*work.cloud)[k];
    q.getVector3fMap() = p.getVector3fMap();
    q.getNormalVector3fMap() = p.getNormalVector3fMap();
    q.curvature = 0.f;
  }
  work.cloud->is_dense =
      std::all_of(work.valid.begin(), work.valid.end(), [](bool v) { return v; });
  work.positions.resize(n);
  work.input_normals.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d nrm =
        (*work.cloud)[i].getNormalVector3fMap().template cast<double>();
    const double len = nrm.norm();
    work.input_normals[i] =
        work.valid[i] && len > 1e-12
            ? Eigen::Vector3d(nrm / len)
            : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    work.positions[i] = (*work.cloud)[i].getVector3fMap().template cast<double>();
  }
  work.free.assign(n, 0);
  work.centre_ok.assign(n, 0);
  return true;
}

template <typename PointT>
bool
NormalDrivenDenoising<PointT>::runRound(Working& work,
                                        CurvatureModel::ConstPtr& model,
                                        int round,
                                        int rounds)
{
  const std::size_t n = input_->size();
  if (!model) {
    RobustCurvatureOptions curvature = options_.curvature_options;
    if (options_.spacing > 0)
      curvature.spacing = options_.spacing;
    const CurvatureModelResult estimate =
        estimateCurvatureModel(work.cloud, curvature, threads_);
    model = estimate.model;
    if (!model) {
      report_.message = estimate.message;
      PCL_ERROR("[locus::%s::applyFilter] %s: the output is the input\n",
                this->getClassName().c_str(),
                report_.message.c_str());
      return false;
    }
  }
  if (round + 1 == rounds) {
    // The fingerprint of the cloud the last model is estimated on, in the
    // input's order (getCurvatureModel()).
    pcl::PointCloud<pcl::PointXYZ> start(n, 1);
    for (std::size_t k = 0; k < n; ++k)
      start[work.order[k]].getVector3fMap() = (*work.cloud)[k].getVector3fMap();
    work.last_fingerprint = CurvatureModel::fingerprint(start);
  }
  std::size_t n_free = 0;
  for (std::size_t i = 0; i < n; ++i) {
    work.centre_ok[i] = work.valid[i] && !work.duplicate[i];
    work.free[i] = work.centre_ok[i] && work.in_indices[i] && (*model)[i].estimated();
    n_free += work.free[i];
  }
  const double h = options_.spacing > 0 ? options_.spacing : model->spacing();
  // The tangential bound is shared by the outer iterations, so that it
  // bounds the total drift.
  NormalDenoisingOptions round_options = options_;
  round_options.tangent_bound = options_.tangent_bound / rounds;
  // Later outer iterations keep the first one's noise scale: the input's
  // noise, not the residual of a half-denoised cloud (whose edges still
  // carry more of it than its faces).
  if (!(options_.noise_scale > 0) && work.first_noise_scale > 0)
    round_options.noise_scale = work.first_noise_scale;
  const CreaseTargetOptions& crease = options_.crease_options;
  const bool zones = crease.zones && options_.crease_targets;
  // The energy of this outer iteration; `seeds` marks its crease zone. The
  // first outer iteration finds its zone with a trial energy that stops after
  // the crease choice.
  auto makeEnergy = [&](const std::vector<std::uint8_t>& zone_seeds, bool trial) {
    return detail::NormalDenoisingEnergy(
        work.positions,
        work.free,
        *model,
        work.centre_ok,
        h,
        round_options,
        threads_,
        crease.input_candidates ? work.input_normals : std::vector<Eigen::Vector3d>(),
        zone_seeds,
        trial);
  };
  if (round == 0 && zones) {
    const detail::NormalDenoisingEnergy trial = makeEnergy({}, true);
    work.seeds =
        trial.coherentEdgePoints(*model, crease.zone_angle, crease.zone_support);
    // The trial estimated the noise scale on the same points, model and
    // targets as the energy would again: it is given, not estimated twice.
    if (!(round_options.noise_scale > 0) && trial.noiseScale() > 0)
      round_options.noise_scale = trial.noiseScale();
  }
  const detail::NormalDenoisingEnergy energy = makeEnergy(work.seeds, false);
  std::function<bool(double)> progress;
  if (progress_)
    progress = [this, round, rounds](double f) {
      return progress_((static_cast<double>(round) + f) / rounds);
    };
  std::vector<double> x;
  const detail::NormalDenoisingSolveResult result =
      detail::solveNormalDenoising(energy, round_options, x, progress);
  if (result.cancelled) {
    report_.cancelled = true;
    report_.message = "cancelled: the output is the input";
    PCL_WARN("[locus::%s::applyFilter] %s\n",
             this->getClassName().c_str(),
             report_.message.c_str());
    return false;
  }
  energy.positions(x.data(), work.positions);
  // Coherent edge points: the next outer iteration's crease zone, and the
  // edge points snapped without the drift limit.
  std::vector<std::uint8_t> coherent;
  if (zones)
    coherent =
        energy.coherentEdgePoints(*model, crease.zone_angle, crease.zone_support);
  // The last outer iteration places its edge points on their faces' line.
  if (round + 1 == rounds && crease.snap && options_.crease_targets && crease.wedge &&
      crease.two_face && options_.motion != DenoisingMotion::AlongNormal) {
    std::vector<Eigen::Vector3d> origin(n);
    for (std::size_t k = 0; k < n; ++k)
      origin[k] = (*input_)[work.order[k]].getVector3fMap().template cast<double>();
    energy.snapEdgePoints(work.positions,
                          *model,
                          origin,
                          crease.snap_limit * h,
                          crease.zones ? coherent : std::vector<std::uint8_t>());
  }
  // Positions are stored in float: round now, so that the next round's model
  // and the energy see the same cloud.
  for (std::size_t i = 0; i < n; ++i)
    if (work.free[i]) {
      auto& q = (*work.cloud)[i];
      q.getVector3fMap() = work.positions[i].template cast<float>();
      work.positions[i] = q.getVector3fMap().template cast<double>();
    }
  if (round == 0)
    work.first_noise_scale = energy.noiseScale();
  recordRound(work, energy, result, round, n - n_free, h);
  work.targets = energy.targetNormals();
  work.seeds = coherent;
  if (round + 1 == rounds)
    lastModel(work, model, round);
  if (round + 1 < rounds) {
    // Peak memory: this round's model is gone before the next is estimated.
    // The next round re-estimates on the moved points, starting from the
    // target normals of this one.
    for (std::size_t i = 0; i < n; ++i)
      if (work.free[i] && work.targets[i].allFinite())
        (*work.cloud)[i].getNormalVector3fMap() =
            work.targets[i].template cast<float>();
    model.reset();
  }
  return true;
}

template <typename PointT>
void
NormalDrivenDenoising<PointT>::recordRound(const Working& work,
                                           const detail::NormalDenoisingEnergy& energy,
                                           const detail::LbfgsResult& result,
                                           int round,
                                           std::size_t fixed,
                                           double h)
{
  if (round == 0) {
    report_.initial_energy = result.initial_energy;
    report_.noise_scale = energy.noiseScale();
  }
  report_.final_energy = result.final_energy;
  report_.iterations += result.iterations;
  report_.outer_iterations = round + 1;
  report_.solver_summary +=
      "outer iteration " + std::to_string(round + 1) + ": " + result.summary + "\n";
  report_.triangles = energy.numTriangles();
  report_.retargeted = energy.numRetargeted();
  report_.edge_points = energy.numEdgePoints();
  report_.zone_points = energy.numZonePoints();
  report_.fixed_points = fixed;
  report_.spacing = h;
  // The edge mask in the input's order.
  const std::vector<std::uint8_t> edge = energy.edgePointMask();
  edge_mask_.assign(edge.size(), 0);
  for (std::size_t k = 0; k < edge.size() && k < work.order.size(); ++k)
    edge_mask_[work.order[k]] = edge[k];
}

template <typename PointT>
void
NormalDrivenDenoising<PointT>::lastModel(const Working& work,
                                         const CurvatureModel::ConstPtr& model,
                                         int round)
{
  // The model of the last round, on the input's order (a given model when
  // the last round is the first).
  if (!model) {
    last_model_.reset();
    return;
  }
  if (round == 0 && input_model_) {
    last_model_ = input_model_;
    return;
  }
  std::vector<std::uint32_t> back(work.order.size());
  for (std::size_t k = 0; k < work.order.size(); ++k)
    back[work.order[k]] = static_cast<std::uint32_t>(k);
  last_model_ = model->permuted(back, work.last_fingerprint);
}

template <typename PointT>
void
NormalDrivenDenoising<PointT>::writeOutput(const Working& work,
                                           PointCloud& output) const
{
  for (std::size_t k = 0; k < output.size(); ++k) {
    if (!work.free[k])
      continue;
    const std::size_t i = work.order[k];
    auto& o = output[i];
    const auto& q = (*work.cloud)[k];
    o.x = q.x;
    o.y = q.y;
    o.z = q.z;
    const Eigen::Vector3f nrm =
        work.targets[k].allFinite()
            ? Eigen::Vector3f(work.targets[k].template cast<float>())
            : Eigen::Vector3f((*last_model_)[i].corrected_normal);
    o.normal_x = nrm.x();
    o.normal_y = nrm.y();
    o.normal_z = nrm.z();
  }
}

template <typename PointT>
void
NormalDrivenDenoising<PointT>::applyFilter(PointCloud& output)
{
  const auto start = std::chrono::steady_clock::now();
  report_ = DenoisingReport();
  edge_mask_.clear();
  last_model_.reset();
  auto finish = [&](bool success) {
    if (!success && input_)
      output = *input_;
    report_.success = success;
    report_.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  if (!validate(&report_.message))
    return finish(false);
  // Same count and order, every field copied; only xyz and normals change.
  output = *input_;
  report_.points = input_->size();
  report_.fixed_points = input_->size();
  Working work;
  if (!prepare(work))
    return finish(false);
  // A given model, renumbered to the working order.
  CurvatureModel::ConstPtr model;
  if (input_model_)
    model =
        input_model_->permuted(work.order, CurvatureModel::fingerprint(*work.cloud));
  const int rounds = std::max(options_.outer_iterations, 1);
  for (int round = 0; round < rounds; ++round)
    if (!runRound(work, model, round, rounds)) {
      edge_mask_.clear();
      return finish(false);
    }
  writeOutput(work, output);
  finish(true);
}

} // namespace locus

#define PCL_INSTANTIATE_NormalDrivenDenoising(T) \
  template class LOCUS_EXPORTS locus::NormalDrivenDenoising<T>;
