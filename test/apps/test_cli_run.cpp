// locus run end to end (every output, scored through locus eval), its flags
// (--until, --skip, --no-pictures), its report's schema, bad input through the
// whole pipeline; locus render (CLI): pictures, colours, bad arguments.
#include "cli_runner.h"

#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>

#include <pcl/io/ply_io.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
namespace io = locus::io;

Json
jsonOf(const fs::path& path)
{
  std::ifstream in(path);
  return Json::parse(in, nullptr, false);
}

/// `locus eval FILE GT` with the run's removed indices; its JSON report.
Json
evalOf(const fs::path& run, const std::string& file, const std::string& gt)
{
  const fs::path report = run.parent_path() / ("eval_" + file + ".json");
  const auto r =
      runLocus("eval '" + (run / file).string() + "' '" + gt + "' --removed-indices '" +
               (run / "removed_indices.txt").string() + "' --report '" +
               report.string() + "' -q");
  EXPECT_EQ(r.code, 0) << file << ": " << r.err;
  return jsonOf(report);
}

/// The PNG's width and height from its header (0 when it is not a PNG).
std::pair<unsigned, unsigned>
pngSize(const fs::path& path)
{
  std::ifstream in(path, std::ios::binary);
  unsigned char h[24] = {};
  in.read(reinterpret_cast<char*>(h), 24);
  if (!in || h[1] != 'P' || h[2] != 'N' || h[3] != 'G')
    return {0, 0};
  const auto be = [&](int at) {
    return unsigned(h[at]) << 24 | unsigned(h[at + 1]) << 16 |
           unsigned(h[at + 2]) << 8 | unsigned(h[at + 3]);
  };
  return {be(16), be(20)};
}

TEST(CliRun, NoisyTorusWithOutliersEndToEnd)
{
  const auto dir = scratchDir("run", "e2e");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt +
                    "' --points 8000 --noise 0.5h --outliers 0.05 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path out = dir / "out";
  r = runLocus("run '" + gt + "' '" + out.string() + "' --threads 2");
  ASSERT_EQ(r.code, 0) << r.err;
  // The stage count and the stages' names on stderr.
  for (const char* stage : {"[1/7] outliers",
                            "[2/7] denoising",
                            "[3/7] field",
                            "[4/7] lines",
                            "[5/7] mesh",
                            "[6/7] write",
                            "[7/7] pictures"})
    EXPECT_NE(r.err.find(stage), std::string::npos) << stage << "\n" << r.err;
  for (const char* png : {"curvature.png", "lines.png", "mesh.png"}) {
    EXPECT_EQ(pngSize(out / png), std::make_pair(1200u, 900u)) << png;
    EXPECT_NE(r.out.find(png), std::string::npos) << r.out;
  }
  // The report's schema: one row per stage with seconds and peak memory.
  const Json j = jsonOf(out / "report.json");
  ASSERT_TRUE(j.is_object());
  ASSERT_EQ(j["stages"].size(), 7u);
  for (const auto& row : j["stages"]) {
    EXPECT_TRUE(row["stage"].is_string());
    EXPECT_GE(row["seconds"].get<double>(), 0.0);
    EXPECT_GT(row["peak_memory_mb"].get<double>(), 1.0);
  }
  EXPECT_GT(j["peak_memory_mb"].get<double>(), 1.0);
  for (const char* key : {"pipeline",
                          "tracer",
                          "mesher",
                          "options",
                          "chain_options",
                          "pictures",
                          "threads",
                          "shift",
                          "seconds"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["pipeline"]["denoising"].contains("iterations") ||
              j["pipeline"]["denoising"].is_object());
  EXPECT_EQ(j["threads"].get<int>(), 2);

  // Loose checks of every stage through locus eval.
  const Json c = evalOf(out, "curvature.pcd", gt);
  EXPECT_LT(c["curvature"]["rel_rms"].get<double>(), 0.2);
  EXPECT_GT(c["outliers"]["f1"].get<double>(), 0.9);
  EXPECT_GT(c["positions"]["reduction"].get<double>(), 0.4) << "denoised";
  const Json l = evalOf(out, "lines.vtk", gt);
  for (const auto& f : l["lines"]["families"]) {
    EXPECT_LT(f["tangent_error_mean_deg"].get<double>(), 2.0);
    EXPECT_GT(f["coverage"].get<double>(), 0.9);
  }
  const Json m = evalOf(out, "mesh.ply", gt)["mesh"];
  EXPECT_GT(m["quad_ratio"].get<double>(), 0.9);
  EXPECT_EQ(m["non_manifold_edges"].get<int>(), 0);
  EXPECT_GT(m["samples_within_2h"].get<double>(), 0.95);
}

TEST(CliRun, UntilAndSkip)
{
  const auto dir = scratchDir("run", "until");
  const std::string in = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + in + "' --points 5000 --noise 0.25h -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path field = dir / "field";
  r = runLocus("run '" + in + "' '" + field.string() +
               "' --until field --skip denoising");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* name : {"cleaned.pcd",
                           "curvature.pcd",
                           "removed_indices.txt",
                           "curvature.png",
                           "report.json"})
    EXPECT_TRUE(fs::exists(field / name)) << name;
  for (const char* name : {"lines.vtk", "mesh.ply", "lines.png", "mesh.png"})
    EXPECT_FALSE(fs::exists(field / name)) << name;
  EXPECT_NE(r.err.find("[3/4] write"), std::string::npos) << r.err;
  Json j = jsonOf(field / "report.json");
  EXPECT_FALSE(j["chain_options"].is_null());
  EXPECT_EQ(j["pipeline"]["denoising_seconds"].get<double>(), 0.0);
  EXPECT_FALSE(j.contains("tracer"));
  // The skipped denoising leaves the inliers where they were.
  locus::io::CloudData input, cleaned;
  ASSERT_TRUE(locus::io::readCloud(in, input));
  ASSERT_TRUE(locus::io::readCloud((field / "cleaned.pcd").string(), cleaned));
  ASSERT_GT(cleaned.cloud->size(), 0u);
  const auto& p = (*cleaned.cloud)[0];
  bool found = false;
  for (const auto& q : *input.cloud)
    found = found || (q.x == p.x && q.y == p.y && q.z == p.z);
  EXPECT_TRUE(found);

  const fs::path lines = dir / "lines";
  r = runLocus("run '" + in + "' '" + lines.string() +
               "' --until lines --skip outliers --skip pictures -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(lines / "lines.vtk"));
  EXPECT_FALSE(fs::exists(lines / "mesh.ply"));
  EXPECT_FALSE(fs::exists(lines / "curvature.png"));
  j = jsonOf(lines / "report.json");
  EXPECT_EQ(j["pipeline"]["outliers_removed"].get<int>(), 0);
  EXPECT_EQ(j["stages"].size(), 4u); // denoising, field, lines, write

  r = runLocus("run '" + in + "' '" + (dir / "x").string() + "' --until nothing -q");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--until"), std::string::npos);
  r = runLocus("run '" + in + "' '" + (dir / "x").string() + "' --skip field -q");
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(dir / "x"));
  r = runLocus("run '" + in + "' '" + (dir / "np").string() +
               "' --no-pictures --until field -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir / "np" / "curvature.png"));
}

/// Every output of a run on `scan` exists and parses; the removed indices and
/// the cleaned cloud partition the input; returns the report.
Json
checkRunOf(const std::string& scan, const fs::path& out, const std::string& flags)
{
  const auto r = runLocus("run '" + scan + "' '" + out.string() + "' -q " + flags);
  EXPECT_EQ(r.code, 0) << scan << ": " << r.err;
  io::CloudData input, cleaned, curvature;
  std::string err;
  EXPECT_TRUE(io::readCloud(scan, input, io::ReadOptions(), &err)) << err;
  EXPECT_TRUE(
      io::readCloud((out / "cleaned.pcd").string(), cleaned, io::ReadOptions(), &err))
      << err;
  EXPECT_TRUE(io::readCloud(
      (out / "curvature.pcd").string(), curvature, io::ReadOptions(), &err))
      << err;
  EXPECT_EQ(curvature.cloud->size(), cleaned.cloud->size());
  EXPECT_TRUE(cleaned.cloud->is_dense) << "no NaN point survives";
  std::size_t removed = 0;
  {
    std::ifstream in(out / "removed_indices.txt");
    for (std::size_t i; in >> i; ++removed)
      EXPECT_LT(i, input.cloud->size());
  }
  EXPECT_EQ(removed + cleaned.cloud->size(), input.cloud->size());
  std::size_t non_finite = 0;
  for (const auto& p : *input.cloud)
    non_finite += !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z);
  EXPECT_GE(removed, non_finite) << "every NaN point is listed as removed";
  std::vector<io::Polyline> lines;
  EXPECT_TRUE(io::readPolylines((out / "lines.vtk").string(), lines, &err)) << err;
  EXPECT_GT(lines.size(), 10u);
  pcl::PolygonMesh mesh;
  EXPECT_EQ(pcl::io::loadPLYFile((out / "mesh.ply").string(), mesh), 0);
  EXPECT_FALSE(mesh.polygons.empty());
  for (const char* png : {"curvature.png", "lines.png", "mesh.png"})
    EXPECT_EQ(pngSize(out / png), std::make_pair(1200u, 900u)) << png;
  const Json j = jsonOf(out / "report.json");
  EXPECT_TRUE(j.is_object() && j["success"].get<bool>());
  return j;
}

// The bundled scans with no flags but the pictures' up axis: the bunny's mesh
// vertices (no normals; measured 605 lines, 87.2% quads) and the organized
// stereo frame with its NaN holes (97,920 of 307,200 points; about 2 minutes
// on 2 threads). Lines of curvature on its flat table are not defined, so its
// mesh is only checked to exist (docs/algorithm.md).
TEST(CliRun, BundledScans)
{
  const auto dir = scratchDir("run", "scans");
  const std::string data = std::string(LOCUS_SOURCE_DIR) + "/data/";
  const Json bunny = checkRunOf(data + "stanford-bunny.obj", dir / "bunny", "--up y");
  EXPECT_TRUE(bunny["pipeline"]["normals_estimated"].get<bool>());
  EXPECT_GT(bunny["tracer"]["lines"].get<int>(), 300);
  EXPECT_GT(bunny["mesher"]["quad_ratio"].get<double>(), 0.8);
  EXPECT_EQ(bunny["mesher"]["non_manifold_edges"].get<int>(), 0);
  const Json stereo =
      checkRunOf(data + "table_scene_mug_stereo_textured.pcd", dir / "stereo", "");
  EXPECT_GT(stereo["tracer"]["lines"].get<int>(), 300);
  EXPECT_EQ(stereo["mesher"]["non_manifold_edges"].get<int>(), 0);
}

TEST(CliRun, BadInputThroughTheWholePipeline)
{
  const auto dir = scratchDir("run", "bad");
  const auto fails = [&](const std::string& name, const std::string& args, int code) {
    const fs::path out = dir / ("out_" + name);
    const auto r = runLocus("run " + args + " '" + out.string() + "' -q");
    EXPECT_EQ(r.code, code) << name << ": " << r.err;
    EXPECT_EQ(lineCount(r.err), 1u) << name << ": one line\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << name;
    EXPECT_FALSE(fs::exists(dir / ("out_" + name + ".partial"))) << name;
  };
  std::ofstream(dir / "empty.xyz").close();
  fails("zero_bytes", "'" + (dir / "empty.xyz").string() + "'", 1);
  std::ofstream(dir / "one.xyz") << "1 2 3\n";
  fails("one_point", "'" + (dir / "one.xyz").string() + "'", 1);
  {
    std::ofstream nan(dir / "nan.pcd");
    nan << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 "
           "1\n"
           "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n"
           "nan nan nan\nnan nan nan\nnan nan nan\n";
  }
  fails("all_nan", "'" + (dir / "nan.pcd").string() + "'", 1);
  {
    std::ofstream plane(dir / "plane.xyz"); // no normals: estimated
    for (int i = 0; i < 60; ++i)
      for (int k = 0; k < 60; ++k)
        plane << 0.01 * i << ' ' << 0.01 * k + 0.003 * (i % 2) << " 0\n";
  }
  {
    // A planar cloud has no lines of curvature: the run fails at the lines
    // (or the mesh), with nothing left behind.
    const fs::path out = dir / "out_plane";
    const auto r = runLocus("run '" + (dir / "plane.xyz").string() + "' '" +
                            out.string() + "' -q");
    if (r.code == 0) {
      EXPECT_TRUE(fs::exists(out / "report.json"));
    } else {
      EXPECT_EQ(r.code, 1) << r.err;
      EXPECT_EQ(lineCount(r.err), 1u) << r.err;
      EXPECT_FALSE(fs::exists(out));
      EXPECT_FALSE(fs::exists(dir / "out_plane.partial"));
    }
  }
  fails("missing", "'" + (dir / "missing.pcd").string() + "'", 1);
  // An unwritable output folder: one line, exit 1, nothing written.
  const auto r =
      runLocus("synth torus '" + (dir / "t.pcd").string() + "' --points 3000 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto u = runLocus("run '" + (dir / "t.pcd").string() + "' /proc/locus_run -q");
  EXPECT_EQ(u.code, 1) << u.err;
  EXPECT_EQ(lineCount(u.err), 1u) << u.err;
}

TEST(CliRender, PicturesOfCloudsLinesAndMeshes)
{
  const auto dir = scratchDir("render", "all");
  const std::string in = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + in + "' --points 5000 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string k = (dir / "k.pcd").string();
  r = runLocus("curvature '" + in + "' '" + k + "' -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path report = dir / "render.json";
  r = runLocus("render '" + k + "' '" + (dir / "k2.png").string() +
               "' --color k2 --view top --size 640x480 --report '" + report.string() +
               "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(pngSize(dir / "k2.png"), std::make_pair(640u, 480u));
  Json j = jsonOf(report);
  EXPECT_EQ(j["color"], "k2");
  EXPECT_EQ(j["points"].get<int>(), 5000);
  EXPECT_LT(j["range"][0].get<double>(), 0.0) << "k2 changes sign on the torus";
  EXPECT_DOUBLE_EQ(j["range"][0].get<double>(), -j["range"][1].get<double>());
  // The default field of a curvature cloud is the mean curvature.
  r = runLocus("render '" + k + "' '" + (dir / "mean.png").string() + "' --report '" +
               report.string() + "' -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(jsonOf(report)["color"], "mean");
  for (const char* f : {"k1", "gauss", "confidence", "flags"}) {
    r = runLocus("render '" + k + "' '" + (dir / (std::string(f) + ".png")).string() +
                 "' --color " + f + " --size 200x150 -q");
    EXPECT_EQ(r.code, 0) << f << ": " << r.err;
  }
  // Lines and a mesh from a run over the cloud; a mesh file alone.
  const fs::path run = dir / "run";
  r = runLocus("run '" + in + "' '" + run.string() + "' --no-pictures -q");
  ASSERT_EQ(r.code, 0) << r.err;
  r = runLocus("render '" + (run / "curvature.pcd").string() + "' '" +
               (dir / "lines.png").string() + "' --color none --lines '" +
               (run / "lines.vtk").string() + "' --report '" + report.string() +
               "' -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(jsonOf(report)["lines"].get<int>(), 10);
  r = runLocus("render '" + (run / "mesh.ply").string() + "' '" +
               (dir / "mesh.png").string() + "' --view front --report '" +
               report.string() + "' -q");
  ASSERT_EQ(r.code, 0) << r.err;
  j = jsonOf(report);
  EXPECT_GT(j["faces"].get<int>(), 100);
  EXPECT_EQ(j["points"].get<int>(), 0) << "a mesh file draws its faces";

  // Bad arguments: one line, exit 2 (usage) or 1, no picture.
  const auto bad = [&](const std::string& args, int code) {
    const fs::path png = dir / "bad.png";
    const auto b = runLocus("render " + args + " -q");
    EXPECT_EQ(b.code, code) << args << ": " << b.err;
    EXPECT_EQ(lineCount(b.err), 1u) << args << "\n" << b.err;
    EXPECT_FALSE(fs::exists(png));
  };
  const std::string png = "'" + (dir / "bad.png").string() + "'";
  bad("'" + in + "' " + png + " --color k2", 2); // no curvature fields
  bad("'" + k + "' " + png + " --color curvy", 2);
  bad("'" + k + "' " + png + " --view side", 2);
  bad("'" + k + "' " + png + " --size 10x10", 2);
  bad("'" + k + "' " + png + " --size big", 2);
  bad("'" + k + "' '" + (dir / "bad.jpg").string() + "'", 2);
  bad("'" + (dir / "missing.pcd").string() + "' " + png, 1);
  bad("'" + k + "' " + png + " --lines '" + (dir / "missing.vtk").string() + "'", 1);
  bad("'" + k + "' /nonexistent/folder/x.png", 1);
}

} // namespace
