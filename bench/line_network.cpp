/// \file line_network.cpp
/// \brief The network of lines of curvature over a whole cloud, as users run
/// it (`locus lines`: the default Pipeline on raw input, then
/// CurvatureLineTracer::traceNetwork with its defaults), against the exact
/// lines of the test shapes, with the mesh route (mesh_route.h: PCL Poisson,
/// libigl-style quadric curvature, face-to-face streamlines) in the same run
/// on the same clouds, scored by the same code.
///
/// Scoring, identical for both: every line is resampled every h of arc
/// length; at each sample the closest point of the analytic shape gives the
/// truth. Tangent error: the angle between the line's chord there (the
/// segment through the sample) projected into the true tangent plane and the
/// true direction of the family, near-umbilic and flat truth skipped
/// (QUALITY.md; `<=`, so the cube's faces are not scored);
/// "3D" is the same angle without the projection (the chord's out-of-plane
/// wiggle from the samples' noise included). Distance: RMS of the samples to
/// the true surface over the noise sigma. Off data: share of samples farther
/// than 4 h from every input point (lines over holes the mesh filled; h is
/// the mean neighbour distance, so a uniform sampling leaves no such sample).
///
/// Usage: line_network [--quick] [--shape NAME] [--points N] [--threads T]
///                     [--rings R] [--seeds K] [--no-peer]
///                     [--noise N (h; negative: percent of the diagonal)]
///                     [--holes K] [--smoothing A]
///
/// `--shape failures`: only the rows where the mesh route fails (a torus
/// with holes, the cube).
#include "line_clouds.h"
#include "mesh_route.h"

#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/pipeline.h>
#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

struct Settings
{
  std::size_t points{20000};
  std::string shape;
  int threads{2};
  int rings{5};  ///< the peer's quadric fit (libigl's default neighbourhood)
  int seeds{12}; ///< the peer's seeds (both families from each)
  int holes{0};
  bool peer{true};
  bool quick{false};
  bool noise_given{false};
  double noise{0.0};
  double smoothing{-1.0}; ///< >= 0: the direction field's smoothing weight
};

double
since(std::chrono::steady_clock::time_point t)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// The scores of one method on one cloud.
struct Score
{
  std::vector<double> in_plane[2]; ///< per family, per sample (degrees)
  double chord3d{0.0};
  std::size_t chord3d_n{0};
  double own{0.0}; ///< the line's own direction estimate (LOCUS only)
  std::size_t own_n{0};
  double dist2{0.0};
  std::size_t samples{0}, off_data{0};
  std::size_t lines[2]{0, 0};
  double length{0.0};
};

double
mean(const std::vector<double>& v)
{
  double s = 0.0;
  for (const double x : v)
    s += x;
  return v.empty() ? 0.0 : s / v.size();
}

double
p95(std::vector<double> v)
{
  if (v.empty())
    return 0.0;
  const auto k = static_cast<std::size_t>(0.95 * (v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

/// Scores the polyline `P` of `family` (closed: P.back() == P.front()) on
/// samples every h.
void
scorePolyline(Score& s,
              const std::vector<Eigen::Vector3d>& P,
              int family,
              const locus::synth::Shape& shape,
              const pcl::KdTreeFLANN<pcl::PointXYZ>& data,
              double h)
{
  ++s.lines[family & 1];
  double length = 0.0, next = 0.0;
  pcl::Indices idx(1);
  std::vector<float> d2(1);
  for (std::size_t i = 0; i + 1 < P.size(); ++i) {
    const Eigen::Vector3d e = P[i + 1] - P[i];
    const double len = e.norm();
    if (len <= 0.0)
      continue;
    const Eigen::Vector3d chord = e / len;
    for (; next <= length + len; next += h) {
      const Eigen::Vector3d p = P[i] + ((next - length) / len) * e;
      const auto t = shape.closestPoint(p);
      s.dist2 += (t.position - p).squaredNorm();
      ++s.samples;
      const pcl::PointXYZ q(static_cast<float>(p.x()),
                            static_cast<float>(p.y()),
                            static_cast<float>(p.z()));
      if (data.nearestKSearch(q, 1, idx, d2) == 1 && d2[0] > 16.0 * h * h)
        ++s.off_data;
      if (t.k1 - t.k2 <= 0.1 * std::max(std::abs(t.k1), std::abs(t.k2)))
        continue;
      const Eigen::Vector3d d = family == 0 ? t.d1 : t.d2;
      const Eigen::Vector3d flat = chord - chord.dot(t.normal) * t.normal;
      if (flat.norm() > 1e-12)
        s.in_plane[family & 1].push_back(
            std::acos(std::min(1.0, std::abs(d.dot(flat.normalized())))) * kDeg);
      s.chord3d += std::acos(std::min(1.0, std::abs(d.dot(chord)))) * kDeg;
      ++s.chord3d_n;
    }
    length += len;
  }
  s.length += length;
}

/// The line's own direction estimate at each of its samples.
void
scoreOwn(Score& s, const locus::CurvatureLine& line, const locus::synth::Shape& shape)
{
  for (const auto& x : line.samples) {
    const auto t = shape.closestPoint(x.position.cast<double>());
    if (t.k1 - t.k2 <= 0.1 * std::max(std::abs(t.k1), std::abs(t.k2)))
      continue;
    const Eigen::Vector3d d = line.family == 0 ? t.d1 : t.d2;
    s.own +=
        std::acos(std::min(1.0, std::abs(d.dot(x.direction.cast<double>())))) * kDeg;
    ++s.own_n;
  }
}

/// The common columns of a row; `extra` is the method's own tail.
void
printScore(const std::string& name,
           const std::string& noise,
           const std::string& method,
           const Score& s,
           double h,
           double sigma,
           const std::string& extra)
{
  const double rms = std::sqrt(s.dist2 / std::max<std::size_t>(1, s.samples));
  char over[32] = "-";
  if (sigma > 0.0)
    std::snprintf(over, sizeof over, "%.3f", rms / sigma);
  std::printf("| %s | %s | %s | %zu + %zu | %.2f / %.2f | %.2f / %.2f | %.2f | %s | "
              "%.4f h | %s | %.3f | %.1f h | %s |\n",
              name.c_str(),
              noise.c_str(),
              method.c_str(),
              s.lines[0],
              s.lines[1],
              mean(s.in_plane[0]),
              p95(s.in_plane[0]),
              mean(s.in_plane[1]),
              p95(s.in_plane[1]),
              s.chord3d / std::max<std::size_t>(1, s.chord3d_n),
              s.own_n ? std::to_string(s.own / s.own_n).substr(0, 4).c_str() : "-",
              rms / h,
              over,
              static_cast<double>(s.off_data) / std::max<std::size_t>(1, s.samples),
              s.length / h,
              extra.c_str());
  std::fflush(stdout);
}

/// LOCUS: the Pipeline, then the network; false when a step failed.
bool
runLocus(const Settings& set,
         const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
         const locus::synth::Shape& shape,
         const pcl::KdTreeFLANN<pcl::PointXYZ>& data,
         double h,
         Score& score,
         std::string& extra)
{
  locus::Pipeline pipeline(set.threads);
  auto po = pipeline.getOptions();
  if (set.smoothing >= 0.0)
    po.direction_options.smoothing = set.smoothing;
  pipeline.setOptions(po);
  locus::PipelineResult chain;
  if (!pipeline.run(cloud, chain)) {
    extra = "failed: " + pipeline.getReport().message;
    return false;
  }
  const auto& pr = pipeline.getReport();
  locus::CurvatureLineTracer<pcl::PointNormal> tracer(set.threads);
  tracer.setInputCloud(chain.cloud);
  tracer.setCurvatureModel(chain.model);
  locus::CurvatureLines lines;
  const auto t = std::chrono::steady_clock::now();
  if (!tracer.traceNetwork(lines)) {
    extra = "failed: " + tracer.getReport().message;
    return false;
  }
  const double trace_s = since(t);
  std::size_t steps = 0;
  std::map<std::string, std::size_t> stops;
  for (const auto& line : lines.lines) {
    std::vector<Eigen::Vector3d> P;
    for (const auto& x : line.samples)
      P.push_back(x.position.cast<double>());
    if (line.closed && !P.empty())
      P.push_back(P.front());
    scorePolyline(score, P, line.family, shape, data, h);
    scoreOwn(score, line, shape);
    steps += line.stats.steps;
    if (line.closed)
      ++stops["closed"];
    else {
      ++stops[locus::toString(line.stop_start)];
      ++stops[locus::toString(line.stop_end)];
    }
  }
  const double total = pr.normals_seconds + pr.outliers_seconds + pr.denoising_seconds +
                       pr.field_seconds + trace_s;
  char buf[512];
  std::snprintf(buf,
                sizeof buf,
                "%.2f / %.2f | %.1f | %.1f + %.1f + %.1f + %.1f + %.1f | %.0f | ",
                lines.coverage[0],
                lines.coverage[1],
                total,
                pr.normals_seconds,
                pr.outliers_seconds,
                pr.denoising_seconds,
                pr.field_seconds,
                trace_s,
                steps > 0 ? 1e6 * trace_s / steps : 0.0);
  extra = buf;
  std::string s;
  for (const auto& [reason, count] : stops)
    s += (s.empty() ? "" : ", ") + reason + " " + std::to_string(count);
  extra += s;
  return true;
}

void
runCloud(const Settings& set, const std::string& name, double noise, int holes)
{
  const auto lc = locus_bench::makeLineCloud(
      name, set.points, noise, locus::synth::NormalMode::Pca, holes);
  const auto& shape = lc.shape;
  const auto& synth = lc.synth;
  const auto& cloud = lc.cloud;
  const double h = lc.h, diag = lc.diag;
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : *cloud)
    xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  pcl::KdTreeFLANN<pcl::PointXYZ> data;
  data.setInputCloud(xyz);
  std::string noise_label = lc.label;
  if (holes > 0)
    noise_label += ", " + std::to_string(holes) + " holes";
  Score ours;
  std::string extra;
  runLocus(set, cloud, *shape, data, h, ours, extra);
  printScore(name, noise_label, "LOCUS", ours, h, synth.noise_sigma, extra);
  if (!set.peer)
    return;
  std::vector<Eigen::Vector3d> seeds;
  for (int k = 0; k < set.seeds; ++k)
    seeds.push_back(synth.points[(k * 7919u + 13u) % cloud->size()].position);
  for (const int depth : {6, 8}) {
    locus_bench::MeshRouteOptions o;
    o.depth = depth;
    o.rings = set.rings;
    o.threads = set.threads;
    const auto route = locus_bench::runMeshRoute(cloud, seeds, o, h, diag);
    Score s;
    std::map<std::string, std::size_t> stops;
    for (const auto& line : route.lines) {
      scorePolyline(s, line.points, line.family, *shape, data, h);
      if (line.closed)
        ++stops["closed"];
      else {
        ++stops[line.start];
        ++stops[line.end];
      }
    }
    char buf[256];
    std::snprintf(buf,
                  sizeof buf,
                  "- | %.1f | mesh %.1f + curvature %.1f + trace %.1f | - | ",
                  route.mesh_s + route.curvature_s + route.trace_s,
                  route.mesh_s,
                  route.curvature_s,
                  route.trace_s);
    std::string tail = buf;
    std::string st;
    for (const auto& [reason, count] : stops)
      st += (st.empty() ? "" : ", ") + reason + " " + std::to_string(count);
    printScore(name,
               noise_label,
               locus_bench::meshRouteName(depth) + ", " + std::to_string(set.rings) +
                   "-ring",
               s,
               h,
               synth.noise_sigma,
               tail + st);
  }
}

} // namespace

int
main(int argc, char** argv)
{
  Settings set;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--points")
      set.points = static_cast<std::size_t>(std::atol(next().c_str()));
    else if (a == "--shape")
      set.shape = next();
    else if (a == "--threads")
      set.threads = std::atoi(next().c_str());
    else if (a == "--rings")
      set.rings = std::atoi(next().c_str());
    else if (a == "--seeds")
      set.seeds = std::atoi(next().c_str());
    else if (a == "--holes")
      set.holes = std::atoi(next().c_str());
    else if (a == "--smoothing")
      set.smoothing = std::atof(next().c_str());
    else if (a == "--no-peer")
      set.peer = false;
    else if (a == "--quick")
      set.quick = true;
    else if (a == "--noise") {
      set.noise = std::atof(next().c_str());
      set.noise_given = true;
    } else {
      std::fprintf(stderr,
                   "usage: line_network [--quick] [--shape NAME] [--points N] "
                   "[--threads T] [--rings R] [--seeds K] [--no-peer] [--noise N] "
                   "[--holes K] [--smoothing A]\n");
      return 2;
    }
  }
  std::printf("# line_network: %zu points, PCA normals on raw input, %d threads; "
              "LOCUS = the default Pipeline + traceNetwork defaults; the mesh route "
              "from %d seeds x 2 families, quadric fit over the %d-ring\n\n",
              set.points,
              set.threads,
              set.seeds,
              set.rings);
  std::printf(
      "Lines: per family (0 = k1, 1 = k2). Tangent: mean / p95 angle (degrees) of "
      "the chord in the true tangent plane to the family's true direction, on "
      "samples every h; 3D: mean without the projection; own: the line's own "
      "direction estimate. Distance: RMS to the true surface, in h and over the "
      "noise sigma. Off data: share of samples over 4 h from every input point. "
      "Length: total, in h. Coverage: per family (LOCUS's report). Seconds: "
      "total, then per step (normals + outliers + denoising + field + trace); "
      "us / step: trace time per integration step.\n\n");
  std::printf("| shape | noise | method | lines | tangent fam 0 | tangent fam 1 | 3D | "
              "own | RMS distance | / noise | off data | length | coverage | s | "
              "steps s | us / step | stops |\n");
  std::printf(
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string name : {"torus", "ellipsoid", "helicoid"}) {
    if (!set.shape.empty() && name != set.shape)
      continue;
    std::vector<double> noises = name == "torus" ? std::vector<double>{0.0, -0.25, -0.5}
                                                 : std::vector<double>{0.25, 0.5};
    if (set.quick)
      noises = {name == "torus" ? -0.5 : 0.5};
    if (set.noise_given)
      noises = {set.noise};
    for (const double noise : noises)
      runCloud(set, name, noise, set.holes);
  }
  // Where the mesh route fails: Poisson closes holes (lines run over the
  // invented surface: the off-data column) and rounds creases (distance).
  if (!set.quick && !set.noise_given &&
      (set.shape.empty() || set.shape == "failures")) {
    runCloud(set, "torus", -0.25, set.holes > 0 ? set.holes : 4);
    runCloud(set, "cube", 0.25, set.holes);
  }
  return 0;
}
