/// \file local_frame.h
/// \brief Local frames every stage shares: the tangent basis of a normal, the
/// height of a point over a fitted quadric, the distance to a segment.
/// \ingroup common
#pragma once

#include <locus/common/export.h>

#include <Eigen/Core>

namespace locus {
namespace detail {

/// \brief Orthonormal tangent basis `(u, v)` of a unit normal `w`, with `v = w
/// x u` (deterministic: `u` is the world axis least aligned with `w`,
/// projected).
LOCUS_EXPORTS void
tangentBasis(const Eigen::Vector3d& w, Eigen::Vector3d& u, Eigen::Vector3d& v);

/// Distance from `x` to the segment `a -> b` (to `a` when it is a point).
inline double
pointSegmentDistance(const Eigen::Vector3d& x,
                     const Eigen::Vector3d& a,
                     const Eigen::Vector3d& b)
{
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (x - a).dot(ab) / len2 : 0.0;
  t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
  return (a + t * ab - x).norm();
}

/// \brief Height of the offset `d` (a point minus the fit's centre) over the
/// quadric of a shape operator `S = [s_uu s_uv; s_uv s_vv]` in the tangent
/// frame `(u, v)`, along the unit normal `n`: `d . n + sign t^T S t / 2`, with
/// `t` the tangent coordinates of `d - (d . n) n`. `dN = S dp`, so a sphere
/// with outward normals (`S = I / r`, `sign = 1`) bends away from them and
/// its points have height 0 to second order; `sign = -1` flips the quadric
/// with the normal.
template <typename Scalar>
Scalar
quadricHeight(const Eigen::Matrix<Scalar, 3, 1>& d,
              const Eigen::Matrix<Scalar, 3, 1>& n,
              const Eigen::Matrix<Scalar, 3, 1>& u,
              const Eigen::Matrix<Scalar, 3, 1>& v,
              Scalar s_uu,
              Scalar s_uv,
              Scalar s_vv,
              Scalar sign = Scalar(1))
{
  const Scalar z = n.dot(d);
  const Eigen::Matrix<Scalar, 3, 1> t = d - z * n;
  const Scalar a = t.dot(u), b = t.dot(v);
  const Scalar quad =
      Scalar(0.5) * (s_uu * a * a + Scalar(2) * s_uv * a * b + s_vv * b * b);
  return z + sign * quad;
}

} // namespace detail
} // namespace locus
