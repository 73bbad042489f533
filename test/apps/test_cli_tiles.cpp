// locus tile and locus merge: tiles run as independent jobs under GNU parallel
// agree with the untiled run (curvature bit for bit where the halo covers the
// chain's reach; the denoised surface within 5%), the manifest's contract,
// and bad input (docs/tiles.md).
#include "cli_runner.h"

#include <locus/io/cloud_io.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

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

std::string
q(const fs::path& p)
{
  return "'" + p.string() + "'";
}

/// A cloud as read, with its extra fields by name.
struct Read
{
  io::CloudData data;
  std::vector<double> field(const std::string& name) const
  {
    std::vector<double> v;
    EXPECT_TRUE(io::readField(data.extra, name, v)) << name;
    return v;
  }
};

Read
readOf(const fs::path& path)
{
  Read r;
  std::string err;
  EXPECT_TRUE(io::readCloud(path.string(), r.data, &err)) << err;
  return r;
}

/// Runs `command {} ...` over the manifest's tiles.txt with GNU parallel (2 jobs).
void
runTiles(const fs::path& dir, const std::string& command)
{
  ASSERT_EQ(runCommand("command -v parallel").code, 0)
      << "GNU parallel is needed (scripts/install-deps.sh installs it)";
  const auto r = runCommand("parallel --will-cite --halt now,fail=1 -j2 '" +
                            std::string(LOCUS_TOOL) + "' " + command +
                            " :::: " + q(dir / "tiles.txt"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
}

/// Distance of a point to the reference torus of locus synth (R = 1, r = 0.4).
double
torusDistance(const pcl::PointNormal& p)
{
  const double rho = std::hypot(p.x, p.y) - 1.0;
  return std::abs(std::hypot(rho, static_cast<double>(p.z)) - 0.4);
}

/// RMS distance to the torus of the points within 0.1 of it (the surface).
double
rmsToTorus(const pcl::PointCloud<pcl::PointNormal>& cloud)
{
  double sum = 0.0;
  std::size_t n = 0;
  for (const auto& p : cloud) {
    const double d = torusDistance(p);
    if (d < 0.1) {
      sum += d * d;
      ++n;
    }
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : NAN;
}

} // namespace

// The curvature chain: every tile with the default halo (the estimator's
// reach), run by GNU parallel; the merged cloud is the untiled one, bit for
// bit, in the input's order. A halo of 2 h is not enough (the test can fail)
// but still agrees closely overall.
TEST(CliTiles, CurvatureOfTheTilesIsTheWholeCloudsBitForBit)
{
  const auto dir = scratchDir("tiles", "curvature");
  const fs::path in = dir / "torus.pcd";
  ASSERT_EQ(runLocus("synth torus " + q(in) + " --points 12000 --noise 0.25h -q").code,
            0);
  auto r =
      runLocus("tile " + q(in) + " " + q(dir / "t") +
               " --size 0.9 --chain curvature -q --report " + q(dir / "tile.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  const Json m = jsonOf(dir / "t" / "manifest.json");
  ASSERT_TRUE(m.is_object());
  EXPECT_EQ(m["format"], "locus-tiles");
  EXPECT_EQ(m["input_points"], 12000);
  EXPECT_GT(m["tiles"].size(), 8u);
  std::size_t owned = 0;
  for (const auto& t : m["tiles"]) {
    owned += t["owned"].get<std::size_t>();
    EXPECT_TRUE(fs::exists(dir / "t" / t["file"].get<std::string>()));
  }
  EXPECT_EQ(owned, 12000u); // each point owned once
  EXPECT_NEAR(
      m["halo_h"].get<double>(), 1.5 * m["reach_hi"]["total"].get<double>(), 1e-9);
  runTiles(dir / "t",
           "curvature {} {.}.out.pcd --manifest " + q(dir / "t" / "manifest.json") +
               " --threads 1 -q");
  r = runLocus("merge " + q(dir / "t" / "manifest.json") + " " + q(dir / "merged.pcd") +
               " -q");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(runLocus("curvature " + q(in) + " " + q(dir / "whole.pcd") + " -q").code,
            0);
  r = runLocus("merge " + q(dir / "t" / "manifest.json") + " " +
               q(dir / "merged_ascii.pcd") + " --ascii -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(readOf(dir / "merged_ascii.pcd").data.cloud->size(), 12000u);
  const Read merged = readOf(dir / "merged.pcd"), whole = readOf(dir / "whole.pcd");
  ASSERT_EQ(merged.data.cloud->size(), 12000u);
  for (const char* f : {"k1", "k2", "d1_x", "confidence", "flags", "gt_k1"})
    EXPECT_EQ(merged.field(f), whole.field(f)) << f;
  for (std::size_t i = 0; i < 12000; ++i)
    ASSERT_EQ((*merged.data.cloud)[i].x, (*whole.data.cloud)[i].x) << i;
  std::vector<double> helper;
  EXPECT_FALSE(io::readField(merged.data.extra, "tile_index", helper)); // complete
  EXPECT_FALSE(io::readField(merged.data.extra, "tile_owned", helper));

  // A halo of 2 h: the points near the cells' faces miss part of their reach.
  const double h = m["stats"]["spacing"].get<double>();
  r = runLocus("tile " + q(in) + " " + q(dir / "t2") + " --size 0.9 --halo " +
               std::to_string(2 * h) + " -q");
  ASSERT_EQ(r.code, 0) << r.err;
  runTiles(dir / "t2",
           "curvature {} {.}.out.pcd --manifest " + q(dir / "t2" / "manifest.json") +
               " --threads 1 -q");
  ASSERT_EQ(runLocus("merge " + q(dir / "t2" / "manifest.json") + " " +
                     q(dir / "merged2.pcd") + " -q")
                .code,
            0);
  const Read near = readOf(dir / "merged2.pcd");
  const auto k1 = near.field("k1"), k2 = near.field("k2");
  const auto w1 = whole.field("k1"), w2 = whole.field("k2");
  std::size_t differ = 0;
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < k1.size(); ++i) {
    differ += k1[i] != w1[i];
    num += (k1[i] - w1[i]) * (k1[i] - w1[i]) + (k2[i] - w2[i]) * (k2[i] - w2[i]);
    den += w1[i] * w1[i] + w2[i] * w2[i];
  }
  EXPECT_GT(differ, 100u);
  std::printf("[ tiles    ] halo 2 h: %zu of %zu points differ, relRMS %.2e\n",
              differ,
              k1.size(),
              std::sqrt(num / den));
}

// The whole chain (outlier removal, denoising, re-estimation, field) on the
// tiles of a noisy torus with 5% outliers: the same points removed within
// 0.5%, and the denoised surface as close to the truth as the untiled run's
// (within 5%). A tile of outliers only is a result (an empty tile).
TEST(CliTiles, TheChainOnTilesMatchesTheWholeRun)
{
  const auto dir = scratchDir("tiles", "run");
  const fs::path in = dir / "torus.pcd";
  ASSERT_EQ(runLocus("synth torus " + q(in) +
                     " --points 12000 --noise 0.25h --outliers 0.05 -q")
                .code,
            0);
  auto r =
      runLocus("tile " + q(in) + " " + q(dir / "t") + " --size 1.0 --halo 0.45 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  runTiles(dir / "t",
           "run {} {.}.out --until field --no-pictures --manifest " +
               q(dir / "t" / "manifest.json") + " --threads 1 -q");
  for (const char* product : {"cleaned.pcd", "curvature.pcd"}) {
    r = runLocus("merge " + q(dir / "t" / "manifest.json") + " " +
                 q(dir / (std::string("merged_") + product)) + " --product " + product +
                 " -q");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("field index"), std::string::npos) << r.out;
  }
  ASSERT_EQ(runLocus("run " + q(in) + " " + q(dir / "whole") +
                     " --until field --no-pictures -q")
                .code,
            0);
  const Read tiled = readOf(dir / "merged_cleaned.pcd");
  const Read whole = readOf(dir / "whole" / "cleaned.pcd");
  const double kept_tiled = static_cast<double>(tiled.data.cloud->size());
  const double kept_whole = static_cast<double>(whole.data.cloud->size());
  EXPECT_NEAR(kept_tiled, kept_whole, 0.005 * kept_whole);
  const double d_tiled = rmsToTorus(*tiled.data.cloud);
  const double d_whole = rmsToTorus(*whole.data.cloud);
  std::printf("[ tiles    ] kept %g / %g; RMS distance to the torus %.3e tiled, %.3e "
              "whole\n",
              kept_tiled,
              kept_whole,
              d_tiled,
              d_whole);
  EXPECT_LT(d_tiled, 1.05 * d_whole);
  // In input order, each point once.
  const auto index = tiled.field("index");
  for (std::size_t i = 1; i < index.size(); ++i)
    ASSERT_LT(index[i - 1], index[i]);
  const Read curvature = readOf(dir / "merged_curvature.pcd");
  EXPECT_EQ(curvature.field("index"), index);
  // A damaged removed_indices.txt is named, and nothing is written.
  std::ofstream(dir / "t" / "tile_0001.out" / "removed_indices.txt", std::ios::app)
      << "12abc\n";
  r = runLocus("merge " + q(dir / "t" / "manifest.json") + " " + q(dir / "bad.pcd") +
               " --product cleaned.pcd -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a list of point indices"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "bad.pcd"));
}

// The manifest's contract and bad input: one line and a non-zero code.
TEST(CliTiles, BadInputAndMissingResults)
{
  const auto dir = scratchDir("tiles", "bad");
  const fs::path in = dir / "torus.pcd";
  ASSERT_EQ(runLocus("synth torus " + q(in) + " --points 3000 -q").code, 0);
  auto r = runLocus("tile " + q(in) + " " + q(dir / "t") + " --size 0 -q");
  EXPECT_EQ(r.code, 2) << r.err;
  r = runLocus("tile " + q(dir / "missing.pcd") + " " + q(dir / "t") + " --size 1 -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "t"));
  EXPECT_FALSE(fs::exists(dir / "t.partial"));
  r = runLocus("tile " + q(in) + " " + q(dir / "t") +
               " --size 1.5 --chain curvature -q");
  ASSERT_EQ(r.code, 0) << r.err;
  r = runLocus("tile " + q(in) + " " + q(dir / "t") + " --size 1.5 -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  r = runLocus("tile " + q(in) + " " + q(dir / "t") +
               " --size 2.5 --force -q --report " + q(dir / "tile.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(jsonOf(dir / "tile.json")["size"], 2.5);
  EXPECT_EQ(jsonOf(dir / "t" / "manifest.json")["size"], 2.5);
  // A tile of a tile is refused.
  r = runLocus("tile " + q(dir / "t" / "tile_0001.pcd") + " " + q(dir / "tt") +
               " --size 1 -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("tile_index"), std::string::npos) << r.err;
  // Merging before the jobs ran names the first missing result.
  r = runLocus("merge " + q(dir / "t" / "manifest.json") + " " + q(dir / "m.pcd") +
               " -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("tile_0001: no result"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "m.pcd"));
  // Not a manifest; a manifest with a damaged value.
  std::ofstream(dir / "not.json") << "{\"a\": 1}";
  r = runLocus("merge " + q(dir / "not.json") + " " + q(dir / "m.pcd") + " -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a locus tile manifest"), std::string::npos) << r.err;
  Json m = jsonOf(dir / "t" / "manifest.json");
  m["stats"]["spacing"] = -1.0;
  std::ofstream(dir / "bad.json") << m.dump();
  r = runLocus("curvature " + q(dir / "t" / "tile_0001.pcd") + " " + q(dir / "o.pcd") +
               " --manifest " + q(dir / "bad.json") + " -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("spacing"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "o.pcd"));
}

// A cloud that would need more memory than allowed fails before any work,
// and the message suggests locus tile.
TEST(CliTiles, TooLargeForTheMemorySuggestsTiles)
{
  const auto dir = scratchDir("tiles", "memory");
  const fs::path in = dir / "torus.pcd";
  ASSERT_EQ(runLocus("synth torus " + q(in) + " --points 3000 -q").code, 0);
  for (const char* command : {"curvature", "outliers", "denoise", "run"}) {
    const fs::path out =
        dir / (std::string(command) + (command[0] == 'r' ? "" : ".pcd"));
    const auto r = runLocus(std::string(command) + " " + q(in) + " " + q(out) +
                            " --memory-limit 0.001 -q");
    EXPECT_EQ(r.code, 1) << command;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("locus tile"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << command;
  }
  EXPECT_EQ(
      runLocus("curvature " + q(in) + " " + q(dir / "ok.pcd") + " --memory-limit 1 -q")
          .code,
      0);
}
