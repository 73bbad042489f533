/// \file line_mesh_route.cpp
/// \brief The route people take today to lines of curvature on a point cloud,
/// as a peer for CurvatureLineTracer (bench/line_tracer.cpp): mesh the noisy
/// cloud (PCL Poisson at depths 6, 7, 8, or PCL greedy projection), estimate
/// principal curvatures and directions per mesh vertex by quadric fitting over
/// its k-ring in libigl's style (igl::principal_curvature, written here with
/// Eigen), then trace streamlines of the d1 and d2 fields face to face over the
/// triangles. Scored exactly like line_tracer: tangent error against the true
/// direction of the family at the closest point of the analytic shape
/// (near-umbilic truth skipped), RMS distance of the samples to the true
/// surface.
///
/// Usage: line_mesh_route [--quick] [--shape NAME] [--seeds K] [--points N]
///                        [--rings R] [--radius R (h)] [--threads T]
///                        [--diagnose]
#include "line_clouds.h"
#include "mesh_route.h"

#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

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
  int seeds{12};
  std::size_t points{20000};
  std::string shape;
  int rings{2};       ///< k-ring of the quadric fit
  double radius{0.0}; ///< > 0: a ball of this radius (in h) instead of rings
  int threads{2};
  bool quick{false};
  bool noise_given{false};
  double noise{0.0}; ///< --noise: in h, or negative: percent of the diagonal
  double max_turn{45.0};
  double max_length{10.0}; ///< per line, in bounding-box diagonals
  bool diagnose{false};    ///< per-vertex curvature errors and topology on stderr
};

/// The sums of one row (as line_tracer's, plus the per-sample angles for the
/// 95th percentile).
struct Row
{
  std::size_t lines{0}, closed{0}, samples{0};
  std::vector<double> angles;
  double dist2{0.0}, length{0.0}, line_angle_max{0.0};
  std::map<std::string, std::size_t> stops;
  double mesh_s{0.0}, curvature_s{0.0}, trace_s{0.0};
  std::size_t vertices{0}, faces{0};
};

/// Scores one line as line_tracer does, on samples every h of arc length
/// (position on the polyline, direction of its segment there).
void
addLine(Row& row,
        const locus_bench::MeshRouteLine& line,
        const locus::synth::Shape& shape,
        double h)
{
  double dist2 = 0.0, angle = 0.0, length = 0.0, next = 0.0;
  std::size_t ns = 0, na = 0;
  const auto& P = line.points;
  for (std::size_t i = 0; i + 1 < P.size(); ++i) {
    const double len = (P[i + 1] - P[i]).norm();
    for (; next <= length + len; next += h) {
      const Eigen::Vector3d p =
          P[i] + (len > 0.0 ? (next - length) / len : 0.0) * (P[i + 1] - P[i]);
      const auto truth = shape.closestPoint(p);
      dist2 += (truth.position - p).squaredNorm();
      ++ns;
      if (truth.k1 - truth.k2 < 0.1 * std::max(std::abs(truth.k1), std::abs(truth.k2)))
        continue;
      const Eigen::Vector3d d = line.family == 0 ? truth.d1 : truth.d2;
      const double a =
          std::acos(std::min(1.0, std::abs(d.dot(line.tangents[i])))) * kDeg;
      row.angles.push_back(a);
      angle += a;
      ++na;
    }
    length += len;
  }
  ++row.lines;
  row.closed += line.closed;
  row.samples += ns;
  row.dist2 += dist2;
  row.length += length;
  if (na > 0)
    row.line_angle_max = std::max(row.line_angle_max, angle / na);
  if (line.closed)
    ++row.stops["closed"];
  else {
    ++row.stops[line.start];
    ++row.stops[line.end];
  }
}

void
printRow(const std::string& name,
         const std::string& noise_label,
         const std::string& method,
         Row& row,
         double h,
         double sigma)
{
  const double rms = std::sqrt(row.dist2 / std::max<std::size_t>(1, row.samples));
  std::string stops;
  for (const auto& [reason, count] : row.stops)
    stops += (stops.empty() ? "" : ", ") + reason + " " + std::to_string(count);
  double mean = 0.0, p95 = 0.0;
  if (!row.angles.empty()) {
    for (const double a : row.angles)
      mean += a;
    mean /= row.angles.size();
    const auto k = static_cast<std::size_t>(0.95 * (row.angles.size() - 1));
    std::nth_element(row.angles.begin(), row.angles.begin() + k, row.angles.end());
    p95 = row.angles[k];
  }
  char over[32] = "-";
  if (sigma > 0.0)
    std::snprintf(over, sizeof over, "%.3f", rms / sigma);
  std::printf("| %s | %s | %s | %zu / %zu | %zu | %.2f | %.2f | %.2f | %.4f h | %s | "
              "%zu / %zu | %.2f | %.2f | %.2f | %.2f | %s |\n",
              name.c_str(),
              noise_label.c_str(),
              method.c_str(),
              row.vertices,
              row.faces,
              row.lines,
              mean,
              p95,
              row.line_angle_max,
              rms / h,
              over,
              row.closed,
              row.lines,
              row.length / std::max<std::size_t>(1, row.lines),
              row.mesh_s,
              row.curvature_s,
              row.trace_s,
              stops.c_str());
  std::fflush(stdout);
}

/// The rows of `shape` at `noise` (in h; negative: -noise percent of the
/// diagonal), one per meshing (Poisson depth > 0, greedy projection 0).
void
runCloud(const Settings& set,
         const std::string& name,
         double noise,
         const std::vector<int>& depths)
{
  const auto lc = locus_bench::makeLineCloud(
      name, set.points, noise, locus::synth::NormalMode::Pca);
  const auto& shape = lc.shape;
  const auto& synth = lc.synth;
  const auto& cloud = lc.cloud;
  const double h = lc.h, diag = lc.diag;
  const char* label = lc.label.c_str();
  // Seed k: data point (k * 7919 + 13) % n.
  std::vector<Eigen::Vector3d> seeds;
  for (int k = 0; k < set.seeds; ++k)
    seeds.push_back(synth.points[(k * 7919u + 13u) % cloud->size()].position);
  for (const int depth : depths) {
    locus_bench::MeshRouteOptions o;
    o.depth = depth;
    o.rings = set.rings;
    o.radius = set.radius;
    o.threads = set.threads;
    o.max_turn = set.max_turn;
    o.max_length = set.max_length;
    const auto route = locus_bench::runMeshRoute(
        cloud, seeds, o, h, diag, set.diagnose ? shape.get() : nullptr);
    const std::string method = locus_bench::meshRouteName(depth);
    if (route.faces == 0) {
      std::printf("| %s | %s | %s | failed: empty mesh |\n",
                  name.c_str(),
                  label,
                  method.c_str());
      continue;
    }
    Row row;
    row.mesh_s = route.mesh_s;
    row.curvature_s = route.curvature_s;
    row.trace_s = route.trace_s;
    row.vertices = route.vertices;
    row.faces = route.faces;
    for (const auto& line : route.lines)
      addLine(row, line, *shape, h);
    printRow(name, label, method, row, h, synth.noise_sigma);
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
    if (a == "--seeds")
      set.seeds = std::atoi(next().c_str());
    else if (a == "--points")
      set.points = static_cast<std::size_t>(std::atol(next().c_str()));
    else if (a == "--shape")
      set.shape = next();
    else if (a == "--rings")
      set.rings = std::atoi(next().c_str());
    else if (a == "--radius")
      set.radius = std::atof(next().c_str());
    else if (a == "--threads")
      set.threads = std::atoi(next().c_str());
    else if (a == "--quick")
      set.quick = true;
    else if (a == "--diagnose")
      set.diagnose = true;
    else if (a == "--noise") {
      set.noise = std::atof(next().c_str());
      set.noise_given = true;
    } else {
      std::fprintf(stderr,
                   "usage: line_mesh_route [--quick] [--shape NAME] [--seeds K] "
                   "[--points N] [--rings R] [--radius R] [--threads T] "
                   "[--diagnose] [--noise N]\n");
      return 2;
    }
  }
  char fit[64];
  if (set.radius > 0.0)
    std::snprintf(fit, sizeof fit, "the %.3g h ball", set.radius);
  else
    std::snprintf(fit, sizeof fit, "the %d-ring", set.rings);
  std::printf("# line_mesh_route: %zu points, %d seeds x 2 families, PCA normals "
              "(k 16), quadric fit over %s, %d threads\n\n",
              set.points,
              set.seeds,
              fit,
              set.threads);
  std::printf(
      "The mesh route to lines of curvature: PCL Poisson (depth 6/7/8, PCL's other "
      "defaults) or greedy projection (radius 3.5 h, mu 2.5, 100 neighbours), "
      "libigl-style quadric curvature per vertex, streamlines face to face (stop "
      "at a boundary edge, a turn over %.0f degrees, %.0f diagonals). Tangent: "
      "mean and 95th percentile angle (degrees) to the true direction of the "
      "family over samples every h (worst line's mean beside them); distance: RMS "
      "to the true surface in h and over the noise sigma; seconds of meshing, "
      "curvature, tracing.\n\n",
      set.max_turn,
      set.max_length);
  std::printf("| shape | noise | mesh | vertices / faces | lines | tangent (deg) | p95 "
              "| worst line | RMS distance | / noise | closed | mean length | mesh s "
              "| curvature s | trace s | stops |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  const std::vector<int> depths =
      set.quick ? std::vector<int>{6, 8, 0} : std::vector<int>{6, 7, 8, 0};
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
      runCloud(set, name, noise, depths);
  }
  return 0;
}
