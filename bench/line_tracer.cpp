/// \file line_tracer.cpp
/// \brief CurvatureLineTracer, one line at a time, on synthetic shapes with
/// exact lines of curvature: per shape and noise, the mean tangent error
/// against the true direction of the line's family, the RMS distance of the
/// samples to the true surface (against the input noise), closures, stop
/// reasons and step statistics (docs/algorithm.md, "Stage 5's lines as
/// implemented"). Noisy clouds get PCA normals and NormalDrivenDenoising at
/// its defaults first, as the default chain will.
///
/// Usage: line_tracer [--seeds K] [--points N] [--shape NAME] [--exact]
///                    [--raw] [--threads T] [--quick] [--verbose]
///                    [--noise N (h; negative: percent of the diagonal)]
#include "line_clouds.h"

#include <locus/filters/normal_driven_denoising.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

struct Settings
{
  int seeds{12};
  std::size_t points{20000};
  std::string shape;
  bool exact{false}; ///< exact normals on noisy clouds (else PCA)
  bool raw{false};   ///< no denoising of noisy clouds
  unsigned threads{2};
  bool quick{false};
  bool verbose{false}; ///< one line per traced line (stops, ends)
  bool noise_given{false};
  double noise{0.0}; ///< --noise: in h, or negative: percent of the diagonal
};

double
since(std::chrono::steady_clock::time_point t)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// The sums of one row.
struct Row
{
  std::size_t lines{0}, closed{0}, samples{0}, angle_samples{0};
  double angle{0.0}, dist2{0.0}, length{0.0};
  double line_angle_max{0.0}, line_dist_max{0.0};
  std::size_t steps{0}, retries{0}, lop{0};
  std::map<std::string, std::size_t> stops;
  double seconds{0.0}, prepare{0.0}, denoise{0.0};
};

void
addLine(Row& row, const locus::CurvatureLine& line, const locus::synth::Shape& shape)
{
  double angle = 0.0, dist2 = 0.0;
  std::size_t na = 0;
  for (const auto& s : line.samples) {
    const Eigen::Vector3d p = s.position.cast<double>();
    const auto t = shape.closestPoint(p);
    dist2 += (t.position - p).squaredNorm();
    // QUALITY.md's rule: no direction where the truth is nearly umbilic.
    if (t.k1 - t.k2 < 0.1 * std::max(std::abs(t.k1), std::abs(t.k2)))
      continue;
    const Eigen::Vector3d d = line.family == 0 ? t.d1 : t.d2;
    angle +=
        std::acos(std::min(1.0, std::abs(d.dot(s.direction.cast<double>())))) * kDeg;
    ++na;
  }
  ++row.lines;
  row.closed += line.closed;
  row.samples += line.samples.size();
  row.angle_samples += na;
  row.angle += angle;
  row.dist2 += dist2;
  row.length += line.length();
  if (na > 0)
    row.line_angle_max = std::max(row.line_angle_max, angle / na);
  if (!line.samples.empty())
    row.line_dist_max =
        std::max(row.line_dist_max, std::sqrt(dist2 / line.samples.size()));
  row.steps += line.stats.steps;
  row.retries += line.stats.retries;
  row.lop += line.stats.lop_iterations;
  if (line.closed)
    ++row.stops["closed"];
  else {
    ++row.stops[locus::toString(line.stop_start)];
    ++row.stops[locus::toString(line.stop_end)];
  }
}

/// One row: `shape` at `noise` (in h; negative: -noise percent of the
/// diagonal).
void
runRow(const Settings& set, const std::string& name, double noise)
{
  const auto lc = locus_bench::makeLineCloud(name,
                                             set.points,
                                             noise,
                                             noise == 0.0 || set.exact
                                                 ? locus::synth::NormalMode::Exact
                                                 : locus::synth::NormalMode::Pca);
  const auto& shape = lc.shape;
  const auto& synth = lc.synth;
  auto cloud = lc.cloud;
  const double h = lc.h;
  Row row;
  if (noise != 0.0 && !set.raw) {
    const auto t = std::chrono::steady_clock::now();
    locus::NormalDrivenDenoising<pcl::PointNormal> d(set.threads);
    d.setInputCloud(cloud);
    auto out = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    d.filter(*out);
    if (d.getReport().success && out->size() == cloud->size())
      cloud = out;
    row.denoise = since(t);
  }
  locus::CurvatureLineTracer<pcl::PointNormal> tracer(set.threads);
  tracer.setInputCloud(cloud);
  auto t = std::chrono::steady_clock::now();
  if (!tracer.prepare()) {
    std::printf("| %s | %s | failed: %s |\n",
                name.c_str(),
                "-",
                tracer.getReport().message.c_str());
    return;
  }
  row.prepare = since(t);
  t = std::chrono::steady_clock::now();
  const std::size_t n = cloud->size();
  for (int k = 0; k < set.seeds; ++k) {
    const auto seed = static_cast<std::uint32_t>((k * 7919u + 13u) % n);
    for (int family = 0; family < 2; ++family) {
      tracer.clearLines(); // independent lines: no proximity between them
      const auto line = tracer.traceLine(seed, family);
      addLine(row, line, *shape);
      if (set.verbose && !line.samples.empty()) {
        const auto& model = *tracer.getModel();
        for (const auto* end : {&line.samples.front(), &line.samples.back()})
          std::printf(
              "#   seed %u family %d: %s / %s, length %.3f, end (%.3f %.3f %.3f) "
              "site %u flags %u open cell %d label %d\n",
              seed,
              family,
              locus::toString(line.stop_start),
              locus::toString(line.stop_end),
              line.length(),
              end->position.x(),
              end->position.y(),
              end->position.z(),
              end->site,
              model[end->site].flags,
              static_cast<int>(tracer.getCells().boundary(end->site)),
              model.umbilicRegion(end->site));
      }
    }
  }
  row.seconds = since(t);
  const double sigma = synth.noise_sigma;
  const double rms = std::sqrt(row.dist2 / std::max<std::size_t>(1, row.samples));
  std::string stops;
  for (const auto& [reason, count] : row.stops)
    stops += (stops.empty() ? "" : ", ") + reason + " " + std::to_string(count);
  const char* noise_label = lc.label.c_str();
  std::printf(
      "| %s | %s | %zu | %.2f | %.2f | %.4f h | %s | %zu / %zu | %.2f | %.1f | %.2f | "
      "%.2f | %.2f | %.2f | %s |\n",
      name.c_str(),
      noise_label,
      row.lines,
      row.angle / std::max<std::size_t>(1, row.angle_samples),
      row.line_angle_max,
      rms / h,
      sigma > 0.0 ? (std::to_string(rms / sigma).substr(0, 5)).c_str() : "-",
      row.closed,
      row.lines,
      row.length / row.lines,
      row.steps * h / std::max(row.length, 1e-12),
      static_cast<double>(row.lop) / std::max<std::size_t>(1, row.steps),
      static_cast<double>(row.retries) / std::max<std::size_t>(1, row.steps),
      row.denoise + row.prepare,
      1000.0 * row.seconds / row.lines,
      stops.c_str());
  std::fflush(stdout);
}

} // namespace

int
main(int argc, char** argv)
{
  Settings set;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--seeds")
      set.seeds = std::atoi(next().c_str());
    else if (a == "--points")
      set.points = static_cast<std::size_t>(std::atol(next().c_str()));
    else if (a == "--shape")
      set.shape = next();
    else if (a == "--exact")
      set.exact = true;
    else if (a == "--raw")
      set.raw = true;
    else if (a == "--threads")
      set.threads = static_cast<unsigned>(std::atoi(next().c_str()));
    else if (a == "--quick")
      set.quick = true;
    else if (a == "--noise") {
      set.noise = std::atof(next().c_str());
      set.noise_given = true;
    } else if (a == "--verbose")
      set.verbose = true;
    else {
      std::fprintf(
          stderr,
          "usage: line_tracer [--seeds K] [--points N] [--shape NAME] [--exact] "
          "[--raw] [--threads T] [--quick] [--verbose] [--noise N]\n");
      return 2;
    }
  }
  if (set.quick) {
    set.seeds = 4;
    set.points = std::min<std::size_t>(set.points, 8000);
  }
  std::printf("# line_tracer: %zu points, %d seeds x 2 families, %s normals on noisy "
              "clouds, %s, %u threads\n\n",
              set.points,
              set.seeds,
              set.exact ? "exact" : "PCA",
              set.raw ? "no denoising" : "default denoising first",
              set.threads);
  std::printf(
      "Tangent: mean angle (degrees) to the true direction of the family, over "
      "the samples (worst line beside it); distance: RMS to the true surface "
      "in h and over the noise sigma; steps per h of length; LOP iterations and "
      "retries per step; seconds of denoising + field + cells; ms per line.\n\n");
  std::printf(
      "| shape | noise | lines | tangent (deg) | worst line | RMS distance | / noise "
      "| closed | mean length | steps per h | LOP / step | retries / step | "
      "prepare s | ms / line | stops |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  const std::vector<std::string> shapes = {
      "torus", "cylinder", "ellipsoid", "helicoid"};
  for (const auto& name : shapes) {
    if (!set.shape.empty() && name != set.shape)
      continue;
    std::vector<double> noises = {0.0, 0.25, 0.5};
    if (name == "torus")
      noises.push_back(-0.5); // 0.5% of the diagonal (QUALITY.md's target row)
    if (set.quick)
      noises = {0.0, name == "torus" ? -0.5 : 0.25};
    if (set.noise_given)
      noises = {set.noise};
    for (const double noise : noises)
      runRow(set, name, noise);
  }
  return 0;
}
