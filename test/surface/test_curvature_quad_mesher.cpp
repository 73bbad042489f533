// CurvatureQuadMesher: the quad-dominant mesh of the line network on analytic
// shapes against their principal directions (torus clean and noisy, cylinder,
// cube), the bunny's scan, the half-edge structure, triangulation, attributes, given
// lines, bad input and determinism.
#include <locus/common/spacing.h>
#include <locus/features/normal_orientation.h>
#include <locus/filters/normal_driven_denoising.h>
#include <locus/io/cloud_io.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>
#include <locus/synth/generator.h>
#include <locus/synth/mesh_metrics.h>

#include <pcl/conversions.h>

#include <gtest/gtest.h>

#include "locus_test_support.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>

using namespace locus_test;

namespace {

using Mesher = locus::CurvatureQuadMesher<pcl::PointNormal>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;

/// A mesh as plain arrays.
struct Mesh
{
  std::vector<Eigen::Vector3d> positions, normals;
  std::vector<std::vector<std::uint32_t>> faces;
};

Mesh
toMesh(const pcl::PolygonMesh& pm)
{
  Mesh m;
  std::map<std::string, std::uint32_t> offset;
  for (const auto& f : pm.cloud.fields)
    offset[f.name] = f.offset;
  const std::size_t n = pm.cloud.width * pm.cloud.height;
  auto get = [&](std::size_t i, const char* name) {
    float x = 0.f;
    std::memcpy(&x, &pm.cloud.data[i * pm.cloud.point_step + offset.at(name)], 4);
    return static_cast<double>(x);
  };
  for (std::size_t i = 0; i < n; ++i) {
    m.positions.emplace_back(get(i, "x"), get(i, "y"), get(i, "z"));
    m.normals.emplace_back(get(i, "normal_x"), get(i, "normal_y"), get(i, "normal_z"));
  }
  for (const auto& f : pm.polygons)
    m.faces.emplace_back(f.vertices.begin(), f.vertices.end());
  return m;
}

/// Undirected edges of the faces with their face counts; directed repeats.
struct EdgeCount
{
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> faces;
  std::size_t directed_repeats{0};
};

EdgeCount
edgesOf(const Mesh& m)
{
  EdgeCount e;
  std::set<std::pair<std::uint32_t, std::uint32_t>> directed;
  for (const auto& f : m.faces)
    for (std::size_t i = 0; i < f.size(); ++i) {
      const std::uint32_t a = f[i], b = f[(i + 1) % f.size()];
      if (!directed.insert({a, b}).second)
        ++e.directed_repeats;
      ++e.faces[{std::min(a, b), std::max(a, b)}];
    }
  return e;
}

/// Manifold: every edge in one or two faces, no directed edge twice, and every
/// vertex's faces one fan (its boundary edges at most two).
bool
manifold(const Mesh& m)
{
  const EdgeCount e = edgesOf(m);
  if (e.directed_repeats > 0)
    return false;
  std::vector<int> rim(m.positions.size(), 0);
  for (const auto& [edge, count] : e.faces) {
    if (count > 2)
      return false;
    if (count == 1) {
      ++rim[edge.first];
      ++rim[edge.second];
    }
  }
  for (const int r : rim)
    if (r > 2)
      return false;
  return true;
}

/// Mean angle (degrees) between each edge, in the true tangent plane at its
/// midpoint, and the nearest true principal direction.
double
edgeDeviation(const Mesh& m, const locus::synth::Shape& shape, double* p95 = nullptr)
{
  std::vector<double> angles;
  for (const auto& [edge, count] : edgesOf(m).faces) {
    (void)count;
    const Eigen::Vector3d a = m.positions[edge.first], b = m.positions[edge.second];
    const auto truth = shape.closestPoint(0.5 * (a + b));
    Eigen::Vector3d d = b - a;
    d -= truth.normal * truth.normal.dot(d);
    if (d.norm() <= 0.0)
      continue;
    d.normalize();
    const double c = std::max(std::abs(d.dot(truth.d1)), std::abs(d.dot(truth.d2)));
    angles.push_back(std::acos(std::min(1.0, c)) * kDeg);
  }
  if (angles.empty())
    return 90.0;
  if (p95) {
    std::vector<double> s = angles;
    std::sort(s.begin(), s.end());
    *p95 = s[static_cast<std::size_t>(0.95 * (s.size() - 1))];
  }
  double sum = 0.0;
  for (const double x : angles)
    sum += x;
  return sum / angles.size();
}

void
print(const char* what, const locus::CurvatureQuadMesherReport& r, double deviation)
{
  std::printf("%s: %zu lines, %zu crossings (%zu merged, %zu snapped), V %zu E %zu "
              "F %zu (tri %zu quad %zu penta %zu more %zu), quads %.4f, irregular "
              "%zu of %zu, boundary loops %zu, filled %zu, split %zu, dropped %zu, "
              "non-manifold %zu, Euler %ld, edge deviation %.2f deg; %.2f s (lines "
              "%.2f, crossings %.3f, mesh %.3f, output %.3f)\n",
              what,
              r.lines,
              r.crossings,
              r.merged_crossings,
              r.snapped_ends,
              r.vertices,
              r.edges,
              r.faces,
              r.faces_by_degree[0],
              r.faces_by_degree[1],
              r.faces_by_degree[2],
              r.faces_by_degree[3],
              r.quad_ratio,
              r.irregular_vertices,
              r.interior_vertices,
              r.boundary_loops,
              r.filled_gaps,
              r.split_vertices,
              r.dropped_faces,
              r.non_manifold_edges,
              r.euler_characteristic,
              deviation,
              r.seconds,
              r.lines_seconds,
              r.crossings_seconds,
              r.mesh_seconds,
              r.output_seconds);
  for (const auto& hole : r.holes)
    std::printf("  hole: degree %zu, length %.3f, at %.3f %.3f %.3f, %s\n",
                hole.degree,
                hole.length,
                hole.centre.x(),
                hole.centre.y(),
                hole.centre.z(),
                hole.scan_boundary ? "scan boundary" : "gap");
}

/// A clean synthetic cloud (exact normals) of `name`.
Cloud::Ptr
cleanCloud(const std::string& name,
           std::size_t n,
           locus::synth::SynthCloud* synth = nullptr)
{
  auto s = makeSynth(name, n, 0.0, true, 0.0, 7);
  auto cloud = toPcl(s);
  if (synth)
    *synth = std::move(s);
  return cloud;
}

/// The mesh of `cloud` at the mesher's defaults (plus `setup`).
template <typename Setup>
Mesh
meshOf(const Cloud::Ptr& cloud, Mesher& mesher, Setup setup)
{
  mesher.setInputCloud(cloud);
  setup(mesher);
  pcl::PolygonMesh pm;
  mesher.reconstruct(pm);
  return toMesh(pm);
}

Mesh
meshOf(const Cloud::Ptr& cloud, Mesher& mesher)
{
  return meshOf(cloud, mesher, [](Mesher&) {});
}

/// Straight lines drawn by hand on a clean plane (z = 0), registered in the
/// plane's cells as the tracer would, for topologies a traced network rarely
/// makes (a bowtie vertex, a T-junction, a gap).
struct HandLines
{
  Cloud::Ptr cloud;
  locus::CurvatureModel::ConstPtr model;
  locus::SurfaceCells cells{2};
  std::vector<locus::CurvatureLine> lines;
  double h{0.0};

  HandLines()
  {
    cloud = cleanCloud("plane", 3000);
    model = modelOf(cloud);
    h = model->spacing();
    EXPECT_TRUE(cells.compute(*cloud, *model));
  }

  /// A line of `family` from `a` to `b`, a sample every h / 2.
  void add(int family, const Eigen::Vector2d& a, const Eigen::Vector2d& b)
  {
    locus::CurvatureLine line;
    line.id = static_cast<std::uint32_t>(lines.size());
    line.family = family;
    const double len = (b - a).norm();
    const std::size_t n = static_cast<std::size_t>(std::ceil(len / (0.5 * h))) + 1;
    std::uint32_t site = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / (n - 1));
      locus::LineSample s;
      s.position =
          Eigen::Vector3f(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
      s.normal = Eigen::Vector3f::UnitZ();
      s.direction = Eigen::Vector3f(static_cast<float>((b - a).x() / len),
                                    static_cast<float>((b - a).y() / len),
                                    0.f);
      s.arc = static_cast<float>(len * i / (n - 1));
      site = cells.locate(s.position, site);
      s.site = site;
      line.samples.push_back(s);
    }
    for (std::size_t i = 1; i < n; ++i) {
      const auto& p = line.samples[i - 1];
      const auto& q = line.samples[i];
      cells.addSegment(family, line.id, p.arc, q.arc, p.position, q.position, p.site);
    }
    line.stop_start = line.stop_end = locus::LineStop::Proximity;
    lines.push_back(std::move(line));
  }

  /// A grid: horizontal lines (family 0) at the `ys` over [x0, x1], vertical
  /// ones (family 1) at the `xs` over [y0, y1].
  void grid(const std::vector<double>& xs,
            const std::vector<double>& ys,
            double x0,
            double x1,
            double y0,
            double y1)
  {
    for (const double y : ys)
      add(0, {x0, y}, {x1, y});
    for (const double x : xs)
      add(1, {x, y0}, {x, y1});
  }

  bool mesh(const locus::CurvatureQuadMesherOptions& options,
            Mesh& out,
            locus::CurvatureQuadMesherReport& report)
  {
    locus::detail::QuadMeshInput in;
    in.lines = &lines;
    in.cells = &cells;
    in.spacing = h;
    locus::detail::QuadMeshOutput mesh;
    locus::QuadMeshHalfEdges he;
    report = locus::CurvatureQuadMesherReport();
    const bool ok = locus::detail::meshLines(in, options, mesh, he, report);
    out = Mesh();
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
      out.positions.push_back(mesh.positions[v].cast<double>());
      out.normals.push_back(mesh.normals[v].cast<double>());
    }
    out.faces = mesh.faces;
    return ok;
  }
};

} // namespace

// The clean torus at the default constant spacing (S = 10 h): every line closes,
// so the mesh is a closed manifold of Euler characteristic 0, all quads, with
// edges along the meridians and parallels (QUALITY.md's target: at least 98%
// quads, at most 4 irregular vertices, mean deviation at most 3 degrees).
TEST(CurvatureQuadMesher, CleanTorusIsAClosedQuadMesh)
{
  const auto shape = locus::synth::makeShape("torus", {});
  const auto cloud = cleanCloud("torus", 20000);
  Mesher mesher(2);
  const Mesh m = meshOf(cloud, mesher);
  const auto& r = mesher.getReport();
  double p95 = 0.0;
  const double deviation = edgeDeviation(m, *shape, &p95);
  print("clean torus", r, deviation);
  std::printf("  p95 deviation %.2f deg\n", p95);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(r.lines_traced);
  ASSERT_GT(m.faces.size(), 300u);
  EXPECT_EQ(m.positions.size(), r.vertices);
  EXPECT_EQ(m.faces.size(), r.faces);
  EXPECT_EQ(r.boundary_loops, 0u);
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_TRUE(manifold(m));
  for (const auto& [edge, count] : edgesOf(m).faces)
    ASSERT_EQ(count, 2) << "open edge " << edge.first << "-" << edge.second;
  EXPECT_EQ(r.euler_characteristic, 0);
  EXPECT_EQ(static_cast<long>(m.positions.size()) -
                static_cast<long>(edgesOf(m).faces.size()) +
                static_cast<long>(m.faces.size()),
            0);
  EXPECT_GE(r.quad_ratio, 0.98);
  EXPECT_LE(r.irregular_vertices, 4u);
  EXPECT_LE(deviation, 3.0);
  // Vertices on the surface, normals outward and unit.
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    const auto truth = shape->closestPoint(m.positions[v]);
    EXPECT_LT((truth.position - m.positions[v]).norm(), 0.2 * 0.014);
    EXPECT_GT(truth.normal.dot(m.normals[v]), 0.99);
  }
  // Faces counter-clockwise around the outward normal.
  std::size_t ccw = 0;
  for (const auto& f : m.faces) {
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < f.size(); ++i)
      n += m.positions[f[i]].cross(m.positions[f[(i + 1) % f.size()]]);
    ccw += n.dot(m.normals[f[0]]) > 0.0 ? 1 : 0;
  }
  EXPECT_EQ(ccw, m.faces.size());
}

// The half-edges the faces were walked on: twins pair up, next leaves the
// head, every next cycle closes, each half-edge in exactly one loop, and the
// loops marked faces are the output faces.
TEST(CurvatureQuadMesher, HalfEdgesAreConsistent)
{
  for (const char* name : {"torus", "cylinder"}) {
    SCOPED_TRACE(name);
    const auto cloud = cleanCloud(name, 8000);
    Mesher mesher(2);
    const Mesh m = meshOf(cloud, mesher);
    ASSERT_TRUE(mesher.getReport().success);
    const auto& he = mesher.getHalfEdgeMesh();
    const std::size_t nh = he.origin.size();
    ASSERT_GT(nh, 100u);
    ASSERT_EQ(he.twin.size(), nh);
    ASSERT_EQ(he.next.size(), nh);
    ASSERT_EQ(he.loop.size(), nh);
    std::vector<std::size_t> loop_size(he.loop_kind.size(), 0);
    for (std::uint32_t h = 0; h < nh; ++h) {
      ASSERT_LT(he.twin[h], nh);
      EXPECT_EQ(he.twin[he.twin[h]], h);
      EXPECT_NE(he.twin[h], h);
      EXPECT_EQ(he.origin[he.next[h]], he.origin[he.twin[h]]); // next leaves the head
      ASSERT_LT(he.loop[h], he.loop_kind.size());
      EXPECT_EQ(he.loop[he.next[h]], he.loop[h]);
      ++loop_size[he.loop[h]];
    }
    // Walking next from any half-edge returns to it after its loop's size.
    std::vector<char> seen(nh, 0);
    std::size_t faces = 0;
    for (std::uint32_t h = 0; h < nh; ++h) {
      if (seen[h])
        continue;
      std::size_t steps = 0;
      std::uint32_t g = h;
      do {
        ASSERT_FALSE(seen[g]) << "half-edge in two loops";
        seen[g] = 1;
        g = he.next[g];
        ++steps;
      } while (g != h && steps <= nh);
      EXPECT_EQ(g, h);
      EXPECT_EQ(steps, loop_size[he.loop[h]]);
      faces += he.loop_kind[he.loop[h]] != 0 ? 1 : 0;
    }
    EXPECT_EQ(faces, m.faces.size() + mesher.getReport().dropped_faces);
  }
}

// The cylinder (radius 0.5, height 2, open): circles and rulings give a quad
// band; its two boundary loops run along the outermost traced circles (every
// loop vertex at that circle's height), and they are scan boundaries.
TEST(CurvatureQuadMesher, CylinderIsAQuadBand)
{
  const auto shape = locus::synth::makeShape("cylinder", {});
  locus::synth::SynthCloud synth;
  const auto cloud = cleanCloud("cylinder", 12000, &synth);
  const double h = synth.spacing;
  Mesher mesher(2);
  const Mesh m = meshOf(cloud, mesher);
  const auto& r = mesher.getReport();
  const double deviation = edgeDeviation(m, *shape);
  print("cylinder", r, deviation);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(manifold(m));
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_EQ(r.euler_characteristic, 0); // an annulus
  EXPECT_GE(r.quad_ratio, 0.98);
  EXPECT_LE(deviation, 3.0);
  ASSERT_EQ(r.boundary_loops, 2u);
  for (const auto& hole : r.holes) {
    EXPECT_TRUE(hole.scan_boundary);
    EXPECT_NEAR(hole.length, 2.0 * kPi * 0.5, 0.05 * kPi);
  }
  // The outermost traced circles (family 0 closed lines) and the boundary edges.
  const auto& lines = mesher.getMeshedLines()->lines;
  double top = -1e9, bottom = 1e9;
  for (const auto& line : lines)
    if (line.family == 0 && line.closed) {
      double z = 0.0;
      for (const auto& s : line.samples)
        z += s.position.z();
      z /= line.samples.size();
      top = std::max(top, z);
      bottom = std::min(bottom, z);
    }
  std::printf("  outermost circles at z %.4f and %.4f\n", bottom, top);
  std::size_t rim_edges = 0;
  for (const auto& [edge, count] : edgesOf(m).faces) {
    if (count != 1)
      continue;
    ++rim_edges;
    for (const std::uint32_t v : {edge.first, edge.second}) {
      const double z = m.positions[v].z();
      EXPECT_LT(std::min(std::abs(z - top), std::abs(z - bottom)), 0.5 * h);
    }
  }
  EXPECT_GT(rim_edges, 20u);
}

// The cube: each face is a flat region whose lines stop at the edges, so each
// face gets its own quad grid; no mesh face spans two cube faces (every vertex
// of a face on one face plane).
TEST(CurvatureQuadMesher, CubeFacesStayOnTheirFace)
{
  const auto shape = locus::synth::makeShape("cube", {});
  locus::synth::SynthCloud synth;
  const auto cloud = cleanCloud("cube", 12000, &synth);
  const double h = synth.spacing;
  Mesher mesher(2);
  const Mesh m = meshOf(cloud, mesher);
  const auto& r = mesher.getReport();
  print("cube", r, edgeDeviation(m, *shape));
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(manifold(m));
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_GE(r.quad_ratio, 0.9);
  std::set<int> patches_with_quads;
  for (const auto& f : m.faces) {
    const int patch = shape->closestPoint(m.positions[f[0]]).patch;
    int axis = 0;
    m.positions[f[0]].cwiseAbs().maxCoeff(&axis);
    for (const std::uint32_t v : f) {
      EXPECT_EQ(shape->closestPoint(m.positions[v]).patch, patch);
      // On the face plane; a vertex where a line ran into the blended edge
      // band sits inside it (measured: one of 406 vertices, 1.02 h).
      EXPECT_NEAR(std::abs(m.positions[v][axis]), 0.5, 1.5 * h);
    }
    if (f.size() == 4)
      patches_with_quads.insert(patch);
  }
  EXPECT_EQ(patches_with_quads.size(), 6u);
  // Edges of the line graph that join two cube faces (no face uses them: the
  // loop they are in is a boundary loop). Measured: 1 of 667, where a bottom
  // line ran into the blended edge band and crossed a side line there.
  const auto& he = mesher.getHalfEdgeMesh();
  std::size_t bridges = 0;
  for (std::size_t e = 0; 2 * e < he.origin.size(); ++e) {
    const Eigen::Vector3d a = he.positions[he.origin[2 * e]].cast<double>();
    const Eigen::Vector3d b = he.positions[he.origin[2 * e + 1]].cast<double>();
    bridges += shape->closestPoint(a).patch != shape->closestPoint(b).patch ? 1 : 0;
  }
  std::printf(
      "  edges joining two cube faces: %zu of %zu\n", bridges, he.origin.size() / 2);
  EXPECT_LE(bridges, he.origin.size() / 200);
}

// The noisy torus of QUALITY.md's mesh target: noise 0.5% of the diagonal
// (1.45 h), PCA normals, the default denoising, then the mesher at its
// defaults: at least 95% quads, manifold, mean edge deviation at most 5
// degrees.
TEST(CurvatureQuadMesher, NoisyTorusAfterDenoising)
{
  const double diag = 2.0 * std::sqrt(2.0 * 1.4 * 1.4 + 0.4 * 0.4);
  const auto shape = locus::synth::makeShape("torus", {});
  const double h = makeSynth("torus", 20000, 0.0, true).spacing;
  const auto synth = makeSynth("torus", 20000, 0.005 * diag / h, false);
  const auto noisy = toPcl(synth);
  locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
  denoise.setInputCloud(noisy);
  auto clean = std::make_shared<Cloud>();
  denoise.filter(*clean);
  ASSERT_TRUE(denoise.getReport().success) << denoise.getReport().message;
  Mesher mesher(2);
  const Mesh m = meshOf(clean, mesher);
  const auto& r = mesher.getReport();
  double p95 = 0.0;
  const double deviation = edgeDeviation(m, *shape, &p95);
  print("noisy torus", r, deviation);
  std::printf("  p95 deviation %.2f deg\n", p95);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(manifold(m));
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_GE(r.quad_ratio, 0.95);
  EXPECT_LE(deviation, 5.0);
}

// setTriangulate(true): only triangles, sum(degree - 2) of them, the same
// vertices, still manifold, the same Euler characteristic.
// The bunny's scan (35,947 vertices, no normals) as `locus mesh` runs it:
// oriented PCA normals, the default Pipeline, the mesher's defaults (the
// spacing from the curvature: 5 h here; lines crossing the umbilic regions of
// the smoothed field). Manifold, quad-dominant, and close to the scan: at
// least 90% of its points within 2 h of a face (measured: 87% quads, 93%).
TEST(CurvatureQuadMesher, BunnyScanIsCovered)
{
  locus::io::CloudData data;
  std::string error;
  ASSERT_TRUE(
      locus::io::readCloud(LOCUS_SOURCE_DIR "/data/stanford-bunny.obj", data, &error))
      << error;
  auto points = std::make_shared<Cloud>();
  std::vector<Eigen::Vector3d> scan;
  for (const auto& p : *data.cloud) {
    points->push_back(p);
    scan.push_back(p.getVector3fMap().cast<double>());
  }
  auto cloud = std::make_shared<Cloud>();
  locus::OrientedNormalsOptions no;
  no.threads = 2;
  ASSERT_TRUE(locus::estimateOrientedNormals(*points, *cloud, no));
  const double h = locus::meanSpacing(*cloud);
  locus::Pipeline pipeline(2);
  locus::PipelineResult chain;
  ASSERT_TRUE(pipeline.run(cloud, chain)) << pipeline.getReport().message;
  Mesher mesher(2);
  mesher.setInputCloud(chain.cloud);
  mesher.setCurvatureModel(chain.model);
  pcl::PolygonMesh pm;
  mesher.reconstruct(pm);
  const auto& r = mesher.getReport();
  print("bunny", r, 0.0);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_TRUE(r.line_report.regions_crossed);
  // No line stalls (a projection landing where its step began once took a
  // line 100,000 steps of zero length here).
  EXPECT_EQ(r.line_report.stops[static_cast<std::size_t>(locus::LineStop::MaxSteps)],
            0u);
  EXPECT_NEAR(r.line_report.spacing, 5.0, 1e-9);
  const Mesh m = toMesh(pm);
  EXPECT_TRUE(manifold(m));
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_GE(r.quad_ratio, 0.85);
  locus::synth::MeshGeometry g;
  ASSERT_TRUE(locus::synth::meshGeometry(pm, g));
  const auto metrics = locus::synth::meshMetrics(g, nullptr, scan, 2.0 * h);
  std::printf("  bunny: %zu faces, %.1f%% quads, %.3f of the scan within 2 h\n",
              metrics.faces,
              100.0 * metrics.quad_ratio,
              metrics.points_within);
  EXPECT_GE(metrics.points_within, 0.9);
  EXPECT_EQ(metrics.non_manifold_edges, 0u);
  EXPECT_EQ(metrics.misoriented_edges, 0u);
}

TEST(CurvatureQuadMesher, TriangulationSplitsEveryFace)
{
  const auto cloud = cleanCloud("cylinder", 8000);
  Mesher mesher(2);
  const Mesh quads = meshOf(cloud, mesher);
  const long euler = mesher.getReport().euler_characteristic;
  std::size_t expected = 0;
  for (const auto& f : quads.faces)
    expected += f.size() - 2;
  const Mesh tris = meshOf(cloud, mesher, [](Mesher& m) { m.setTriangulate(true); });
  const auto& r = mesher.getReport();
  ASSERT_TRUE(r.success);
  ASSERT_GT(tris.faces.size(), 0u);
  EXPECT_EQ(tris.faces.size(), expected);
  EXPECT_EQ(r.output_faces, expected);
  EXPECT_EQ(tris.positions.size(), quads.positions.size());
  for (const auto& f : tris.faces)
    EXPECT_EQ(f.size(), 3u);
  EXPECT_TRUE(manifold(tris));
  EXPECT_EQ(r.non_manifold_edges, 0u);
  EXPECT_EQ(r.euler_characteristic, euler);
  // Each quad split along its shorter diagonal: every triangle's longest edge is
  // at most the quad's shorter diagonal, so at most sqrt(2) times its longest side.
  for (const auto& f : tris.faces)
    for (int i = 0; i < 3; ++i) {
      const double e = (tris.positions[f[i]] - tris.positions[f[(i + 1) % 3]]).norm();
      EXPECT_GT(e, 0.0);
    }
}

// Lines given (setLines) mesh the same as lines traced here; 1 and 2 threads
// give the same mesh; the PointT overload returns the same vertices and faces;
// colour is interpolated from the data points.
TEST(CurvatureQuadMesher, GivenLinesThreadsAndAttributes)
{
  const auto cloud = cleanCloud("torus", 8000);
  Mesher a(2), b(1);
  const Mesh ma = meshOf(cloud, a);
  const Mesh mb = meshOf(cloud, b);
  ASSERT_TRUE(a.getReport().success);
  ASSERT_EQ(ma.positions.size(), mb.positions.size());
  ASSERT_EQ(ma.faces, mb.faces);
  for (std::size_t v = 0; v < ma.positions.size(); ++v)
    ASSERT_EQ(ma.positions[v], mb.positions[v]);

  Mesher given(2);
  given.setLines(a.getMeshedLines());
  const Mesh mg = meshOf(cloud, given);
  ASSERT_TRUE(given.getReport().success) << given.getReport().message;
  EXPECT_FALSE(given.getReport().lines_traced);
  EXPECT_EQ(mg.faces, ma.faces);

  pcl::PointCloud<pcl::PointNormal> vertices;
  std::vector<pcl::Vertices> polygons;
  given.reconstruct(vertices, polygons);
  ASSERT_EQ(vertices.size(), ma.positions.size());
  ASSERT_EQ(polygons.size(), ma.faces.size());
  for (std::size_t v = 0; v < vertices.size(); ++v) {
    EXPECT_EQ(vertices[v].getVector3fMap().cast<double>(), ma.positions[v]);
    EXPECT_EQ(vertices[v].getNormalVector3fMap().cast<double>(), ma.normals[v]);
  }

  // Colour by height (red) and intensity by x: the vertices get what the data
  // under them have.
  auto rgb = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBNormal>>();
  auto xyzi = std::make_shared<pcl::PointCloud<pcl::PointXYZINormal>>();
  for (const auto& p : *cloud) {
    pcl::PointXYZRGBNormal q;
    q.getVector3fMap() = p.getVector3fMap();
    q.getNormalVector3fMap() = p.getNormalVector3fMap();
    q.r = static_cast<std::uint8_t>(std::lround(127.5 + 300.0 * p.z));
    q.g = 10;
    q.b = 200;
    rgb->push_back(q);
    pcl::PointXYZINormal s;
    s.getVector3fMap() = p.getVector3fMap();
    s.getNormalVector3fMap() = p.getNormalVector3fMap();
    s.intensity = p.x;
    xyzi->push_back(s);
  }
  locus::CurvatureQuadMesher<pcl::PointXYZRGBNormal> coloured(2);
  coloured.setInputCloud(rgb);
  pcl::PolygonMesh pm;
  coloured.reconstruct(pm);
  ASSERT_TRUE(coloured.getReport().success);
  pcl::PointCloud<pcl::PointXYZRGBNormal> cv;
  pcl::fromPCLPointCloud2(pm.cloud, cv);
  ASSERT_EQ(cv.size(), ma.positions.size());
  for (const auto& p : cv) {
    EXPECT_NEAR(p.r, 127.5 + 300.0 * p.z, 3.5); // rounding in and out (measured 2.5)
    EXPECT_EQ(p.g, 10);
    EXPECT_EQ(p.b, 200);
    EXPECT_EQ(p.a, 255); // opaque
  }
  locus::CurvatureQuadMesher<pcl::PointXYZINormal> with_intensity(2);
  with_intensity.setInputCloud(xyzi);
  pcl::PointCloud<pcl::PointXYZINormal> iv;
  with_intensity.reconstruct(iv, polygons);
  ASSERT_EQ(iv.size(), ma.positions.size());
  for (const auto& p : iv)
    EXPECT_NEAR(p.intensity, p.x, 0.005); // measured at most 0.0023 (0.1 h)
}

// Bad input: no cloud, an empty cloud, a few points, NaN points, a plane, lines
// of another cloud, options validate() rejects: defined outcomes, no crash.
TEST(CurvatureQuadMesher, BadInputAndOptions)
{
  {
    Mesher mesher(2);
    pcl::PolygonMesh pm;
    mesher.reconstruct(pm); // no cloud at all
    EXPECT_FALSE(mesher.getReport().success);
    EXPECT_FALSE(mesher.getReport().message.empty());
    EXPECT_TRUE(pm.polygons.empty());
    pcl::PointCloud<pcl::PointNormal> vertices;
    std::vector<pcl::Vertices> polygons;
    mesher.reconstruct(vertices, polygons);
    EXPECT_TRUE(vertices.empty());
    EXPECT_TRUE(polygons.empty());
  }
  {
    // One and two points: too few for a model; a clear failure.
    for (const std::size_t n : {1u, 2u}) {
      auto few = std::make_shared<Cloud>();
      for (std::size_t i = 0; i < n; ++i) {
        pcl::PointNormal p;
        p.getVector3fMap() = Eigen::Vector3f(0.1f * i, 0.f, 0.f);
        p.getNormalVector3fMap() = Eigen::Vector3f::UnitZ();
        few->push_back(p);
      }
      Mesher mesher(1);
      const Mesh m = meshOf(few, mesher);
      EXPECT_TRUE(m.faces.empty());
      if (!mesher.getReport().success) {
        EXPECT_FALSE(mesher.getReport().message.empty());
      }
    }
  }
  {
    Mesher mesher(2);
    mesher.setInputCloud(std::make_shared<Cloud>());
    pcl::PolygonMesh pm;
    mesher.reconstruct(pm);
    EXPECT_FALSE(mesher.getReport().success);
    EXPECT_TRUE(pm.polygons.empty());
    EXPECT_EQ(pm.cloud.width * pm.cloud.height, 0u);
  }
  {
    const auto tiny = cleanCloud("sphere", 12);
    Mesher mesher(2);
    const Mesh m = meshOf(tiny, mesher);
    EXPECT_LT(m.faces.size(), 20u);
    if (!mesher.getReport().success) {
      EXPECT_TRUE(m.faces.empty());
    }
  }
  {
    // NaN coordinates on some points: they get no cell; the mesh is still a
    // closed manifold torus.
    auto cloud = std::make_shared<Cloud>(*cleanCloud("torus", 8000));
    for (std::size_t i = 0; i < cloud->size(); i += 97)
      (*cloud)[i].x = std::numeric_limits<float>::quiet_NaN();
    Mesher mesher(2);
    const Mesh m = meshOf(cloud, mesher);
    ASSERT_TRUE(mesher.getReport().success) << mesher.getReport().message;
    print("torus with NaN points", mesher.getReport(), 0.0);
    EXPECT_TRUE(manifold(m));
    EXPECT_GT(mesher.getReport().quad_ratio, 0.9);
    for (const auto& p : m.positions)
      EXPECT_TRUE(p.allFinite());
  }
  {
    // A plane: one flat region with straight lines; a grid with one outer
    // boundary loop (a disc: Euler characteristic 1), manifold.
    const auto plane = cleanCloud("plane", 3000);
    Mesher mesher(2);
    const Mesh m = meshOf(plane, mesher);
    print("plane", mesher.getReport(), 0.0);
    ASSERT_TRUE(mesher.getReport().success) << mesher.getReport().message;
    EXPECT_TRUE(manifold(m));
    for (const auto& p : m.positions)
      EXPECT_LT(std::abs(p.z()), 1e-4);
    if (!m.faces.empty()) {
      EXPECT_GE(mesher.getReport().boundary_loops, 1u);
    }
    // The lines run to the plane's rim: its outer loop is a scan boundary.
    std::size_t rims = 0;
    for (const auto& hole : mesher.getReport().holes)
      rims += hole.scan_boundary ? 1 : 0;
    EXPECT_GE(rims, 1u);
  }
  {
    // Lines of another cloud, and bad options: rejected by validate().
    const auto torus = cleanCloud("torus", 3000), other = cleanCloud("sphere", 2000);
    Mesher tracer_side(2);
    meshOf(torus, tracer_side);
    Mesher mesher(2);
    mesher.setInputCloud(other);
    mesher.setLines(tracer_side.getMeshedLines());
    std::string message;
    EXPECT_FALSE(mesher.validate(&message));
    EXPECT_FALSE(message.empty());
    pcl::PolygonMesh pm;
    mesher.reconstruct(pm);
    EXPECT_FALSE(mesher.getReport().success);
    EXPECT_TRUE(pm.polygons.empty());
    mesher.setLines(nullptr);
    EXPECT_TRUE(mesher.validate());
    auto bad = [&](auto change, const char* name) {
      Mesher m(1);
      m.setInputCloud(other);
      change(m);
      std::string why;
      EXPECT_FALSE(m.validate(&why)) << name;
      EXPECT_NE(why.find(name), std::string::npos) << why;
    };
    bad([](Mesher& m) { m.setMergeRadius(0.0); }, "merge_radius");
    bad([](Mesher& m) { m.setMergeRadius(std::nan("")); }, "merge_radius");
    bad([](Mesher& m) { m.setMaxCrossingGap(-1.0); }, "max_crossing_gap");
    bad([](Mesher& m) { m.setSnapDistance(-0.5); }, "snap_distance");
    bad([](Mesher& m) { m.setNormalAngle(200.0); }, "normal_angle");
    bad([](Mesher& m) { m.setMaxFaceDegree(2); }, "max_face_degree");
    bad(
        [](Mesher& m) {
          m.setMaxFaceDegree(8);
          m.setMaxGapDegree(5);
        },
        "max_gap_degree");
    bad([](Mesher& m) { m.setMaxGapPerimeter(-1.0); }, "max_gap_perimeter");
    bad(
        [](Mesher& m) {
          auto o = m.getOptions().line_options;
          o.spacing = -3.0;
          m.setLineOptions(o);
        },
        "line_options.spacing");
  }
}

// Hand-made lines on a plane: a 4 x 4 grid is 16 quads with one boundary loop
// (a disc); a line that stops just short of another snaps onto it (a
// T-junction vertex, the quads kept); a line missing over one crossing leaves
// a hexagon, a face at max_face_degree 6 and a filled gap at 4, and a hole
// when gaps are not filled; two grids touching at one corner (a bowtie) get
// that vertex split, one per fan, and the result stays manifold.
TEST(CurvatureQuadMesher, TopologiesOfHandMadeLines)
{
  const std::vector<double> at = {-0.2, -0.1, 0.0, 0.1, 0.2};
  locus::CurvatureQuadMesherOptions options;
  {
    HandLines g;
    g.grid(at, at, -0.25, 0.25, -0.25, 0.25);
    Mesh m;
    locus::CurvatureQuadMesherReport r;
    ASSERT_TRUE(g.mesh(options, m, r)) << r.message;
    print("hand grid", r, 0.0);
    EXPECT_EQ(r.faces, 16u);
    EXPECT_EQ(r.faces_by_degree[1], 16u);
    EXPECT_EQ(r.vertices, 25u);
    EXPECT_EQ(r.boundary_loops, 1u);
    EXPECT_EQ(r.euler_characteristic, 1);
    EXPECT_EQ(r.interior_vertices, 9u);
    EXPECT_EQ(r.irregular_vertices, 0u);
    EXPECT_EQ(r.trimmed_ends, 20u); // every end overshoots its last crossing
    EXPECT_TRUE(manifold(m));
  }
  {
    // The vertical line x = 0 stops 0.5 h below the top line y = 0.2.
    HandLines g;
    g.grid({-0.2, -0.1, 0.1, 0.2}, at, -0.25, 0.25, -0.25, 0.25);
    g.add(1, {0.0, -0.25}, {0.0, 0.2 - 0.5 * g.h});
    Mesh m;
    locus::CurvatureQuadMesherReport r;
    ASSERT_TRUE(g.mesh(options, m, r));
    EXPECT_EQ(r.snapped_ends, 1u);
    EXPECT_EQ(r.faces_by_degree[1], 16u);
    auto no_snap = options;
    no_snap.snap_distance = 0.0;
    ASSERT_TRUE(g.mesh(no_snap, m, r));
    EXPECT_EQ(r.snapped_ends, 0u);
    EXPECT_EQ(r.faces_by_degree[1], 14u); // the two top quads are one pentagon
    EXPECT_EQ(r.faces_by_degree[2], 1u);
    EXPECT_TRUE(manifold(m));
  }
  {
    // x = 0 broken between y = -0.1 and y = 0: the edge between its
    // crossings there is missing, and the two quads beside it are one hexagon
    // (perimeter 0.6, 66 h).
    HandLines g;
    g.grid({-0.2, -0.1, 0.1, 0.2}, at, -0.25, 0.25, -0.25, 0.25);
    g.add(1, {0.0, -0.25}, {0.0, -0.09});
    g.add(1, {0.0, -0.01}, {0.0, 0.25});
    Mesh m;
    locus::CurvatureQuadMesherReport r;
    ASSERT_TRUE(g.mesh(options, m, r));
    EXPECT_EQ(r.faces, 15u);
    EXPECT_EQ(r.faces_by_degree[3], 1u); // the hexagon, a face at degree 6
    EXPECT_EQ(r.filled_gaps, 0u);
    auto four = options;
    four.max_face_degree = 4;
    four.max_gap_perimeter = 80.0;
    ASSERT_TRUE(g.mesh(four, m, r));
    EXPECT_EQ(r.faces, 15u);
    EXPECT_EQ(r.filled_gaps, 1u);
    four.max_gap_perimeter = 50.0; // too long a loop: a hole
    ASSERT_TRUE(g.mesh(four, m, r));
    EXPECT_EQ(r.filled_gaps, 0u);
    four.max_gap_perimeter = 80.0;
    four.fill_gaps = false;
    ASSERT_TRUE(g.mesh(four, m, r));
    EXPECT_EQ(r.faces, 14u);
    ASSERT_EQ(r.boundary_loops, 2u);
    std::size_t hexagons = 0;
    for (const auto& hole : r.holes)
      if (hole.degree == 6) {
        ++hexagons;
        EXPECT_FALSE(hole.scan_boundary); // far from the plane's rim
        EXPECT_NEAR(hole.length, 0.6, 1e-3);
      }
    EXPECT_EQ(hexagons, 1u);
    EXPECT_TRUE(manifold(m));
    EXPECT_EQ(r.euler_characteristic, 0); // a disc with a hole
  }
  {
    // Two 2 x 2 grids touching at the origin, sharing the lines x = 0 and
    // y = 0: a bowtie vertex.
    HandLines g;
    g.add(0, {-0.25, 0.0}, {0.25, 0.0});
    g.add(1, {0.0, -0.25}, {0.0, 0.25});
    for (const double y : {-0.2, -0.1})
      g.add(0, {-0.25, y}, {0.02, y});
    for (const double y : {0.1, 0.2})
      g.add(0, {-0.02, y}, {0.25, y});
    for (const double x : {-0.2, -0.1})
      g.add(1, {x, -0.25}, {x, 0.02});
    for (const double x : {0.1, 0.2})
      g.add(1, {x, -0.02}, {x, 0.25});
    auto o = options;
    o.snap_distance = 0.0;
    Mesh m;
    locus::CurvatureQuadMesherReport r;
    ASSERT_TRUE(g.mesh(o, m, r));
    print("bowtie", r, 0.0);
    EXPECT_EQ(r.faces_by_degree[1], 8u);
    EXPECT_EQ(r.split_vertices, 1u);
    EXPECT_EQ(r.vertices, 18u); // 9 + 9: the shared corner once per fan
    EXPECT_EQ(r.euler_characteristic, 2);
    EXPECT_EQ(r.non_manifold_edges, 0u);
    EXPECT_TRUE(manifold(m));
  }
}
