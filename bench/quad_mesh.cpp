/// \file quad_mesh.cpp
/// \brief CurvatureQuadMesher as `locus mesh` runs it (the default Pipeline on
/// raw input, the network of lines, the mesh) beside PCL's
/// GreedyProjectionTriangulation and Poisson on the same clouds, every mesh
/// scored by synth::meshMetrics (QUALITY.md's mesh metrics).
///
/// Rows: the 20k torus clean and at 0.5% of the diagonal, each at the constant
/// spacing (the mesher's default: 5 to 10 h by the curvature) and in the tolerance mode
/// (1e-4 of the diagonal); the cylinder and the ellipsoid (0.25 h); the bunny's
/// vertices (the scan: distances to its points; oriented PCA normals). PCA normals on
/// raw input.
///
/// Usage: quad_mesh [--quick] [--shape NAME|bunny] [--points N] [--threads T]
///                  [--no-peer]
#include "line_clouds.h"

#include <locus/common/spacing.h>
#include <locus/features/normal_orientation.h>
#include <locus/io/cloud_io.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>
#include <locus/synth/generator.h>
#include <locus/synth/mesh_metrics.h>
#include <locus/synth/shapes.h>

#include <pcl/conversions.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>
#include <pcl/surface/poisson.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#ifndef LOCUS_SOURCE_DIR
#define LOCUS_SOURCE_DIR "."
#endif

namespace {

struct Settings
{
  std::size_t points{20000};
  std::string shape;
  int threads{2};
  bool peer{true};
  bool quick{false};
};

double
since(std::chrono::steady_clock::time_point t)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// One cloud to mesh, with its truth (a shape, or the scan's own points).
struct Case
{
  std::string name, noise;
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud;
  locus::synth::Shape::Ptr shape; ///< null for a scan
  std::vector<Eigen::Vector3d> reference;
  double h{0.0}, diag{0.0};
};

void
printRow(const Case& c,
         const std::string& method,
         const pcl::PolygonMesh& mesh,
         double seconds,
         const std::string& extra)
{
  locus::synth::MeshGeometry g;
  if (!locus::synth::meshGeometry(mesh, g) || g.faces.empty()) {
    std::printf("| %s | %s | %s | no mesh | %s |\n",
                c.name.c_str(),
                c.noise.c_str(),
                method.c_str(),
                extra.c_str());
    return;
  }
  const auto m = locus::synth::meshMetrics(g, c.shape.get(), c.reference, 2.0 * c.h);
  char angle[64] = "-";
  if (c.shape)
    std::snprintf(
        angle, sizeof angle, "%.2f / %.2f", m.edge_angle_mean, m.edge_angle_p95);
  char jacobian[64] = "-", planarity[32] = "-";
  if (m.quads > 0) {
    std::snprintf(
        jacobian, sizeof jacobian, "%.2f / %.3f", m.jacobian_min, m.jacobian_mean);
    std::snprintf(planarity, sizeof planarity, "%.4f", m.planarity_mean);
  }
  std::printf("| %s | %s | %s | %zu | %.1f%% | %zu | %s | %.2e / %.2e | %.3f | "
              "%s | %s | %zu / %zu | %ld | %.1f | %s |\n",
              c.name.c_str(),
              c.noise.c_str(),
              method.c_str(),
              m.faces,
              100.0 * m.quad_ratio,
              m.irregular_vertices,
              angle,
              m.rms_distance / c.diag,
              std::max(m.max_distance, m.points_max_distance) / c.diag,
              m.points_within,
              jacobian,
              planarity,
              m.non_manifold_edges,
              m.misoriented_edges,
              m.euler_characteristic,
              seconds,
              extra.c_str());
  std::fflush(stdout);
}

void
runLocus(const Settings& set, const Case& c, double tolerance)
{
  const auto start = std::chrono::steady_clock::now();
  locus::Pipeline pipeline(set.threads);
  locus::PipelineResult chain;
  std::string method =
      tolerance > 0.0 ? "LOCUS, tolerance 1e-4" : "LOCUS, default spacing";
  if (!pipeline.run(c.cloud, chain)) {
    std::printf("| %s | %s | %s | failed: %s |\n",
                c.name.c_str(),
                c.noise.c_str(),
                method.c_str(),
                pipeline.getReport().message.c_str());
    return;
  }
  locus::CurvatureQuadMesher<pcl::PointNormal> mesher(set.threads);
  auto o = mesher.getOptions();
  if (tolerance > 0.0) {
    o.line_options.spacing = 0.0;
    o.line_options.line_tolerance = tolerance;
  }
  mesher.setOptions(o);
  mesher.setInputCloud(chain.cloud);
  mesher.setCurvatureModel(chain.model);
  pcl::PolygonMesh mesh;
  mesher.reconstruct(mesh);
  const auto& r = mesher.getReport();
  if (tolerance <= 0.0) {
    char spacing[64];
    std::snprintf(spacing, sizeof spacing, " (%.1f h)", r.line_report.spacing);
    method += spacing;
  }
  std::size_t gaps = 0, rims = 0;
  for (const auto& hole : r.holes)
    (hole.scan_boundary ? rims : gaps) += 1;
  char extra[256];
  std::snprintf(
      extra,
      sizeof extra,
      "chain %.1f + lines %.1f + mesh %.2f; %zu lines, %zu gaps, %zu rims, %zu "
      "filled",
      pipeline.getReport().seconds,
      r.lines_seconds,
      r.crossings_seconds + r.mesh_seconds + r.output_seconds,
      r.lines,
      gaps,
      rims,
      r.filled_gaps);
  printRow(c, method, mesh, since(start), extra);
}

void
runPeers(const Settings& set, const Case& c)
{
  {
    const auto start = std::chrono::steady_clock::now();
    pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
    gp3.setSearchRadius(3.5 * c.h);
    gp3.setMu(2.5);
    gp3.setMaximumNearestNeighbors(100);
    gp3.setMaximumSurfaceAngle(M_PI / 4);
    gp3.setMinimumAngle(M_PI / 18);
    gp3.setMaximumAngle(2 * M_PI / 3);
    gp3.setNormalConsistency(false);
    gp3.setInputCloud(c.cloud);
    gp3.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
    pcl::PolygonMesh mesh;
    gp3.reconstruct(mesh);
    printRow(c, "PCL greedy projection", mesh, since(start), "radius 3.5 h, mu 2.5");
  }
  for (const int depth : {6, 8}) {
    const auto start = std::chrono::steady_clock::now();
    pcl::Poisson<pcl::PointNormal> poisson;
    poisson.setDepth(depth);
    poisson.setThreads(set.threads);
    poisson.setInputCloud(c.cloud);
    pcl::PolygonMesh mesh;
    poisson.reconstruct(mesh);
    printRow(c,
             "PCL Poisson depth " + std::to_string(depth),
             mesh,
             since(start),
             "PCL's other defaults");
  }
}

Case
synthCase(const Settings& set, const std::string& name, double noise)
{
  auto lc = locus_bench::makeLineCloud(
      name, set.points, noise, locus::synth::NormalMode::Pca);
  Case c;
  c.name = name;
  c.noise = lc.label;
  c.shape = lc.shape;
  c.cloud = lc.cloud;
  c.reference = std::move(lc.clean);
  c.h = lc.h;
  c.diag = lc.diag;
  return c;
}

bool
bunnyCase(Case& c)
{
  locus::io::CloudData data;
  std::string error;
  if (!locus::io::readCloud(
          LOCUS_SOURCE_DIR "/data/stanford-bunny.obj", data, &error)) {
    std::fprintf(stderr, "quad_mesh: %s\n", error.c_str());
    return false;
  }
  c.name = "bunny";
  c.noise = "scan";
  c.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : *data.cloud) {
    if (!p.getVector3fMap().allFinite())
      continue;
    c.cloud->push_back(p);
    const Eigen::Vector3d x = p.getVector3fMap().cast<double>();
    c.reference.push_back(x);
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  c.diag = (hi - lo).norm();
  // Oriented PCA normals, as the pipeline would estimate them: every method
  // (Poisson needs them) gets the same cloud.
  auto oriented = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  locus::OrientedNormalsOptions no;
  no.threads = 2;
  if (!locus::estimateOrientedNormals(*c.cloud, *oriented, no)) {
    std::fprintf(stderr, "quad_mesh: no normals for the bunny\n");
    return false;
  }
  c.cloud = oriented;
  c.h = locus::meanSpacing(*c.cloud); // the mean nearest-neighbour distance
  return true;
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
    else if (a == "--no-peer")
      set.peer = false;
    else if (a == "--quick")
      set.quick = true;
    else {
      std::fprintf(stderr,
                   "usage: quad_mesh [--quick] [--shape NAME|bunny] [--points N] "
                   "[--threads T] [--no-peer]\n");
      return 2;
    }
  }
  std::printf("# quad_mesh: %zu points, PCA normals on raw input, %d threads; LOCUS = "
              "the default Pipeline + CurvatureQuadMesher\n\n",
              set.points,
              set.threads);
  std::printf(
      "Quads: share of faces; irregular: interior vertices of valence other than "
      "4; edge deviation: mean / p95 angle (degrees) between each edge in the true "
      "tangent plane and the nearer principal direction; distance: RMS of the "
      "vertices to the true surface (the scan's points for the bunny) and the "
      "two-sided Hausdorff distance, over the diagonal; within 2 h: share of the "
      "clean samples within 2 h of a face; scaled Jacobian min / mean and "
      "planarity (diagonals' gap over the mean edge) of the quads; edges with more "
      "than two faces, and edges two faces use in one direction (inconsistent "
      "orientation); seconds of the whole run.\n\n");
  std::printf("| shape | noise | method | faces | quads | irregular | edge deviation | "
              "RMS / Hausdorff | within 2 h | Jacobian | planarity | non-manifold / "
              "misoriented | "
              "Euler | s | notes |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Job
  {
    std::string name;
    double noise;
    bool tolerance;
  };
  std::vector<Job> jobs = {{"torus", 0.0, true},
                           {"torus", -0.5, true},
                           {"cylinder", 0.25, false},
                           {"ellipsoid", 0.25, false},
                           {"bunny", 0.0, false}};
  if (set.quick)
    jobs = {{"torus", -0.5, false}};
  for (const Job& job : jobs) {
    if (!set.shape.empty() && job.name != set.shape)
      continue;
    Case c;
    if (job.name == "bunny") {
      if (!bunnyCase(c))
        continue;
    } else
      c = synthCase(set, job.name, job.noise);
    runLocus(set, c, 0.0);
    if (job.tolerance)
      runLocus(set, c, 1e-4);
    if (set.peer)
      runPeers(set, c);
  }
  return 0;
}
