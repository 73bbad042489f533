/// \file robust_curvature_core.h
/// \brief The per-point mathematics of RobustCurvatureEstimation (paper
/// section 3), on plain arrays: minimum neighbourhood, sample equation, IRLS
/// with Geman-McClure weights, corrected normal. Compiled once; the PCL class
/// gathers neighbourhoods and calls these.
/// \ingroup features
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace locus {

/// Which form of the paper's sample equation the fit solves.
enum class SampleEquation
{
  /// The paper's three rows per pair (dn.u, dn.v, dn.w) in the six unknowns of
  /// the 3x2 normal-derivative matrix; S is its symmetrised top 2x2 block and
  /// the residual is the 3D norm. The default.
  ThreeRow,
  /// The symmetric two-row reduction: unknowns (e, f, g) of S directly,
  /// residual |dn_t - S dp_t| in the tangent plane.
  TwoRowSymmetric
};

/// \brief Options of the estimator. Lengths in multiples of the spacing `h`
/// (boundary radius) or of the local base `h_i` (operating region).
struct RobustCurvatureOptions
{
  /// k-NN candidates for the minimum neighbourhood (ALGORITHM.md: about 24).
  int candidates{24};
  /// A sector is empty when it holds no candidate within this radius (in h).
  double boundary_radius{6.0};
  /// Operating region radius, in multiples of h_i.
  double region_factor{3.0};
  SampleEquation equation{SampleEquation::ThreeRow};
  /// IRLS iteration cap and tolerance (relative Frobenius change of S).
  int max_iterations{20};
  double tolerance{1e-6};
  /// Samples with residual above trim * sigma are dropped (paper: 2 sigma).
  double trim{2.0};
  /// Floor of sigma, relative to the median |dn| of the samples (on clean data
  /// the median residual tends to zero).
  double sigma_floor{1e-3};
  /// Floor of the geometric weight 1 / (d^2 + (floor h_i)^2), d^2 the pair's
  /// mean squared distance to the centre: the paper's quadratic variance model.
  double geometric_floor{1.0};
  /// Umbilic rule (ALGORITHM.md): k1 k2 > 0 and min/max magnitude above this
  /// ratio, or flat: max |k| < flat_curvature / h.
  double umbilic_ratio{0.95};
  double flat_curvature{0.01};
  /// At most this many pairs per operating region (0 = every pair), chosen
  /// deterministically (evenly strided over the pair list). The default 1500
  /// keeps every pair of a uniform 3 h_i region (about 40 points, 780 pairs)
  /// and bounds the O(m^2) cost where noise or density inflates the region.
  std::size_t max_pairs{1500};
};

namespace detail {

/// Neighbour data of one point, relative to the centre (double precision).
struct Neighbour
{
  Eigen::Vector3d p; ///< position minus the centre position
  Eigen::Vector3d n; ///< unit normal
  std::uint32_t index;
};

/// Scratch buffers reused across points (one per thread).
struct CurvatureWorkspace
{
  std::vector<Eigen::Vector2d> a;    ///< projected dp per sample
  std::vector<Eigen::Vector3d> b;    ///< dn in the frame per sample
  std::vector<double> geo;           ///< geometric weight per sample
  std::vector<double> w;             ///< combined weight per sample
  std::vector<double> gm;            ///< Geman-McClure weight per sample (0 trimmed)
  std::vector<double> r;             ///< residuals
  std::vector<double> scratch;       ///< for the median
  std::vector<std::uint16_t> pj, pk; ///< pair endpoints (region positions)
};

/// Orthonormal tangent basis of a unit normal (deterministic).
LOCUS_EXPORTS void
tangentBasis(const Eigen::Vector3d& w, Eigen::Vector3d& u, Eigen::Vector3d& v);

/// \brief Tangent basis with `u` along the projection of the nearest candidate
/// (the sectors then turn with the cloud: rotation-equivariant, independent of
/// the world axes); falls back to tangentBasis when no candidate projects.
LOCUS_EXPORTS void alignedTangentBasis(const Eigen::Vector3d& w,
                                       const std::vector<Neighbour>& candidates,
                                       Eigen::Vector3d& u,
                                       Eigen::Vector3d& v);

/// \brief Six-sector minimum neighbourhood.
/// \param candidates neighbours sorted by distance (centre excluded)
/// \param w centre normal; \param threshold sector-emptiness radius (absolute)
/// \param chosen positions in `candidates` of the chosen points (<= 6)
/// \return true when two or more contiguous sectors are empty (boundary)
LOCUS_EXPORTS bool minimumNeighbourhood(const std::vector<Neighbour>& candidates,
                                        const Eigen::Vector3d& u,
                                        const Eigen::Vector3d& v,
                                        double threshold,
                                        std::vector<int>& chosen);

/// Result of the robust fit at one point.
struct FitResult
{
  bool ok{false};
  Eigen::Matrix<double, 3, 2> G{Eigen::Matrix<double, 3, 2>::Zero()};
  double sigma{0.0};
  double confidence{0.0};
  int iterations{0};
};

/// \brief Least squares (weights `w`, or all 1 when empty) of the sample
/// equation over the samples in `ws`; false when the system is degenerate.
LOCUS_EXPORTS bool solveSampleEquation(const CurvatureWorkspace& ws,
                                       const std::vector<double>& w,
                                       SampleEquation equation,
                                       Eigen::Matrix<double, 3, 2>& G);

/// \brief Fills the samples of every pair among `points` (positions relative to
/// the centre), in the frame (u, v, w). Pairs with coincident points are
/// skipped. `h_i` sets the geometric-weight floor.
LOCUS_EXPORTS void buildSamples(const std::vector<Neighbour>& points,
                                const Eigen::Vector3d& u,
                                const Eigen::Vector3d& v,
                                const Eigen::Vector3d& w,
                                double h_i,
                                const RobustCurvatureOptions& opt,
                                CurvatureWorkspace& ws);

/// \brief IRLS with Geman-McClure weights from the initial guess `G`.
LOCUS_EXPORTS FitResult robustFit(const Eigen::Matrix<double, 3, 2>& initial,
                                  const RobustCurvatureOptions& opt,
                                  CurvatureWorkspace& ws);

/// Median by selection (reorders `values`).
LOCUS_EXPORTS double median(std::vector<double>& values);

/// Second half of estimatePoint once the region is known (non-template).
LOCUS_EXPORTS bool estimateFromRegion(const Eigen::Vector3d& w,
                                      const Eigen::Vector3d& u,
                                      const Eigen::Vector3d& v,
                                      std::uint32_t centre_index,
                                      const std::vector<Neighbour>& candidates,
                                      const std::vector<int>& chosen,
                                      bool boundary,
                                      double h_i,
                                      const std::vector<Neighbour>& region,
                                      double spacing,
                                      const RobustCurvatureOptions& opt,
                                      CurvatureWorkspace& ws,
                                      CurvatureRecord& record,
                                      std::vector<float>& region_weights);

/// \brief The whole estimate at one point.
/// \param candidates k-NN candidates (relative, sorted by distance, centre out)
/// \param region_of callback filling the operating region (relative positions,
///        centre included with p = 0) for a radius
/// \param spacing the cloud's h
/// \param record out: the curvature record
/// \param minimum out: cloud indices of the minimum neighbourhood
/// \param region_indices, region_weights out: w_i[p_j] normalised to sum 1
template <typename RegionFn>
bool
estimatePoint(const Eigen::Vector3d& normal,
              std::uint32_t centre_index,
              const std::vector<Neighbour>& candidates,
              RegionFn&& region_of,
              double spacing,
              const RobustCurvatureOptions& opt,
              CurvatureWorkspace& ws,
              std::vector<Neighbour>& region,
              CurvatureRecord& record,
              std::vector<std::uint32_t>& minimum,
              std::vector<std::uint32_t>& region_indices,
              std::vector<float>& region_weights)
{
  record = CurvatureRecord();
  minimum.clear();
  region_indices.clear();
  region_weights.clear();
  const double nn = normal.norm();
  if (!(nn > 1e-12) || !normal.allFinite())
    return false;
  const Eigen::Vector3d w = normal / nn;
  Eigen::Vector3d u, v;
  alignedTangentBasis(w, candidates, u, v);
  std::vector<int> chosen;
  const bool boundary =
      minimumNeighbourhood(candidates, u, v, opt.boundary_radius * spacing, chosen);
  if (chosen.size() < 2)
    return false;
  double h_i = 0.0;
  for (int c : chosen) {
    h_i += candidates[static_cast<std::size_t>(c)].p.norm();
    minimum.push_back(candidates[static_cast<std::size_t>(c)].index);
  }
  h_i /= static_cast<double>(chosen.size());
  if (!(h_i > 0.0))
    return false;
  region_of(opt.region_factor * h_i, region);
  for (const auto& q : region)
    region_indices.push_back(q.index);
  return estimateFromRegion(w,
                            u,
                            v,
                            centre_index,
                            candidates,
                            chosen,
                            boundary,
                            h_i,
                            region,
                            spacing,
                            opt,
                            ws,
                            record,
                            region_weights);
}

} // namespace detail
} // namespace locus
