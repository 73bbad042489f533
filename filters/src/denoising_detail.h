/// \file denoising_detail.h
/// \brief Internal helpers shared by the denoising energy
/// (normal_denoising_energy.cpp) and its crease-aware targets
/// (crease_targets.cpp). Not installed.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace locus {
namespace detail {

/// True when every coordinate of `p` is finite.
inline bool
finite(const Eigen::Vector3d& p)
{
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

} // namespace detail
} // namespace locus
