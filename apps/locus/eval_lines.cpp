// locus eval on a lines file (.vtk, .obj): QUALITY.md's line metrics against
// the truth of 'locus synth'.
#include "app.h"

#include <locus/io/polyline_io.h>
#include <locus/synth/ground_truth_io.h>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace locus {
namespace app {

namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

double
quantileOf(std::vector<double> v, double q)
{
  if (v.empty())
    return std::nan("");
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

double
meanOf(const std::vector<double>& v)
{
  double s = 0.0;
  for (const double x : v)
    s += x;
  return v.empty() ? std::nan("") : s / static_cast<double>(v.size());
}

/// One family's figures.
struct FamilyScore
{
  std::size_t lines{0}, samples{0};
  /// Per segment, degrees (near-umbilic truth skipped): the chord in the true
  /// tangent plane, and the chord as it is (3D).
  std::vector<double> angles, angles3d;
  double spacing{std::nan("")};  ///< median gap to the nearest other line
  double coverage{std::nan("")}; ///< truth points within `spacing` of a sample
};

/// Median gap and coverage of one family (k-d tree over its samples).
void
spacingAndCoverage(const std::vector<io::Polyline>& lines,
                   int family,
                   const synth::GroundTruth& gt,
                   FamilyScore& score)
{
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<std::uint32_t> owner;
  for (std::size_t k = 0; k < lines.size(); ++k)
    if (lines[k].family == family)
      for (const auto& p : lines[k].points) {
        cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
        owner.push_back(static_cast<std::uint32_t>(k));
      }
  if (cloud->size() < 2)
    return;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  std::vector<int> idx;
  std::vector<float> d2;
  std::vector<double> gaps;
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    tree.nearestKSearch((*cloud)[i], 64, idx, d2);
    for (std::size_t a = 0; a < idx.size(); ++a)
      if (owner[static_cast<std::size_t>(idx[a])] != owner[i]) {
        gaps.push_back(std::sqrt(static_cast<double>(d2[a])));
        break;
      }
  }
  score.spacing = quantileOf(gaps, 0.5);
  if (!std::isfinite(score.spacing))
    return;
  std::size_t covered = 0, total = 0;
  for (std::size_t i = 0; i < gt.truth.size(); ++i) {
    if (gt.outlier[i])
      continue;
    const Eigen::Vector3f p = gt.truth[i].position.cast<float>();
    ++total;
    if (tree.nearestKSearch(pcl::PointXYZ(p.x(), p.y(), p.z()), 1, idx, d2) > 0 &&
        std::sqrt(static_cast<double>(d2[0])) <= score.spacing)
      ++covered;
  }
  score.coverage =
      total ? static_cast<double>(covered) / static_cast<double>(total) : 0.0;
}

} // namespace

bool
evaluateLinesFile(const std::string& path,
                  const synth::GroundTruth& gt,
                  const Eigen::Vector3d& shift,
                  nlohmann::json& report)
{
  std::vector<io::Polyline> lines;
  if (!io::readPolylines(path, lines, nullptr) || lines.empty())
    return false;
  FamilyScore fam[2];
  double dist2 = 0.0;
  std::size_t points = 0;
  for (const io::Polyline& line : lines) {
    FamilyScore& f = fam[line.family & 1];
    ++f.lines;
    f.samples += line.points.size();
    for (std::size_t k = 0; k < line.points.size(); ++k) {
      const Eigen::Vector3d p = line.points[k].cast<double>() - shift;
      dist2 += (gt.shape->closestPoint(p).position - p).squaredNorm();
      ++points;
      if (k + 1 == line.points.size())
        continue;
      const Eigen::Vector3d q = line.points[k + 1].cast<double>() - shift;
      if ((q - p).norm() <= 0.0)
        continue;
      const auto truth = gt.shape->closestPoint(0.5 * (p + q));
      if (truth.k1 - truth.k2 <= 0.1 * std::max(std::abs(truth.k1), std::abs(truth.k2)))
        continue;
      // The chord's direction in the true tangent plane (its tilt out of the
      // plane is the samples' position noise, which the distance measures).
      const Eigen::Vector3d d = (line.family & 1) ? truth.d2 : truth.d1;
      Eigen::Vector3d t = q - p;
      t -= truth.normal * truth.normal.dot(t);
      if (t.norm() <= 0.0)
        continue;
      const double c = std::min(1.0, std::abs(d.dot(t.normalized())));
      f.angles.push_back(std::acos(c) * kDegrees);
      const double c3 = std::min(1.0, std::abs(d.dot((q - p).normalized())));
      f.angles3d.push_back(std::acos(c3) * kDegrees);
    }
  }
  const double rms =
      points ? std::sqrt(dist2 / static_cast<double>(points)) : std::nan("");
  std::printf("| metric | value |\n|---|---|\n");
  std::printf("| lines (family 0 / 1) | %zu / %zu |\n", fam[0].lines, fam[1].lines);
  std::printf("| RMS distance to the surface | %.4g (%.3f h, %.3f of the noise) |\n",
              rms,
              rms / gt.spacing,
              gt.noise_sigma > 0.0 ? rms / gt.noise_sigma : std::nan(""));
  nlohmann::json families = nlohmann::json::array();
  for (int family = 0; family < 2; ++family) {
    FamilyScore& f = fam[family];
    spacingAndCoverage(lines, family, gt, f);
    const double mean = meanOf(f.angles), p95 = quantileOf(f.angles, 0.95);
    const double mean3d = meanOf(f.angles3d);
    std::printf("| family %d tangent error mean / p95 (deg; 3D chord: %.3f) | %.3f / "
                "%.3f |\n",
                family,
                mean3d,
                mean,
                p95);
    std::printf("| family %d neighbour spacing (median) / coverage | %.4g (%.2f h) / "
                "%.4f |\n",
                family,
                f.spacing,
                f.spacing / gt.spacing,
                f.coverage);
    auto num = [](double v) {
      return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
    };
    families.push_back({{"family", family},
                        {"lines", f.lines},
                        {"samples", f.samples},
                        {"tangent_error_mean_deg", num(mean)},
                        {"tangent_error_p95_deg", num(p95)},
                        {"chord_error_mean_deg", num(mean3d)},
                        {"neighbour_spacing", num(f.spacing)},
                        {"coverage", num(f.coverage)}});
  }
  report["lines"] = {{"families", families},
                     {"rms_distance", rms},
                     {"rms_distance_over_noise",
                      gt.noise_sigma > 0.0 ? nlohmann::json(rms / gt.noise_sigma)
                                           : nlohmann::json(nullptr)}};
  return true;
}

} // namespace app
} // namespace locus
