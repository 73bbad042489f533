/// \file point_types.h
/// \brief The LOCUS point types and the `flags` bit set of the file contract.
/// \ingroup common
///
/// Field names follow docs/architecture.md's file contract, so a PCD written
/// by the `locus` tool loads into these types and `pcl_viewer` colours by any
/// field (`k1`, `k2`, `confidence`, `flags`, ...).
#pragma once

#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include <cstdint>

namespace locus {

/// \brief Bits of the `flags` field.
enum PointFlag : std::uint32_t
{
  FLAG_NONE = 0u,
  FLAG_BOUNDARY = 1u,      ///< boundary point (two or more contiguous empty sectors)
  FLAG_UMBILIC = 2u,       ///< umbilic: no significant anisotropy (k1 = k2 within
                           ///< the fit's error), or flat
  FLAG_OUTLIER = 4u,       ///< rejected as an outlier
  FLAG_NOT_ESTIMATED = 8u, ///< no estimate (too little support, bad input)
  FLAG_FLAT = 16u          ///< flat: neither curvature significantly non-zero
                           ///< (always with FLAG_UMBILIC)
};

/// \brief A point with its normal and its principal curvatures.
/// \details Fields: `x y z normal_x normal_y normal_z k1 k2 d1_x d1_y d1_z
/// d2_x d2_y d2_z confidence flags aniso_sigma scale`. `k1 >= k2` are signed curvatures
/// in 1/length with the convention dN = S dp (a sphere with outward normals has `k1 =
/// k2 = +1/r`); `d1` is the direction of `k1`, `d2 = n x d1`. A point that could not be
/// estimated has NaN curvature fields and `FLAG_NOT_ESTIMATED`. `aniso_sigma` is the
/// standard error of `k1 - k2` (1/length, NaN when not known): `(k1 - k2) /
/// aniso_sigma` says how many standard errors the anisotropy, and so the principal
/// directions, stand from noise. `scale` is the radius (length units) of the operating
/// region the estimate used: chosen per point with
/// RobustCurvatureOptions::select_scale, else `region_factor h_i` (NaN when not
/// estimated).
///
/// \code
/// pcl::PointCloud<locus::PointCurvature> cloud;
/// pcl::io::loadPCDFile("torus_curvature.pcd", cloud);
/// bool umbilic = cloud[0].flags & locus::FLAG_UMBILIC;
/// \endcode
struct EIGEN_ALIGN16 PointCurvature
{
  PCL_ADD_POINT4D;  // x y z (+ padding)
  PCL_ADD_NORMAL4D; // normal_x normal_y normal_z (+ padding)
  float k1;
  float k2;
  float d1_x;
  float d1_y;
  float d1_z;
  float d2_x;
  float d2_y;
  float d2_z;
  float confidence;
  std::uint32_t flags;
  float aniso_sigma;
  float scale;

  PointCurvature() : x(0.f), y(0.f), z(0.f), normal_x(0.f), normal_y(0.f), normal_z(0.f)
  {
    data[3] = 1.f;
    data_n[3] = 0.f;
    k1 = k2 = 0.f;
    d1_x = d1_y = d1_z = 0.f;
    d2_x = d2_y = d2_z = 0.f;
    confidence = 0.f;
    flags = FLAG_NONE;
    aniso_sigma = 0.f;
    scale = 0.f;
  }

  /// Principal direction d1 as an Eigen map.
  Eigen::Map<Eigen::Vector3f> getD1Vector3fMap()
  {
    return Eigen::Map<Eigen::Vector3f>(&d1_x);
  }
  Eigen::Map<const Eigen::Vector3f> getD1Vector3fMap() const
  {
    return Eigen::Map<const Eigen::Vector3f>(&d1_x);
  }
  /// Principal direction d2 as an Eigen map.
  Eigen::Map<Eigen::Vector3f> getD2Vector3fMap()
  {
    return Eigen::Map<Eigen::Vector3f>(&d2_x);
  }
  Eigen::Map<const Eigen::Vector3f> getD2Vector3fMap() const
  {
    return Eigen::Map<const Eigen::Vector3f>(&d2_x);
  }

  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

} // namespace locus

// clang-format off
POINT_CLOUD_REGISTER_POINT_STRUCT(locus::PointCurvature,
    (float, x, x)
    (float, y, y)
    (float, z, z)
    (float, normal_x, normal_x)
    (float, normal_y, normal_y)
    (float, normal_z, normal_z)
    (float, k1, k1)
    (float, k2, k2)
    (float, d1_x, d1_x)
    (float, d1_y, d1_y)
    (float, d1_z, d1_z)
    (float, d2_x, d2_x)
    (float, d2_y, d2_y)
    (float, d2_z, d2_z)
    (float, confidence, confidence)
    (std::uint32_t, flags, flags)
    (float, aniso_sigma, aniso_sigma)
    (float, scale, scale))

// clang-format on
