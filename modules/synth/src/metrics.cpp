/// \file metrics.cpp
/// \brief The metrics of docs/quality.md on plain arrays.
/// \details Choices where the formulas are silent:
///  - curvatureErrors skips points whose truth curvatures are not finite
///    (outliers) even when the mask selects them; a point's estimate is valid
///    when both k1 and k2 are finite. relRMS is NaN without a valid point and
///    +inf when the truth is flat everywhere (zero denominator) but the
///    estimate is not. The d1 error counts valid points passing the
///    anisotropy rule k1* - k2* >= 0.1 max(|k1*|, |k2*|) with k1* > k2*
///    (flat points, k1* = k2* = 0, are skipped as well) whose estimated d1 is
///    finite and non-zero; the estimate is normalised, not projected. It is
///    NaN when no point is scored.
///  - valid_fraction = valid / evaluated (0 when nothing is evaluated).
/// \ingroup synth
#include <locus/synth/metrics.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace locus {
namespace synth {

double
lineAngleDegrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b)
{
  const double na = a.norm();
  const double nb = b.norm();
  if (!(na > 0.0) || !(nb > 0.0) || !std::isfinite(na) || !std::isfinite(nb))
    return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d ua = a / na;
  const Eigen::Vector3d ub = b / nb;
  // atan2 of |sin| and |cos|: accurate for small and right angles alike.
  const double angle = std::atan2(ua.cross(ub).norm(), std::abs(ua.dot(ub)));
  return angle * 180.0 / 3.14159265358979323846;
}

CurvatureErrors
curvatureErrors(const std::vector<SurfacePoint>& truth,
                const std::vector<CurvatureEstimate>& estimate,
                const std::vector<bool>& mask)
{
  if (estimate.size() != truth.size())
    throw std::invalid_argument(
        "[locus::synth::curvatureErrors] truth and estimate differ in size");
  if (!mask.empty() && mask.size() != truth.size())
    throw std::invalid_argument(
        "[locus::synth::curvatureErrors] mask and truth differ in size");
  CurvatureErrors result;
  double numerator = 0.0;
  double denominator = 0.0;
  double angle_sum = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!mask.empty() && !mask[i])
      continue;
    const SurfacePoint& t = truth[i];
    if (!std::isfinite(t.k1) || !std::isfinite(t.k2))
      continue;
    ++result.evaluated;
    const CurvatureEstimate& e = estimate[i];
    if (!std::isfinite(e.k1) || !std::isfinite(e.k2))
      continue;
    ++result.valid;
    numerator += (e.k1 - t.k1) * (e.k1 - t.k1) + (e.k2 - t.k2) * (e.k2 - t.k2);
    denominator += t.k1 * t.k1 + t.k2 * t.k2;
    const double spread = t.k1 - t.k2;
    const double largest = std::max(std::abs(t.k1), std::abs(t.k2));
    if (!(spread > 0.0) || spread < 0.1 * largest)
      continue;
    const double angle = lineAngleDegrees(e.d1, t.d1);
    if (!std::isfinite(angle))
      continue;
    ++result.d1_count;
    angle_sum += angle;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (result.valid == 0)
    result.rel_rms = nan;
  else if (denominator > 0.0)
    result.rel_rms = std::sqrt(numerator / denominator);
  else
    result.rel_rms = numerator > 0.0 ? std::numeric_limits<double>::infinity() : 0.0;
  result.d1_error_deg =
      result.d1_count > 0 ? angle_sum / static_cast<double>(result.d1_count) : nan;
  result.valid_fraction =
      result.evaluated > 0
          ? static_cast<double>(result.valid) / static_cast<double>(result.evaluated)
          : 0.0;
  return result;
}

OutlierScores
outlierScores(const std::vector<bool>& removed,
              const std::vector<bool>& is_outlier,
              const std::vector<double>& distance,
              double ignore_distance)
{
  if (removed.size() != is_outlier.size() || distance.size() != is_outlier.size())
    throw std::invalid_argument("[locus::synth::outlierScores] removed, is_outlier and "
                                "distance differ in size");
  OutlierScores s;
  for (std::size_t i = 0; i < removed.size(); ++i) {
    if (is_outlier[i]) {
      if (distance[i] < ignore_distance) {
        ++s.ignored;
        continue;
      }
      if (removed[i])
        ++s.true_positives;
      else
        ++s.false_negatives;
    } else if (removed[i])
      ++s.false_positives;
  }
  const double tp = static_cast<double>(s.true_positives);
  const std::size_t claimed = s.true_positives + s.false_positives;
  const std::size_t actual = s.true_positives + s.false_negatives;
  s.precision = claimed > 0 ? tp / static_cast<double>(claimed) : 1.0;
  s.recall = actual > 0 ? tp / static_cast<double>(actual) : 1.0;
  s.f1 = (s.precision + s.recall) > 0.0
             ? 2.0 * s.precision * s.recall / (s.precision + s.recall)
             : 0.0;
  return s;
}

double
rmsDistance(const Shape& shape, const std::vector<Eigen::Vector3d>& positions)
{
  if (positions.empty())
    return 0.0;
  const int n = static_cast<int>(positions.size());
  std::vector<double> squared(positions.size(), 0.0);
  // Per-point results summed in order afterwards: deterministic.
#pragma omp parallel for schedule(dynamic, 256)
  for (int i = 0; i < n; ++i) {
    const double d = shape.distance(positions[i]);
    squared[i] = d * d;
  }
  double sum = 0.0;
  for (const double d2 : squared)
    sum += d2;
  return std::sqrt(sum / static_cast<double>(n));
}

} // namespace synth
} // namespace locus
