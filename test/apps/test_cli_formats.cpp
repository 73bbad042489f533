// The tool on files from other tools: a MeshLab scan through `locus
// curvature`, survey coordinates far from the origin through every stage, LAS
// through `locus info`, and the shift options.
#include "../support/test_files.h"
#include "cli_runner.h"

#include <locus/io/cloud_io.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace fs = std::filesystem;
using Json = nlohmann::json;
using locus::io::CloudData;

namespace {

fs::path
scratch(const std::string& name)
{
  const fs::path p = fs::temp_directory_path() /
                     ("locus_cli_formats_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string
q(const fs::path& p)
{
  return "'" + p.string() + "'";
}

CloudData
read(const fs::path& p, locus::io::ShiftMode mode = locus::io::ShiftMode::Auto)
{
  CloudData d;
  std::string err;
  locus::io::ReadOptions o;
  o.shift_mode = mode;
  EXPECT_TRUE(locus::io::readCloud(p.string(), d, o, &err)) << err;
  return d;
}

std::vector<double>
field(const CloudData& d, const std::string& name)
{
  std::vector<double> v;
  EXPECT_TRUE(locus::io::readField(d.extra, name, v)) << name;
  return v;
}

Json
readJson(const fs::path& p)
{
  const Json j = Json::parse(slurp(p.string()), nullptr, false);
  return j.is_discarded() ? Json() : j;
}

/// Writes the positions (plus `offset`, in double) and normals of `d` as text.
void
writeXyz(const CloudData& d, const Eigen::Vector3d& offset, const fs::path& p)
{
  FILE* f = std::fopen(p.string().c_str(), "w");
  for (const auto& pt : d.cloud->points)
    std::fprintf(f,
                 "%.17g %.17g %.17g %.9g %.9g %.9g\n",
                 double(pt.x) + offset.x(),
                 double(pt.y) + offset.y(),
                 double(pt.z) + offset.z(),
                 pt.normal_x,
                 pt.normal_y,
                 pt.normal_z);
  std::fclose(f);
}

/// Largest |a - b| over the points where both are finite; infinity when one
/// is finite and the other not.
double
maxDiff(const std::vector<double>& a, const std::vector<double>& b)
{
  if (a.size() != b.size())
    return INFINITY;
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::isfinite(a[i]) != std::isfinite(b[i]))
      return INFINITY;
    if (std::isfinite(a[i]))
      worst = std::max(worst, std::abs(a[i] - b[i]));
  }
  return worst;
}

/// The `fraction` quantile of |a - b| over the points where both are finite.
double
quantileDiff(const std::vector<double>& a,
             const std::vector<double>& b,
             double fraction)
{
  std::vector<double> d;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i]))
      d.push_back(std::abs(a[i] - b[i]));
  if (d.empty())
    return INFINITY;
  std::sort(d.begin(), d.end());
  return d[static_cast<std::size_t>(fraction * double(d.size() - 1))];
}

/// Local positions of one axis (the cloud as read, shift not added).
std::vector<double>
axis(const CloudData& d, int k, double add = 0.0)
{
  std::vector<double> v;
  for (const auto& p : d.cloud->points)
    v.push_back(double(p.getVector3fMap()[k]) + d.shift[k] + add);
  return v;
}

std::vector<double>
normalAxis(const CloudData& d, int k)
{
  std::vector<double> v;
  for (const auto& p : d.cloud->points)
    v.push_back(p.getNormalVector3fMap()[k]);
  return v;
}

} // namespace

// A MeshLab/VCG scan (camera element, vertex flags and quality, faces) goes
// through `locus curvature`: the camera's k1 k2 are not taken for curvatures,
// VCG's flags are carried as input_flags beside LOCUS's own.
TEST(CliFormats, MeshLabPlyThroughCurvature)
{
  const fs::path dir = scratch("meshlab");
  const auto scan = locus_test::makeMeshLabScan(24, 1.0, Eigen::Vector3d::Zero());
  locus_test::writeBytes((dir / "scan.ply").string(),
                         locus_test::meshLabPly(scan, "binary_little_endian"));
  auto r = runLocus("info " + q(dir / "scan.ply"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("fields:    x y z flags quality"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("flags int32 0 .. 32"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("quality float32 0 .. 143.75"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("faces:     1058"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("shift:     none"), std::string::npos) << r.out;

  r = runLocus("curvature " + q(dir / "scan.ply") + " " + q(dir / "k.ply") + " -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const CloudData k = read(dir / "k.ply");
  ASSERT_EQ(k.cloud->size(), scan.xyz.size());
  EXPECT_TRUE(locus::io::hasLocusFlags(k.extra));
  const auto input_flags = field(k, "input_flags"), quality = field(k, "quality");
  const auto k1 = field(k, "k1"), k2 = field(k, "k2");
  std::vector<double> interior;
  for (std::size_t i = 0; i < scan.xyz.size(); ++i) {
    EXPECT_EQ(input_flags[i], scan.flags[i]);
    EXPECT_FLOAT_EQ(static_cast<float>(quality[i]), scan.quality[i]);
    if (std::isfinite(k1[i]) && std::abs(scan.xyz[i].x()) < 0.3 &&
        std::abs(scan.xyz[i].y()) < 0.3)
      interior.push_back(0.5 * (k1[i] + k2[i]));
  }
  ASSERT_GT(interior.size(), 100u);
  std::sort(interior.begin(), interior.end());
  EXPECT_NEAR(interior[interior.size() / 2], 1.0, 0.05) << "unit sphere: k = 1";

  // --keep-all marks outliers in LOCUS's flags; VCG's stay input_flags.
  r = runLocus("outliers " + q(dir / "scan.ply") + " " + q(dir / "o.pcd") +
               " --keep-all -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const CloudData o = read(dir / "o.pcd");
  EXPECT_TRUE(locus::io::hasLocusFlags(o.extra));
  EXPECT_EQ(maxDiff(field(o, "input_flags"), input_flags), 0.0);
}

// Each stage on a cloud at (6e6, 4e6, 100) gives what it gives at the origin
// within float noise: the shift (6e6, 4e6, 100) takes the far part away, up to
// the double spacing of the input at 6e6 (5e-10); PLY outputs hold the input
// coordinates.
struct Stage
{
  std::string command, input, args;
  std::vector<std::string> fields;
};

/// Runs `s` on the cloud at the origin and at (6e6, 4e6, 100) and compares.
void
expectFarEqualsOrigin(const Stage& s)
{
  const fs::path dir = scratch("far_" + s.command);
  const bool clean = s.input == "clean";
  auto r =
      runLocus("synth torus " + q(dir / "in.pcd") +
               (clean ? " --points 1200 --noise 0.2h --seed 4 -q"
                      : " --points 1500 --noise 0.2h --outliers 0.03 --seed 3 -q"));
  ASSERT_EQ(r.code, 0) << r.err;
  const Eigen::Vector3d far(6e6, 4e6, 100);
  const CloudData d = read(dir / "in.pcd");
  writeXyz(d, Eigen::Vector3d::Zero(), dir / "in_origin.xyz");
  writeXyz(d, far, dir / "in_far.xyz");
  std::map<std::string, CloudData> out;
  for (const std::string where : {"origin", "far"}) {
    const fs::path o = dir / (s.command + "_" + where + ".ply");
    const fs::path rep = dir / (s.command + "_" + where + ".json");
    r = runLocus(s.command + " " + q(dir / ("in_" + where + ".xyz")) + " " + q(o) +
                 " " + s.args + " -q --report " + q(rep));
    ASSERT_EQ(r.code, 0) << s.command << " " << where << ": " << r.err;
    EXPECT_EQ(readJson(rep)["shift"],
              where == "far" ? Json::array({6e6, 4e6, 100.0})
                             : Json::array({0.0, 0.0, 0.0}))
        << s.command;
    out[where] = read(o);
  }
  const CloudData &a = out["origin"], &c = out["far"];
  ASSERT_EQ(c.shift, far);
  // Positions: the far output, in the original frame, is the origin's moved.
  double pos = 0.0, normals = 0.0;
  for (int k = 0; k < 3; ++k) {
    pos = std::max(pos, maxDiff(axis(c, k, -far[k]), axis(a, k)));
    normals = std::max(normals, maxDiff(normalAxis(c, k), normalAxis(a, k)));
  }
  EXPECT_LT(pos, s.command == "denoise" ? 1e-3 : 1e-8) << s.command; // denoise: 2e-4
  EXPECT_LT(normals, s.command == "denoise" ? 1e-3 : 1e-8) << s.command;
  std::printf("[ measured ] %s far vs origin: positions %.3g, normals %.3g\n",
              s.command.c_str(),
              pos,
              normals);
  for (const auto& name : s.fields) {
    const auto fa = field(a, name), fc = field(c, name);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < fa.size(); ++i)
      differ += std::abs(fa[i] - fc[i]) > 1e-3 ? 1 : 0;
    std::printf("[ measured ] %s %s far vs origin: median %.3g, 99%% %.3g, max %.3g, "
                "%zu of %zu beyond 1e-3\n",
                s.command.c_str(),
                name.c_str(),
                quantileDiff(fc, fa, 0.5),
                quantileDiff(fc, fa, 0.99),
                maxDiff(fc, fa),
                differ,
                fa.size());
    EXPECT_LT(quantileDiff(fc, fa, 0.99), 1e-5) << s.command << " " << name;
    EXPECT_LE(differ, fa.size() / 200) << s.command << " " << name;
  }
}

TEST(CliFormats, FarFromOriginCurvature)
{
  expectFarEqualsOrigin({"curvature", "noisy", "", {"k1", "k2", "d1_x", "flags"}});
}

TEST(CliFormats, FarFromOriginOutliers)
{
  expectFarEqualsOrigin({"outliers", "noisy", "--keep-all", {"flags"}});
}

TEST(CliFormats, FarFromOriginDenoising)
{
  expectFarEqualsOrigin({"denoise", "clean", "--iterations 20 --outer 1", {}});
}

TEST(CliFormats, FarFromOriginDirections)
{
  expectFarEqualsOrigin(
      {"directions", "noisy", "", {"k1", "d1_x", "d2_y", "umbilic_region"}});
}

// --shift and --no-shift, the sidecar of a local .pcd and a second stage on it
// writing the original frame again.
TEST(CliFormats, ShiftOptionsAndThePcdSidecar)
{
  const fs::path dir = scratch("shift");
  auto r = runLocus("synth sphere " + q(dir / "s.pcd") + " --points 800 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  writeXyz(read(dir / "s.pcd"), Eigen::Vector3d(512345, 5412345, 260), dir / "far.xyz");
  r = runLocus("curvature " + q(dir / "far.xyz") + " " + q(dir / "k.pcd"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("global shift 512300 5412300 300"), std::string::npos) << r.err;
  const Json side = readJson(dir / "k.pcd.json");
  EXPECT_EQ(side["global_shift"], Json::array({512300.0, 5412300.0, 300.0}));
  r = runLocus("info " + q(dir / "k.pcd") + " --report " + q(dir / "i.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("shift:     512300 5412300 300"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bounds:    [512344"), std::string::npos) << r.out;
  EXPECT_EQ(readJson(dir / "i.json")["shift"],
            Json::array({512300.0, 5412300.0, 300.0}));
  r = runLocus("directions " + q(dir / "k.pcd") + " " + q(dir / "d.xyz") + " -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const CloudData d = read(dir / "d.xyz", locus::io::ShiftMode::None);
  EXPECT_NEAR(d.cloud->points[0].x, 512345.f, 2.f) << "written in the original frame";

  r = runLocus("normals " + q(dir / "far.xyz") + " " + q(dir / "n.ply") +
               " --shift 512345 5412345 260 -q --report " + q(dir / "n.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(readJson(dir / "n.json")["shift"],
            Json::array({512345.0, 5412345.0, 260.0}));
  r = runLocus("curvature " + q(dir / "far.xyz") + " " + q(dir / "ns.pcd") +
               " --no-shift -q --report " + q(dir / "ns.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(readJson(dir / "ns.json")["shift"], Json::array({0.0, 0.0, 0.0}));
  EXPECT_FALSE(fs::exists(dir / "ns.pcd.json"));
  for (const std::string bad :
       {"--shift 1 2", "--shift 1 2 3 --no-shift", "--shift a b c"}) {
    r = runLocus("info " + q(dir / "far.xyz") + " " + bad);
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_EQ(lineCount(r.err), 1) << bad << ": " << r.err;
  }
  r = runLocus("synth plane " + q(dir / "p.pcd") + " --shift 1 2 3");
  EXPECT_EQ(r.code, 2) << "synth reads no cloud: no --shift";
}

// LAS in `locus info`: the shift, every extra field; bad files one line, exit 1.
TEST(CliFormats, LasInInfoAndBadFiles)
{
  const fs::path dir = scratch("las");
  locus_test::writeBytes((dir / "t.las").string(),
                         locus_test::makeLas(locus_test::makeLasPoints(100), 4, 7));
  auto r = runLocus("info " + q(dir / "t.las") + " --report " + q(dir / "i.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  for (const std::string line : {"format:    las",
                                 "points:    100",
                                 "shift:     512300 5412300 200",
                                 "extra:     intensity uint16 100 .. 793",
                                 "return_number uint8 1 .. 3",
                                 "number_of_returns uint8 1 .. 3",
                                 "classification uint8 2 .. 6",
                                 "gps_time float64 345678.5 .. 345678.599",
                                 "red uint16 0 .. 25344",
                                 "blue uint16 65535 .. 65535",
                                 "bounds:    [512345.678 5412345.125"})
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  const Json j = readJson(dir / "i.json");
  ASSERT_TRUE(j["extra_fields"].is_array());
  EXPECT_EQ(j["extra_fields"].size(), 8u);
  EXPECT_EQ(j["extra_fields"][4]["name"], "gps_time");

  locus_test::writeBytes((dir / "lying.las").string(),
                         locus_test::makeLas(locus_test::makeLasPoints(10), 2, 3, 11));
  locus_test::writeBytes((dir / "c.laz").string(), "LASF");
  const auto scan = locus_test::makeMeshLabScan(5, 1.0, Eigen::Vector3d::Zero());
  const std::string ply = locus_test::meshLabPly(scan, "binary_big_endian");
  locus_test::writeBytes((dir / "short.ply").string(), ply.substr(0, ply.size() - 1));
  for (const auto& [file, message] : std::vector<std::pair<std::string, std::string>>{
           {"lying.las", "the file holds 10"},
           {"c.laz", "compressed LAS is not supported; decompress with laszip"},
           {"short.ply", "truncated"}}) {
    r = runLocus("curvature " + q(dir / file) + " " + q(dir / "out.pcd"));
    EXPECT_EQ(r.code, 1) << file;
    EXPECT_EQ(lineCount(r.err), 1) << file << ": " << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out.pcd"));
  }
}
