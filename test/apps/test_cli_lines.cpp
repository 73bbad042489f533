// locus lines: the default chain then the network, every output format read
// back, --raw, the density options, bad arguments, real scans.
#include "cli_runner.h"

#include <locus/io/polyline_io.h>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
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
  return ::scratchDir("lines", name);
}

} // namespace

// A noisy torus: the chain runs first (and says so), the network is written as
// .vtk, .obj and .dxf; the VTK and OBJ files read back with the report's line
// count, both families, closed lines; --raw skips the chain.
TEST(CliLines, WritesEveryFormatAfterTheChain)
{
  const auto dir = scratchDir("formats");
  const std::string in = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + in + "' --points 6000 --noise 0.5h -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string report = (dir / "r.json").string();
  const std::string vtk = (dir / "lines.vtk").string();
  r = runLocus("lines '" + in + "' '" + vtk + "' --spacing 10 --report '" + report +
               "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("default chain"), std::string::npos) << r.err;
  const Json j = readJsonFile(report);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["command"], "lines");
  EXPECT_EQ(j["raw"], false);
  EXPECT_TRUE(j["pipeline"]["success"].get<bool>());
  EXPECT_GT(j["pipeline"]["denoising_seconds"].get<double>(), 0.0);
  const Json& tr = j["tracer"];
  EXPECT_TRUE(tr["success"].get<bool>());
  EXPECT_EQ(j["options"]["spacing"], 10.0);
  EXPECT_GT(tr["coverage"][0].get<double>(), 0.9);
  EXPECT_GT(tr["coverage"][1].get<double>(), 0.9);
  for (const char* key :
       {"lines", "total_length", "stops", "cells_seconds", "trace_seconds"})
    EXPECT_TRUE(tr.contains(key)) << key;

  std::vector<locus::io::Polyline> lines;
  std::string err;
  ASSERT_TRUE(locus::io::readPolylines(vtk, lines, &err)) << err;
  EXPECT_EQ(lines.size(), tr["lines"].get<std::size_t>());
  std::size_t family[2] = {0, 0}, closed = 0;
  for (const auto& l : lines) {
    ++family[l.family & 1];
    closed += l.closed;
    EXPECT_GE(l.points.size(), 2u);
  }
  EXPECT_GT(family[0], 5u);
  EXPECT_GT(family[1], 5u);
  EXPECT_GT(closed, 0u);
  EXPECT_EQ(closed, tr["closed_lines"].get<std::size_t>());

  const std::string obj = (dir / "lines.obj").string();
  // The other formats (--raw, to save the chain's time: the same writer).
  const std::string again = (dir / "again.vtk").string();
  r = runLocus("lines '" + in + "' '" + again + "' --spacing 10 --raw -q");
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<locus::io::Polyline> from_vtk;
  ASSERT_TRUE(locus::io::readPolylines(again, from_vtk, &err)) << err;
  r = runLocus("lines '" + in + "' '" + obj + "' --spacing 10 --raw -q");
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<locus::io::Polyline> from_obj;
  ASSERT_TRUE(locus::io::readPolylines(obj, from_obj, &err)) << err;
  ASSERT_EQ(from_obj.size(), from_vtk.size());
  for (std::size_t k = 0; k < from_obj.size(); ++k) {
    EXPECT_EQ(from_obj[k].points.size(), from_vtk[k].points.size());
    EXPECT_EQ(from_obj[k].closed, from_vtk[k].closed);
  }
  const std::string dxf = (dir / "lines.dxf").string();
  r = runLocus("lines '" + in + "' '" + dxf + "' --spacing 10 --raw -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(std::filesystem::file_size(dxf), 1000u);

  // locus eval scores the lines file against the truth.
  const std::string scores = (dir / "eval.json").string();
  r = runLocus("eval '" + vtk + "' '" + in + "' --report '" + scores + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("tangent error"), std::string::npos) << r.out;
  const Json e = readJsonFile(scores);
  ASSERT_TRUE(e["lines"].is_object()) << e.dump();
  for (int family = 0; family < 2; ++family) {
    const Json& f = e["lines"]["families"][family];
    EXPECT_LT(f["tangent_error_mean_deg"].get<double>(), 3.0) << f.dump();
    EXPECT_GT(f["coverage"].get<double>(), 0.9) << f.dump();
    EXPECT_GT(f["neighbour_spacing"].get<double>(), 0.0) << f.dump();
  }
  EXPECT_LT(e["lines"]["rms_distance_over_noise"].get<double>(), 0.5);

  // --raw: no chain; the tolerance mode.
  const std::string raw = (dir / "raw.vtk").string();
  r = runLocus("lines '" + in + "' '" + raw +
               "' --raw --line-tolerance 2e-4 --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("default chain"), std::string::npos) << r.err;
  const Json k = readJsonFile(report);
  EXPECT_EQ(k["raw"], true);
  EXPECT_FALSE(k.contains("pipeline"));
  EXPECT_EQ(k["options"]["line_tolerance"], 2e-4);
  EXPECT_GT(k["tracer"]["lines"].get<int>(), 10);
}

// Usage errors exit 2 before any work; a missing input exits 1.
TEST(CliLines, RejectsBadArguments)
{
  const auto dir = scratchDir("bad");
  const std::string in = (dir / "s.pcd").string();
  auto r = runLocus("synth sphere '" + in + "' --points 500 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string out = (dir / "l.vtk").string();
  r = runLocus("lines '" + in + "' '" + out + "' --spacing 8 --line-tolerance 1e-4");
  EXPECT_EQ(r.code, 2) << r.err;
  r = runLocus("lines '" + in + "' '" + (dir / "l.ply").string() + "'");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(".vtk, .obj or .dxf"), std::string::npos) << r.err;
  r = runLocus("lines '" + in + "' '" + out + "' --spacing -1");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--spacing"), std::string::npos) << r.err;
  r = runLocus("lines '" + (dir / "missing.pcd").string() + "' '" + out + "'");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// Real scans trace without failure: the bunny's vertices (coverage above 0.8:
// measured 0.95 / 0.94) and the kitten.
TEST(CliLines, RealScans)
{
  const auto dir = scratchDir("scans");
  for (const char* name : {"kitten.xyz", "stanford-bunny.obj"}) {
    const std::string in = std::string(LOCUS_SOURCE_DIR) + "/data/" + name;
    const std::string report = (dir / "r.json").string();
    const auto r = runLocus("lines '" + in + "' '" + (dir / "l.vtk").string() +
                            "' -q --report '" + report + "'");
    ASSERT_EQ(r.code, 0) << name << ": " << r.err;
    const Json j = readJsonFile(report);
    EXPECT_GT(j["tracer"]["lines"].get<int>(), 50) << name;
    EXPECT_GT(j["tracer"]["coverage"][0].get<double>(), 0.8) << name;
    EXPECT_GT(j["tracer"]["coverage"][1].get<double>(), 0.8) << name;
  }
}

// The organized stereo frame with its NaN holes (a band of 60 of its 480 rows,
// 38,400 points: the whole frame takes minutes, a performance issue): the
// chain and the network run without failure.
TEST(CliLines, OrganizedStereoFrameWithHoles)
{
  const auto dir = scratchDir("stereo");
  pcl::PointCloud<pcl::PointXYZRGBA> frame, band;
  ASSERT_EQ(pcl::io::loadPCDFile(std::string(LOCUS_SOURCE_DIR) +
                                     "/data/table_scene_mug_stereo_textured.pcd",
                                 frame),
            0);
  ASSERT_EQ(frame.height, 480u);
  band.width = frame.width;
  band.height = 60;
  band.is_dense = false;
  std::size_t holes = 0;
  for (std::uint32_t row = 240; row < 300; ++row)
    for (std::uint32_t col = 0; col < frame.width; ++col) {
      band.push_back(frame.at(col, row));
      holes += !std::isfinite(frame.at(col, row).x);
    }
  band.width = frame.width;
  band.height = 60;
  EXPECT_GT(holes, 100u);
  const std::string in = (dir / "band.pcd").string();
  ASSERT_EQ(pcl::io::savePCDFileBinary(in, band), 0);
  const std::string report = (dir / "r.json").string();
  const auto r = runLocus("lines '" + in + "' '" + (dir / "l.vtk").string() +
                          "' -q --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json j = readJsonFile(report);
  EXPECT_TRUE(j["pipeline"]["normals_estimated"].get<bool>());
  EXPECT_GT(j["tracer"]["lines"].get<int>(), 20);
  std::vector<locus::io::Polyline> lines;
  std::string err;
  ASSERT_TRUE(locus::io::readPolylines((dir / "l.vtk").string(), lines, &err)) << err;
  for (const auto& l : lines)
    for (const auto& p : l.points)
      ASSERT_TRUE(p.allFinite());
}
