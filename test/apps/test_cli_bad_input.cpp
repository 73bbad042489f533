// The bad-input matrix of the locus tool (issue 27, docs/reliability.md):
// every subcommand that reads a file, on every kind of bad or awkward file,
// and every kind of bad output. Each run has a defined outcome: exit 0 with a
// complete, readable output, or exit 1 (2 for usage) with one line on stderr
// and no output file left (an existing one untouched); never a signal, a
// hang (each run has 120 s) or a message over several lines.
#include "cli_runner.h"

#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>

#include <gtest/gtest.h>

#include <pcl/PolygonMesh.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

/// The bad inputs, written once into `dir`: name -> whether a run on it may
/// succeed (a valid but degenerate cloud) or must fail.
struct Input
{
  std::string name;
  bool may_succeed;
};

void
writeXyz(const fs::path& path, const std::vector<std::array<double, 3>>& pts)
{
  std::ofstream out(path);
  out.precision(17);
  for (const auto& p : pts)
    out << p[0] << ' ' << p[1] << ' ' << p[2] << '\n';
}

std::vector<Input>
writeInputs(const fs::path& dir)
{
  std::ofstream(dir / "empty.pcd");
  fs::create_directories(dir / "folder.pcd");
  std::ofstream(dir / "wrong.e57") << "0 0 0\n";
  std::ofstream(dir / "lying.ply")
      << "ply\nformat ascii 1.0\nelement vertex 1000\n"
         "property float x\nproperty float y\nproperty float z\n"
         "end_header\n0 0 0\n1 0 0\n0 1 0\n";
  std::ofstream(dir / "garbage.obj") << "v 0 0 0\nv 1 x 0\nf 1 2 3\n";
  std::ofstream(dir / "nan.pcd")
      << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\n"
         "HEIGHT 1\nPOINTS 3\nDATA ascii\nnan nan nan\nnan 0 0\n0 nan 1\n";
  // A sphere written by the tool, then cut in the middle of its binary data.
  const auto synth = runLocus("synth sphere '" + (dir / "sphere.pcd").string() +
                              "' --points 3000 --quiet");
  EXPECT_EQ(synth.code, 0) << synth.err;
  const std::string whole = slurp((dir / "sphere.pcd").string());
  std::ofstream(dir / "truncated.pcd", std::ios::binary)
      << whole.substr(0, whole.size() * 2 / 3);
  std::vector<std::array<double, 3>> pts;
  writeXyz(dir / "one.xyz", {{0.0, 0.0, 0.0}});
  writeXyz(dir / "identical.xyz",
           std::vector<std::array<double, 3>>(200, {1.0, 2.0, 3.0}));
  for (int i = 0; i < 300; ++i)
    pts.push_back({0.01 * i, 0.02 * i, 0.0});
  writeXyz(dir / "collinear.xyz", pts);
  pts.clear();
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j)
      pts.push_back({0.05 * i + 0.013 * (j % 3), 0.05 * j, 0.0});
  writeXyz(dir / "coplanar.xyz", pts);
  pts.clear();
  for (int i = 0; i < 2000; ++i) { // a sphere of radius 1e-6
    const double z = 1 - 2 * (i + 0.5) / 2000, r = std::sqrt(1 - z * z),
                 a = 2.399963 * i;
    pts.push_back({1e-6 * r * std::cos(a), 1e-6 * r * std::sin(a), 1e-6 * z});
  }
  writeXyz(dir / "tiny.xyz", pts);
  return {{"missing.pcd", false},
          {"empty.pcd", false},
          {"folder.pcd", false},
          {"wrong.e57", false},
          {"lying.ply", false},
          {"garbage.obj", false},
          {"nan.pcd", false},
          {"truncated.pcd", false},
          {"one.xyz", true},
          {"identical.xyz", true},
          {"collinear.xyz", true},
          {"coplanar.xyz", true},
          {"tiny.xyz", true}};
}

/// A subcommand and the output it writes.
struct Command
{
  std::string name;
  std::string out; ///< output file name (a folder for run and tile; empty: none)
  std::string extra;
};

const std::vector<Command>&
commands()
{
  static const std::vector<Command> c{
      {"info", "", ""},
      {"normals", "out.pcd", ""},
      {"curvature", "out.pcd", ""},
      {"outliers", "out.pcd", ""},
      {"denoise", "out.pcd", ""},
      {"directions", "out.pcd", ""},
      {"lines", "out.vtk", ""},
      {"mesh", "out.ply", ""},
      {"run", "outdir", "--no-pictures"},
      {"render", "out.png", ""},
      {"tile", "tiles", "--size 0.5 --chain curvature"},
  };
  return c;
}

/// The output is complete: it reads back.
bool
readsBack(const fs::path& path)
{
  std::string err;
  const std::string ext = path.extension().string();
  if (ext == ".pcd") {
    locus::io::CloudData data;
    return locus::io::readCloud(path.string(), data, &err);
  }
  if (ext == ".vtk") {
    std::vector<locus::io::Polyline> lines;
    return locus::io::readPolylines(path.string(), lines, &err);
  }
  if (ext == ".ply") {
    pcl::PolygonMesh mesh;
    return locus::io::readMesh(path.string(), mesh, &err);
  }
  if (ext == ".png")
    return slurp(path.string()).rfind("\x89PNG", 0) == 0;
  if (fs::exists(path / "manifest.json")) // tile
    return fs::exists(path / "tiles.txt") && fs::exists(path / "tile_0001.pcd");
  return fs::exists(path / "report.json") && fs::exists(path / "curvature.pcd");
}

void
expectDefinedOutcome(const CliResult& r, bool may_succeed, const fs::path& out)
{
  ASSERT_GE(r.code, 0) << "killed by a signal";
  EXPECT_NE(r.code, 124) << "did not finish in 120 s";
  if (r.code == 0) {
    EXPECT_TRUE(may_succeed) << "accepted a bad file";
    if (!out.empty()) {
      EXPECT_TRUE(readsBack(out)) << out << " incomplete";
    }
    return;
  }
  EXPECT_TRUE(r.code == 1 || r.code == 2) << r.code << ": " << r.err;
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_EQ(r.err.rfind("locus: error:", 0), 0u) << r.err;
  if (!out.empty()) {
    EXPECT_FALSE(fs::exists(out)) << out << " left behind";
    EXPECT_FALSE(fs::exists(out.string() + ".partial"))
        << out << ".partial left behind";
  }
}

fs::path
scratch(const std::string& name)
{
  const fs::path p = fs::temp_directory_path() / ("locus_cli_bad_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

} // namespace

class CliBadInput : public ::testing::TestWithParam<Command>
{
};

TEST_P(CliBadInput, EveryBadFileHasADefinedOutcome)
{
  const Command& c = GetParam();
  const fs::path dir = scratch(c.name);
  for (const Input& in : writeInputs(dir)) {
    SCOPED_TRACE(c.name + " " + in.name);
    // info describes any file it can read (3 points, none finite).
    const bool may_succeed =
        in.may_succeed || (c.name == "info" && in.name == "nan.pcd");
    const fs::path out = c.out.empty() ? fs::path() : dir / c.out;
    const auto r = runCommand("timeout 120 '" + std::string(LOCUS_TOOL) + "' " +
                              c.name + " '" + (dir / in.name).string() + "'" +
                              (out.empty() ? "" : " '" + out.string() + "'") + " " +
                              c.extra + " --quiet");
    expectDefinedOutcome(r, may_succeed, out);
    fs::remove_all(out.empty() ? dir / "none" : out);
  }
}

TEST_P(CliBadInput, BadOutputsFailWithOneLineAndKeepWhatWasThere)
{
  const Command& c = GetParam();
  if (c.out.empty())
    return;
  const fs::path dir = scratch("out_" + c.name);
  const auto synth = runLocus("synth torus '" + (dir / "in.pcd").string() +
                              "' --points 3000 --noise 0.25 --quiet");
  ASSERT_EQ(synth.code, 0) << synth.err;
  const std::string in = (dir / "in.pcd").string();
  const fs::path ext = fs::path(c.out).extension();
  struct Target
  {
    std::string path;
    bool exists_after; ///< the path exists after the run (a device, a kept file)
  };
  std::ofstream(dir / ("kept" + ext.string())) << "keep me";
  // OUTDIR of run is any folder name, its parents made as needed: its bad
  // target is one that cannot be made.
  std::vector<Target> targets{{"/proc/locus_outdir/" + c.out, false}};
  if (c.name != "run" && c.name != "tile") {
    targets = {{(dir / "no_such_folder" / c.out).string(), false},
               {(dir / "out.e57").string(), false},
               {"/dev/full", true}};
  }
  for (const Target& t : targets) {
    SCOPED_TRACE(c.name + " -> " + t.path);
    const auto r =
        runCommand("timeout 120 '" + std::string(LOCUS_TOOL) + "' " + c.name + " '" +
                   in + "' '" + t.path + "' " + c.extra + " --quiet");
    ASSERT_GE(r.code, 0);
    EXPECT_TRUE(r.code == 1 || r.code == 2) << r.code << ": " << r.err;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
    EXPECT_EQ(fs::exists(t.path), t.exists_after);
  }
  // A failed run leaves an existing output as it was.
  const fs::path kept = dir / ("kept" + ext.string());
  const auto r = runLocus(c.name + " '" + (dir / "missing.pcd").string() + "' '" +
                          kept.string() + "' " + c.extra + " --quiet");
  EXPECT_EQ(r.code, c.name == "run" ? 2 : 1) << r.err; // run: OUTDIR is a file
  EXPECT_EQ(slurp(kept.string()), "keep me");
}

INSTANTIATE_TEST_SUITE_P(Subcommands,
                         CliBadInput,
                         ::testing::ValuesIn(commands()),
                         [](const auto& info) { return info.param.name; });

// ---- Cancellation ------------------------------------------------------------

namespace {

/// Starts `locus ARGS` in the background, waits until `ready` exists (or 1 s
/// when empty) plus `delay` seconds, sends `signal`, and returns the tool's
/// exit code and stderr, with the seconds it took to stop.
struct Stopped
{
  CliResult result;
  int code{-1};
  double seconds{0.0};
};

Stopped
stopWith(const std::string& args,
         const std::string& ready,
         double delay,
         const char* signal)
{
  const fs::path status = fs::temp_directory_path() / "locus_cli_cancel_status";
  const fs::path err = fs::temp_directory_path() / "locus_cli_cancel_stderr";
  // Job control on: a background job keeps SIGINT (else the shell ignores it).
  const std::string script =
      "set -m; '" + std::string(LOCUS_TOOL) + "' " + args + " 2>'" + err.string() +
      "' & pid=$!; " +
      (ready.empty() ? std::string("sleep 1; ")
                     : "for i in $(seq 1 300); do [ -e '" + ready +
                           "' ] && break; sleep 0.1; done; ") +
      "sleep " + std::to_string(delay) + "; t0=$(date +%s.%N); kill -" + signal +
      " $pid; wait $pid; rc=$?; t1=$(date +%s.%N); echo \"$rc $t0 $t1\" >&3";
  Stopped s;
  s.result =
      runCommand("bash -c '" + std::regex_replace(script, std::regex("'"), "'\\''") +
                 "' 3>'" + status.string() + "'");
  double t0 = 0, t1 = 0;
  std::istringstream(slurp(status.string())) >> s.code >> t0 >> t1;
  s.seconds = t1 - t0;
  s.result.err = slurp(err.string()); // the tool's own stderr, not the shell's
  return s;
}

} // namespace

// A cancelled command ends within this many seconds: the watcher's forced
// stop is at 10 s. Under AddressSanitizer a stage polls for cancellation
// several times less often and the exit runs the leak check, so the forced stop
// may be what ends it: the bound then only says it does not hang.
#if defined(__SANITIZE_ADDRESS__)
constexpr double kPromptStop = 30.0;
#else
constexpr double kPromptStop = 10.0;
#endif

TEST(CliCancel, ASignalStopsTheRunAndLeavesNoPartialOutput)
{
  const fs::path dir = scratch("cancel");
  const std::string in = (dir / "in.pcd").string();
  ASSERT_EQ(
      runLocus("synth torus '" + in + "' --points 60000 --noise 0.5 --quiet").code, 0);
  // locus run: SIGINT while the run folder is being written.
  const std::string outdir = (dir / "run").string();
  const Stopped run =
      stopWith("run '" + in + "' '" + outdir + "' --no-pictures --quiet",
               outdir + ".partial",
               0.5,
               "INT");
  EXPECT_EQ(run.code, 128 + 2) << run.result.err;
  EXPECT_EQ(run.result.err, "locus: error: cancelled (signal 2)\n");
  EXPECT_LT(run.seconds, kPromptStop);
  EXPECT_FALSE(fs::exists(outdir));
  EXPECT_FALSE(fs::exists(outdir + ".partial"));
  // A single-output stage: SIGTERM mid-stage, no output, no temporary file.
  const std::string out = (dir / "denoised.pcd").string();
  const Stopped denoise =
      stopWith("denoise '" + in + "' '" + out + "' --quiet", "", 0.5, "TERM");
  EXPECT_EQ(denoise.code, 128 + 15) << denoise.result.err;
  EXPECT_EQ(lineCount(denoise.result.err), 1) << denoise.result.err;
  EXPECT_LT(denoise.seconds, kPromptStop);
  std::size_t left = 0;
  for (const auto& e : fs::directory_iterator(dir))
    left += e.path().filename().string().rfind("in.pcd", 0) != 0; // in.pcd, in.pcd.json
  EXPECT_EQ(left, 0u) << "files left in " << dir;
}

TEST(CliBadNormals, InconsistentNormalsAreRefusedUnlessTheCheckIsOff)
{
  const fs::path dir = scratch("normals");
  std::ofstream out(dir / "flipped.xyz");
  for (int i = 0; i < 3000; ++i) { // a unit sphere, every third normal flipped
    const double z = 1 - 2 * (i + 0.5) / 3000, r = std::sqrt(1 - z * z),
                 a = 2.399963 * i;
    const double s = i % 3 == 0 ? -1.0 : 1.0;
    out << r * std::cos(a) << ' ' << r * std::sin(a) << ' ' << z << ' '
        << s * r * std::cos(a) << ' ' << s * r * std::sin(a) << ' ' << s * z << '\n';
  }
  out.close();
  const std::string in = (dir / "flipped.xyz").string();
  const std::string res = (dir / "k.pcd").string();
  const auto refused = runLocus("curvature '" + in + "' '" + res + "' --quiet");
  EXPECT_EQ(refused.code, 1);
  EXPECT_EQ(lineCount(refused.err), 1) << refused.err;
  EXPECT_NE(refused.err.find("not consistently oriented"), std::string::npos)
      << refused.err;
  EXPECT_FALSE(fs::exists(res));
  // `locus normals` orients them, after which the estimate is accepted; the
  // check can also be turned off (the result is then the user's to judge).
  const std::string oriented = (dir / "oriented.pcd").string();
  ASSERT_EQ(runLocus("normals '" + in + "' '" + oriented + "' --quiet").code, 0);
  EXPECT_EQ(runLocus("curvature '" + oriented + "' '" + res + "' --quiet").code, 0);
  EXPECT_EQ(
      runLocus("curvature '" + in + "' '" + res + "' --quiet --max-opposed-normals 1")
          .code,
      0);
  EXPECT_EQ(
      runLocus("curvature '" + in + "' '" + res + "' --quiet --max-opposed-normals 2")
          .code,
      2);
}
