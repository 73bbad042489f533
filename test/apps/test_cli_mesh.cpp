// locus mesh and locus run: the chain, the lines and the quad mesh; every output format
// read back; locus eval on the mesh; --triangulate, the density options, bad arguments,
// far from the origin.
#include "cli_runner.h"

#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>
#include <locus/synth/mesh_metrics.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>

namespace {

using Json = nlohmann::json;

Json
readJsonFile(const std::string& path)
{
  return Json::parse(slurp(path), nullptr, false); // discarded (not an object) on error
}

std::filesystem::path
scratchDir(const std::string& name)
{
  return ::scratchDir("mesh", name);
}

locus::synth::MeshGeometry
readBack(const std::string& path)
{
  pcl::PolygonMesh mesh;
  std::string err;
  EXPECT_TRUE(locus::io::readMesh(path, mesh, &err)) << err;
  locus::synth::MeshGeometry g;
  EXPECT_TRUE(locus::synth::meshGeometry(mesh, g)) << path;
  return g;
}

} // namespace

// A clean torus: a closed quad mesh in .ply, .obj and .vtk, with the report's
// face count; locus eval scores it (quads, Euler characteristic 0, edges along
// the principal directions).
TEST(CliMesh, ClosedTorusInEveryFormatAndEval)
{
  const auto dir = scratchDir("torus");
  const std::string in = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + in + "' --points 8000 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string report = (dir / "r.json").string();
  const std::string ply = (dir / "mesh.ply").string();
  r = runLocus("mesh '" + in + "' '" + ply + "' --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("default chain"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("quads"), std::string::npos) << r.out;
  const Json j = readJsonFile(report);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["command"], "mesh");
  const Json& m = j["mesher"];
  EXPECT_TRUE(m["success"].get<bool>());
  EXPECT_EQ(m["non_manifold_edges"], 0);
  EXPECT_EQ(m["euler_characteristic"], 0);
  EXPECT_GE(m["quad_ratio"].get<double>(), 0.95);
  EXPECT_TRUE(j["pipeline"]["success"].get<bool>());
  EXPECT_TRUE(j["tracer"]["success"].get<bool>());
  const std::size_t faces = m["output_faces"].get<std::size_t>();
  EXPECT_EQ(readBack(ply).faces.size(), faces);
  for (const char* ext : {"obj", "vtk"}) {
    const std::string out = (dir / ("mesh." + std::string(ext))).string();
    r = runLocus("mesh '" + in + "' '" + out + "' -q");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(readBack(out).faces.size(), faces) << ext;
  }
  const std::string ev = (dir / "eval.json").string();
  r = runLocus("eval '" + ply + "' '" + in + "' --report '" + ev + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json e = readJsonFile(ev);
  ASSERT_TRUE(e.contains("mesh")) << r.out;
  EXPECT_EQ(e["mesh"]["faces"].get<std::size_t>(), faces);
  EXPECT_EQ(e["mesh"]["euler_characteristic"], 0);
  EXPECT_EQ(e["mesh"]["non_manifold_edges"], 0);
  EXPECT_EQ(e["mesh"]["boundary_edges"], 0);
  EXPECT_LT(e["mesh"]["edge_angle_mean_deg"].get<double>(), 3.0);
  EXPECT_GT(e["mesh"]["samples_within_2h"].get<double>(), 0.95);
  EXPECT_GT(e["mesh"]["scaled_jacobian_min"].get<double>(), 0.5);
}

// --triangulate gives triangles only; --line-tolerance and --spacing change
// the mesh; far from the origin the mesh lands on the input's coordinates.
TEST(CliMesh, TriangulateDensityAndShift)
{
  const auto dir = scratchDir("options");
  const std::string in = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + in + "' --points 6000 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string quads = (dir / "q.ply").string();
  ASSERT_EQ(runLocus("mesh '" + in + "' '" + quads + "' -q --raw").code, 0);
  const std::string tris = (dir / "t.ply").string();
  r = runLocus("mesh '" + in + "' '" + tris + "' -q --raw --triangulate");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto q = readBack(quads), t = readBack(tris);
  std::size_t expected = 0;
  for (const auto& f : q.faces)
    expected += f.size() - 2;
  EXPECT_EQ(t.faces.size(), expected);
  for (const auto& f : t.faces)
    EXPECT_EQ(f.size(), 3u);
  const std::string dense = (dir / "d.ply").string();
  const std::string dense_report = (dir / "d.json").string();
  ASSERT_EQ(runLocus("mesh '" + in + "' '" + dense +
                     "' -q --raw --spacing 6 --report '" + dense_report + "'")
                .code,
            0);
  EXPECT_GT(readBack(dense).faces.size(), q.faces.size());
  // --spacing is exactly the spacing used; the default is chosen in [5, 10] h.
  EXPECT_DOUBLE_EQ(readJsonFile(dense_report)["tracer"]["spacing"].get<double>(), 6.0);
  const std::string default_report = (dir / "q.json").string();
  ASSERT_EQ(runLocus("mesh '" + in + "' '" + quads + "' -q --raw --report '" +
                     default_report + "'")
                .code,
            0);
  const double chosen = readJsonFile(default_report)["tracer"]["spacing"].get<double>();
  EXPECT_GE(chosen, 5.0);
  EXPECT_LE(chosen, 10.0);

  // The same torus 1e6 away: the mesh is the same mesh, moved.
  const std::string far_in = (dir / "far.xyz").string();
  {
    locus::io::CloudData data;
    std::string err;
    ASSERT_TRUE(locus::io::readCloud(in, data, &err)) << err;
    std::ofstream out(far_in);
    out.precision(17);
    for (const auto& p : *data.cloud)
      out << p.x + 1e6 << ' ' << p.y - 2e6 << ' ' << p.z + 5e5 << ' ' << p.normal_x
          << ' ' << p.normal_y << ' ' << p.normal_z << '\n';
  }
  const std::string far = (dir / "far.ply").string();
  r = runLocus("mesh '" + far_in + "' '" + far + "' -q --raw");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto f = readBack(far);
  ASSERT_FALSE(f.vertices.empty());
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& v : f.vertices)
    centre += v;
  centre /= static_cast<double>(f.vertices.size());
  EXPECT_NEAR(centre.x(), 1e6, 1.0);
  EXPECT_NEAR(centre.y(), -2e6, 1.0);
  EXPECT_NEAR(centre.z(), 5e5, 1.0);
  EXPECT_NEAR(static_cast<double>(f.faces.size()),
              static_cast<double>(q.faces.size()),
              0.05 * static_cast<double>(q.faces.size()));
}

// Bad arguments: usage errors (exit 2) before any work; unreadable input and a
// cloud with no surface (exit 1), one line each, no output written.
TEST(CliMesh, BadArguments)
{
  const auto dir = scratchDir("bad");
  const std::string in = (dir / "torus.pcd").string();
  ASSERT_EQ(runLocus("synth torus '" + in + "' --points 3000 -q").code, 0);
  auto r = runLocus("mesh '" + in + "' '" + (dir / "m.txt").string() + "'");
  EXPECT_EQ(r.code, 2) << r.err;
  r = runLocus("mesh '" + in + "' '" + (dir / "m.ply").string() + "' --spacing -3");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--spacing"), std::string::npos) << r.err;
  r = runLocus("mesh '" + in + "' '" + (dir / "m.ply").string() +
               "' --spacing 5 --line-tolerance 1e-4");
  EXPECT_EQ(r.code, 2) << r.err;
  r = runLocus("mesh '" + (dir / "missing.pcd").string() + "' '" +
               (dir / "m.ply").string() + "'");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.ply"));
  // A dozen points: a clear failure, no file.
  const std::string tiny = (dir / "tiny.xyz").string();
  {
    std::ofstream out(tiny);
    for (int i = 0; i < 12; ++i)
      out << i * 0.1 << ' ' << (i % 3) * 0.1 << " 0\n";
  }
  r = runLocus("mesh '" + tiny + "' '" + (dir / "tiny.ply").string() + "' -q");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "tiny.ply"));
  // locus eval on truncated mesh files: one error line, exit 1.
  {
    std::ofstream(dir / "bad.ply") << "ply\nformat ascii 1.0\nelement vertex 5\n"
                                      "property float x\nend_header\n1 2\n";
    std::ofstream(dir / "bad.vtk") << "# vtk DataFile Version 4.2\nbad\nASCII\n"
                                      "DATASET POLYDATA\nPOINTS 3 float\n0 0\n";
  }
  for (const char* bad : {"bad.ply", "bad.vtk"}) {
    r = runLocus("eval '" + (dir / bad).string() + "' '" + in + "'");
    EXPECT_EQ(r.code, 1) << bad << ": " << r.err;
    EXPECT_NE(r.err.find("locus: error:"), std::string::npos) << r.err;
  }
}

// locus run: every file of the run folder, readable; an existing folder is
// kept unless --force; a run that fails leaves neither OUTDIR nor its
// OUTDIR.partial.
TEST(CliRun, WritesTheWholeRunFolderOrNothing)
{
  const auto dir = scratchDir("run");
  const std::string in = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + in + "' --points 6000 --noise 0.25h -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto out = dir / "out";
  r = runLocus("run '" + in + "' '" + out.string() + "' -q");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* name : {"cleaned.pcd",
                           "curvature.pcd",
                           "removed_indices.txt",
                           "lines.vtk",
                           "mesh.ply",
                           "mesh.vtk",
                           "report.json"})
    EXPECT_TRUE(std::filesystem::exists(out / name)) << name;
  EXPECT_FALSE(std::filesystem::exists(dir / "out.partial"));
  const Json j = readJsonFile((out / "report.json").string());
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["command"], "run");
  EXPECT_TRUE(j.contains("threads") && j.contains("shift")); // as --report states them
  EXPECT_TRUE(j["success"].get<bool>());
  EXPECT_TRUE(j["pipeline"]["success"].get<bool>());
  // The cleaned cloud and the removed indices partition the input.
  locus::io::CloudData cleaned, curvature;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud((out / "cleaned.pcd").string(), cleaned, &err))
      << err;
  ASSERT_TRUE(locus::io::readCloud((out / "curvature.pcd").string(), curvature, &err))
      << err;
  EXPECT_EQ(curvature.cloud->size(), cleaned.cloud->size());
  std::ifstream removed(out / "removed_indices.txt");
  std::size_t count = 0, index = 0, previous = 0;
  while (removed >> index) {
    EXPECT_LT(index, 6000u);
    if (count > 0) {
      EXPECT_GT(index, previous);
    }
    previous = index;
    ++count;
  }
  EXPECT_EQ(count + cleaned.cloud->size(), 6000u);
  EXPECT_EQ(j["pipeline"]["outliers_removed"].get<std::size_t>(), count);
  const auto ply = readBack((out / "mesh.ply").string());
  EXPECT_EQ(ply.faces.size(), j["mesher"]["output_faces"].get<std::size_t>());
  EXPECT_EQ(readBack((out / "mesh.vtk").string()).faces.size(), ply.faces.size());
  std::vector<locus::io::Polyline> lines;
  ASSERT_TRUE(locus::io::readPolylines((out / "lines.vtk").string(), lines, &err))
      << err;
  EXPECT_EQ(lines.size(), j["tracer"]["lines"].get<std::size_t>());

  // An existing folder: usage error, kept; --force replaces it.
  r = runLocus("run '" + in + "' '" + out.string() + "' -q");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(out / "mesh.ply"));
  r = runLocus("run '" + in + "' '" + out.string() + "' --force -q");
  EXPECT_EQ(r.code, 0) << r.err;

  // A run that fails (too few points): one line, exit 1, no output at all.
  const std::string tiny = (dir / "tiny.xyz").string();
  std::ofstream(tiny) << "0 0 0\n1 0 0\n0 1 0\n";
  const auto bad = dir / "bad";
  r = runLocus("run '" + tiny + "' '" + bad.string() + "' -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(std::filesystem::exists(bad));
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.partial"));
  r = runLocus("run '" + in + "' '" + (dir / "s").string() + "' --spacing 0 -q");
  EXPECT_EQ(r.code, 2);
}
