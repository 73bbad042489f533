/// \file bench_common.h
/// \brief Shared pieces of the curvature benchmarks: synthetic clouds with
/// ground truth, the LOCUS and PCL adapters, scoring.
/// \details Every adapter returns one estimate per input point in LOCUS's
/// convention (ALGORITHM.md): signed curvatures with dN = S dp, so a sphere
/// with outward normals has k1 = k2 = +1/r; k1 >= k2; d1 the direction of k1.
/// A peer's own orientation is turned into this one with the cloud's normal
/// (each adapter documents how), and `curvature_accuracy --selftest` checks the
/// result on the clean sphere (sign), cylinder (order) and torus (direction).
#pragma once

#include <locus/features/robust_curvature_core.h>
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace locus_bench {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A synthetic cloud ready for every method.
struct BenchCloud
{
  locus::synth::SynthCloud synth;
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud; ///< positions and normals
  std::vector<locus::synth::SurfacePoint> truth;
  /// Points scored: inliers off the shape's rim band (truth.boundary), the
  /// same mask for every method.
  std::vector<bool> mask;
  double noise_h{0.0};
  bool exact_normals{false};
  double outlier_fraction{0.0};
};

/// Generates `shape` (default parameters of locus::synth::makeShape) with the
/// given noise in units of h, normal mode and uniform outlier fraction.
BenchCloud makeBenchCloud(const std::string& shape,
                          std::size_t points,
                          double noise_h,
                          bool exact_normals,
                          double outlier_fraction,
                          std::uint64_t seed,
                          int pca_k = 16);

/// The output of one method on one cloud.
struct MethodOutput
{
  std::vector<locus::synth::CurvatureEstimate> estimate; ///< NaN k1 = none
  double seconds{0.0}; ///< wall clock of the estimate alone
  int threads{1};
  /// LOCUS only: mean IRLS iterations of the final fits and mean
  /// operating-region size (points), NaN for peers.
  double mean_iterations{kNaN};
  double mean_region{kNaN};
};

/// A benchmark row's method.
struct Method
{
  std::string name;
  bool reports_values{true};    ///< false: relRMS is "n/a"
  bool reports_direction{true}; ///< false: d1 error is "n/a"
  std::function<MethodOutput(const BenchCloud&)> run;
};

/// One LOCUS configuration.
struct LocusConfig
{
  locus::RobustCurvatureOptions options;
  int passes{0}; ///< 0 = the class's default
};

/// LOCUS RobustCurvatureEstimation (PointNormal in, PointCurvature out; its
/// output is already in the convention).
MethodOutput runLocus(const BenchCloud& c, const LocusConfig& config, int threads);

/// PCL PrincipalCurvaturesEstimation with k nearest neighbours (k > 0) or a
/// radius (absolute length, k = 0); single-threaded (PCL 1.13 has no OpenMP
/// variant). Its pc1/pc2 are eigenvalues of the projected-normal covariance,
/// not curvatures: only its direction (principal_curvature_xyz, the direction
/// of largest normal variation, i.e. of the largest |k|) is comparable, and it
/// is returned as d1 (k1 = pc1, k2 = pc2 only mark the estimate valid).
MethodOutput runPclPrincipalCurvatures(const BenchCloud& c, int k, double radius);

/// Consistency check of the MLS adapter (filled when requested): the largest
/// difference between PCL's calculatePrincipalCurvatures() and the adapter's
/// own eigen-decomposition of the same polynomial, over the valid points.
struct MlsCheck
{
  double max_value_mismatch{0.0};
  std::size_t checked{0};
  /// Points where PCL's value was NaN (sqrt of a slightly negative H^2 - K at
  /// umbilics) and the eigenvalues were used instead.
  std::size_t nan_fallbacks{0};
};

/// PCL MovingLeastSquares (order 2, search radius `radius` absolute,
/// setCacheMLSResults, setComputeNormals, projection SIMPLE, no upsampling):
/// one MLSResult per input point; curvatures from
/// MLSResult::calculatePrincipalCurvatures(u, v) at the query point's own
/// MLS coordinates (u, v) (PCL 1.13 centres the frame on the projection of
/// the query point, so u = v = 0); see the .cpp for sign and direction.
MethodOutput
runPclMls(const BenchCloud& c, double radius, int threads, MlsCheck* check = nullptr);

/// Errors of an estimate over the cloud's mask.
locus::synth::CurvatureErrors score(const BenchCloud& c, const MethodOutput& out);

/// Number of threads OpenMP would use (the default of every adapter).
int defaultThreads();

/// "0", "0.1h", ...
std::string noiseLabel(double noise_h);

} // namespace locus_bench
