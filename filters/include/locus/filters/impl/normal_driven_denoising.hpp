/// \file normal_driven_denoising.hpp
/// \brief Template definitions of NormalDrivenDenoising.
#pragma once

#include <locus/common/threads.h>

#include <locus/common/point_tests.h>

#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/normal_driven_denoising.h>

#include <pcl/common/io.h>

#include <pcl/common/point_tests.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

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
void
NormalDrivenDenoising<PointT>::applyFilter(PointCloud& output)
{
  const auto start = std::chrono::steady_clock::now();
  ok_ = false;
  initial_energy_ = final_energy_ = 0.0;
  iterations_ = 0;
  summary_.clear();
  fixed_points_ = 0;
  triangles_ = 0;
  retargeted_ = 0;
  edge_points_ = 0;
  zone_points_ = 0;
  edge_mask_.clear();
  noise_scale_ = 0.0;
  last_model_.reset();
  auto finish = [&]() {
    seconds_ =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  // Same count and order, every field copied; only xyz and normals change.
  output = *input_;
  const std::size_t n = input_->size();
  fixed_points_ = n;

  std::vector<std::uint8_t> valid(n, 0), in_indices(n, 0), duplicate(n, 0);
  for (const auto idx : *indices_)
    if (idx >= 0 && static_cast<std::size_t>(idx) < n)
      in_indices[static_cast<std::size_t>(idx)] = 1;
  std::vector<std::uint32_t> order;
  for (std::size_t i = 0; i < n; ++i)
    if (detail::isValidDenoisingInput((*input_)[i])) {
      valid[i] = 1;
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
      duplicate[order[k]] = 1;
    else
      ++usable;
  }
  if (usable < 7) {
    PCL_ERROR("[locus::%s::applyFilter] %zu distinct valid points (finite xyz and a "
              "non-zero normal); at least 7 are needed: the output is the input\n",
              this->getClassName().c_str(),
              usable);
    finish();
    return;
  }

  CurvatureModel::ConstPtr model;
  if (input_model_) {
    if (!input_model_->matches(*input_)) {
      PCL_ERROR("[locus::%s::applyFilter] the curvature model (%zu records) does not "
                "match the input cloud (%zu points): the output is the input\n",
                this->getClassName().c_str(),
                input_model_->size(),
                n);
      finish();
      return;
    }
    model = input_model_;
  }

  // The working cloud the estimator sees: xyz and normals of the input.
  auto working = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(*input_, *working); // xyz and normals (curvature 0)
  working->is_dense = std::all_of(valid.begin(), valid.end(), [](bool v) { return v; });
  std::vector<Eigen::Vector3d> positions(n), input_normals(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d nrm =
        (*working)[i].getNormalVector3fMap().template cast<double>();
    const double len = nrm.norm();
    input_normals[i] =
        valid[i] && len > 1e-12
            ? Eigen::Vector3d(nrm / len)
            : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  for (std::size_t i = 0; i < n; ++i)
    positions[i] = (*working)[i].getVector3fMap().template cast<double>();

  const int rounds = std::max(options_.outer_iterations, 1);
  std::vector<std::uint8_t> free(n, 0), centre_ok(n, 0);
  std::vector<Eigen::Vector3d> targets;
  std::vector<std::uint8_t> seeds;
  double first_noise_scale = 0.0;
  for (int round = 0; round < rounds; ++round) {
    if (!model) {
      RobustCurvatureEstimation<pcl::PointNormal,
                                pcl::PointNormal,
                                pcl::PrincipalCurvatures>
          est(threads_);
      est.setOptions(curvature_options_);
      if (curvature_passes_ > 0)
        est.setPasses(curvature_passes_);
      if (spacing_ > 0)
        est.setSpacing(spacing_);
      est.setInputCloud(working);
      est.setInputNormals(working);
      pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
      est.compute(curvatures);
      model = est.getModel();
      if (!model || model->size() != n) {
        PCL_ERROR("[locus::%s::applyFilter] curvature estimation failed: the output "
                  "is the input\n",
                  this->getClassName().c_str());
        output = *input_;
        finish();
        return;
      }
    }
    std::size_t n_free = 0;
    for (std::size_t i = 0; i < n; ++i) {
      centre_ok[i] = valid[i] && !duplicate[i];
      free[i] = centre_ok[i] && in_indices[i] && (*model)[i].estimated();
      n_free += free[i];
    }
    const double h = spacing_ > 0 ? spacing_ : model->spacing();
    // The tangential bound is shared by the outer iterations, so that it
    // bounds the total drift.
    NormalDenoisingOptions round_options = options_;
    round_options.tangent_bound = options_.tangent_bound / rounds;
    // Later outer iterations keep the first one's noise scale: the input's
    // noise, not the residual of a half-denoised cloud (whose edges still
    // carry more of it than its faces).
    if (!(options_.noise_scale > 0) && first_noise_scale > 0)
      round_options.noise_scale = first_noise_scale;
    // The energy of this outer iteration; `seeds` marks its crease zone.
    // The first outer iteration finds its zone with a trial energy that stops
    // after the crease choice.
    auto makeEnergy = [&](const std::vector<std::uint8_t>& zone_seeds, bool trial) {
      return detail::NormalDenoisingEnergy(positions,
                                           free,
                                           *model,
                                           centre_ok,
                                           h,
                                           round_options,
                                           threads_,
                                           options_.crease_input_candidates
                                               ? input_normals
                                               : std::vector<Eigen::Vector3d>(),
                                           zone_seeds,
                                           trial);
    };
    if (round == 0 && options_.crease_zones && options_.crease_targets)
      seeds = makeEnergy({}, true).coherentEdgePoints(
          *model, options_.crease_zone_angle, options_.crease_zone_support);
    const detail::NormalDenoisingEnergy energy = makeEnergy(seeds, false);
    std::function<bool(double)> progress;
    if (progress_)
      progress = [this, round, rounds](double f) {
        return progress_((static_cast<double>(round) + f) / rounds);
      };
    std::vector<double> x;
    const detail::NormalDenoisingSolveResult result =
        detail::solveNormalDenoising(energy, round_options, x, progress);
    if (result.cancelled) {
      PCL_WARN("[locus::%s::applyFilter] cancelled: the output is the input\n",
               this->getClassName().c_str());
      output = *input_;
      finish();
      return;
    }
    energy.positions(x.data(), positions);
    // Coherent edge points: the next outer iteration's crease zone, and the
    // edge points snapped without the drift limit.
    std::vector<std::uint8_t> coherent;
    if (options_.crease_zones && options_.crease_targets)
      coherent = energy.coherentEdgePoints(
          *model, options_.crease_zone_angle, options_.crease_zone_support);
    // The last outer iteration places its edge points on their faces' line.
    if (round + 1 == rounds && options_.crease_snap && options_.crease_targets &&
        options_.crease_wedge && options_.crease_two_face &&
        options_.motion != DenoisingMotion::AlongNormal) {
      std::vector<Eigen::Vector3d> origin(n);
      for (std::size_t i = 0; i < n; ++i)
        origin[i] = (*input_)[i].getVector3fMap().template cast<double>();
      energy.snapEdgePoints(positions,
                            *model,
                            origin,
                            options_.crease_snap_limit * h,
                            options_.crease_zones ? coherent
                                                  : std::vector<std::uint8_t>());
    }
    // Positions are stored in float: round now, so that the next round's model
    // and the energy see the same cloud.
    for (std::size_t i = 0; i < n; ++i)
      if (free[i]) {
        auto& q = (*working)[i];
        q.getVector3fMap() = positions[i].template cast<float>();
        positions[i] = q.getVector3fMap().template cast<double>();
      }
    if (round == 0) {
      initial_energy_ = result.initial_energy;
      first_noise_scale = energy.noiseScale();
    }
    final_energy_ = result.final_energy;
    iterations_ += result.iterations;
    summary_ +=
        "outer iteration " + std::to_string(round + 1) + ": " + result.summary + "\n";
    triangles_ = energy.numTriangles();
    retargeted_ = energy.numRetargeted();
    edge_points_ = energy.numEdgePoints();
    edge_mask_ = energy.edgePointMask();
    if (round == 0)
      noise_scale_ = energy.noiseScale();
    targets = energy.targetNormals();
    fixed_points_ = n - n_free;
    last_model_ = model;
    zone_points_ = energy.numZonePoints();
    seeds = coherent;
    if (round + 1 < rounds) {
      // The next round re-estimates on the moved points, starting from the
      // target normals of this one.
      for (std::size_t i = 0; i < n; ++i)
        if (free[i] && targets[i].allFinite())
          (*working)[i].getNormalVector3fMap() = targets[i].template cast<float>();
      model.reset();
    }
  }

  for (std::size_t i = 0; i < n; ++i) {
    if (!free[i])
      continue;
    auto& o = output[i];
    const auto& q = (*working)[i];
    o.x = q.x;
    o.y = q.y;
    o.z = q.z;
    const Eigen::Vector3f nrm =
        targets[i].allFinite() ? Eigen::Vector3f(targets[i].template cast<float>())
                               : Eigen::Vector3f((*last_model_)[i].corrected_normal);
    o.normal_x = nrm.x();
    o.normal_y = nrm.y();
    o.normal_z = nrm.z();
  }
  ok_ = true;
  finish();
}

} // namespace locus

#define PCL_INSTANTIATE_NormalDrivenDenoising(T) \
  template class LOCUS_EXPORTS locus::NormalDrivenDenoising<T>;
