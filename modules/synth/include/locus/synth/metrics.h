/// \file metrics.h
/// \brief The metrics of docs/quality.md, on plain arrays, so that any method
/// (LOCUS or not) can be scored.
/// \ingroup synth
#pragma once

#include <locus/common/export.h>
#include <locus/synth/shapes.h>

#include <cstddef>
#include <vector>

namespace locus {
namespace synth {

/// Per-point estimate to score; NaN k1 means "no estimate".
struct CurvatureEstimate
{
  double k1{0.0};
  double k2{0.0};
  Eigen::Vector3d d1{Eigen::Vector3d::UnitX()};
};

/// \brief Curvature errors over inliers.
/// relRMS = sqrt(sum (k1-k1*)^2 + (k2-k2*)^2) / sqrt(sum k1*^2 + k2*^2) over
/// points with a valid estimate; d1 error = mean angle in degrees modulo 180
/// between estimated and true d1, skipping points where
/// k1* - k2* < 0.1 max(|k1*|, |k2*|).
struct CurvatureErrors
{
  double rel_rms{0.0};
  double d1_error_deg{0.0};
  double valid_fraction{0.0};
  std::size_t evaluated{0}; ///< inliers considered
  std::size_t valid{0};     ///< of those, with a finite estimate
  std::size_t d1_count{0};  ///< of those, scored for d1
};

/// `truth` and `estimate` have one entry per point; `mask` (optional, same size)
/// selects the points to score (inliers).
LOCUS_EXPORTS CurvatureErrors
curvatureErrors(const std::vector<SurfacePoint>& truth,
                const std::vector<CurvatureEstimate>& estimate,
                const std::vector<bool>& mask = {});

/// \brief Outlier-removal scores. Outliers closer than `ignore_distance`
/// (3 sigma + 2 h) to the true surface count neither way.
struct OutlierScores
{
  double precision{1.0};
  double recall{1.0};
  double f1{1.0};
  std::size_t true_positives{0};
  std::size_t false_positives{0};
  std::size_t false_negatives{0};
  std::size_t ignored{0}; ///< outliers within ignore_distance of the surface
};

/// `removed[i]` the method's verdict, `is_outlier[i]` the truth,
/// `distance[i]` the point's distance to the true surface.
LOCUS_EXPORTS OutlierScores outlierScores(const std::vector<bool>& removed,
                                          const std::vector<bool>& is_outlier,
                                          const std::vector<double>& distance,
                                          double ignore_distance);

/// RMS of the distances of the positions to the shape.
LOCUS_EXPORTS double rmsDistance(const Shape& shape,
                                 const std::vector<Eigen::Vector3d>& positions);

/// Angle in degrees in [0, 90] between two lines (directions modulo 180).
LOCUS_EXPORTS double lineAngleDegrees(const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b);

} // namespace synth
} // namespace locus
