// The locus tool as users run it: exit codes, messages, reports.
#include "cli_runner.h"

#include <locus/io/cloud_io.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <regex>
#include <set>

namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {
const std::string kData = std::string(LOCUS_SOURCE_DIR) + "/data/";

/// A --report file (null when missing or not JSON).
Json
readJson(const std::string& path)
{
  const Json j = Json::parse(slurp(path), nullptr, false);
  return j.is_discarded() ? Json() : j;
}

/// The cloud of an output file (empty when it cannot be read).
locus::io::CloudData
readOutput(const std::string& path)
{
  locus::io::CloudData data;
  std::string err;
  EXPECT_TRUE(locus::io::readCloud(path, data, &err)) << err;
  return data;
}

/// One field of every point of a cloud read by readOutput.
std::vector<double>
field(const locus::io::CloudData& data, const std::string& name)
{
  std::vector<double> v;
  EXPECT_TRUE(locus::io::readField(data.extra, name, v)) << name;
  return v;
}

/// True when a PCD file is written as ASCII.
bool
asciiPcd(const std::string& path)
{
  return slurp(path).find("\nDATA ascii\n") != std::string::npos;
}

fs::path
scratch(const std::string& name)
{
  const fs::path p = fs::temp_directory_path() / ("locus_cli_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}
} // namespace

TEST(Cli, HelpAndVersion)
{
  auto r = runLocus("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("info"), std::string::npos);
  r = runLocus("info --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--threads"), std::string::npos);
  EXPECT_NE(r.out.find("--report"), std::string::npos);
  r = runLocus("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_FALSE(r.out.empty());
}

// The flags each subcommand's --help lists are the ones the tests here run and
// check (add a flag to the tool: add a test of it, then list it here).
TEST(Cli, HelpListsTheTestedFlags)
{
  const std::string common =
      " --help --threads --report --quiet --verbose --shift --no-shift --memory-limit";
  const std::map<std::string, std::string> tested = {
      {"info", common},
      {"synth",
       " --help --threads --report --quiet --verbose" // reads no cloud: no shift
       " --points --noise --outliers --blobs --blob-size --holes --hole-radius"
       " --density-variation --seed --pca-k --exact-normals --param --ascii"},
      {"eval", common + " --removed-indices"},
      {"normals", common + " --k --radius --mode --viewpoint --ascii"},
      {"curvature",
       common + " --corrected-normals --passes --candidates --region --boundary-radius"
                " --scale --scale-min --scale-max --max-pairs --tolerance --spacing"
                " --max-opposed-normals"
                " --two-row --first-order --first-order-threshold --ascii"
                " --umbilic-rule --umbilic-confidence"
                " --flat-confidence --umbilic-floor --umbilic-max --umbilic-ratio"
                " --flat-curvature --manifest"},
      {"outliers",
       common + " --removed-indices --keep-all --vote-fraction --iterations --spacing"
                " --no-components --ascii --manifest"},
      {"denoise",
       common + " --remove-outliers --iterations --outer --epsilon --tangent-bound"
                " --spacing --noise-scale --motion --along-normal --no-transport"
                " --no-crease --ascii --manifest"},
      {"directions",
       common + " --smooth --anisotropy-clamp --iterations --region-normal-angle"
                " --ascii --manifest"},
      {"tile", common + " --size --halo --chain --force"},
      {"merge", " --help --threads --report --quiet --verbose --product --ascii"}};
  const std::regex flag("^  (?:-[A-Za-z],)?(--[A-Za-z0-9-]+)");
  for (const auto& [command, flags] : tested) {
    const auto r = runLocus(command + " --help");
    ASSERT_EQ(r.code, 0) << command;
    std::set<std::string> listed, expected;
    std::istringstream lines(r.out);
    for (std::string line; std::getline(lines, line);) {
      std::smatch m;
      if (std::regex_search(line, m, flag))
        listed.insert(m[1]);
    }
    std::istringstream words(flags);
    for (std::string w; words >> w;)
      expected.insert(w);
    EXPECT_EQ(listed, expected) << command << " --help:\n" << r.out;
  }
}

TEST(Cli, UsageErrorsExitTwoWithOneLine)
{
  for (const std::string args :
       {"", "frobnicate", "info", "info a b c", "info --threads -3 x.pcd"}) {
    const auto r = runLocus(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(lineCount(r.err), 1) << args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("locus: error:", 0), 0u) << r.err;
  }
}

TEST(Cli, InfoOnEveryBundledFile)
{
  struct Expect
  {
    std::string file, points, normals;
  };
  for (const auto& e :
       std::vector<Expect>{{"kitten.xyz", "5210", "yes"},
                           {"fandisk.off", "6475", "no"},
                           {"cow.off", "2904", "no"},
                           {"sphere_20k.xyz", "21000", "no"},
                           {"stanford-bunny.obj", "35947", "no"},
                           {"table_scene_lms400.pcd", "460400", "no"}}) {
    const auto r = runLocus("info '" + kData + e.file + "'");
    EXPECT_EQ(r.code, 0) << e.file << r.err;
    EXPECT_NE(r.out.find("points:    " + e.points), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("normals:   " + e.normals), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("spacing h:"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("bounds:"), std::string::npos) << r.out;
  }
  const auto r = runLocus("info '" + kData + "table_scene_lms400.pcd'");
  EXPECT_NE(r.out.find("intensity"), std::string::npos) << r.out;
}

TEST(Cli, InfoReport)
{
  const auto dir = scratch("report");
  const std::string report = (dir / "r.json").string();
  const auto r = runLocus("info '" + kData + "kitten.xyz' --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string json = slurp(report);
  EXPECT_NE(json.find("\"points\": 5210"), std::string::npos) << json;
  EXPECT_NE(json.find("\"has_normals\": true"), std::string::npos) << json;
  EXPECT_NE(json.find("\"spacing\""), std::string::npos) << json;
  const auto bad =
      runLocus("info '" + kData + "kitten.xyz' --report /nonexistent/dir/r.json");
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(lineCount(bad.err), 1) << bad.err;
}

TEST(Cli, CommonOptions)
{
  const auto dir = scratch("common");
  const std::string gt = (dir / "torus.pcd").string();
  // Progress on stderr unless --quiet (one line per stage when not a
  // terminal).
  auto r = runLocus("synth torus '" + gt + "' --points 2000 --noise 0.25h");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("synth: done in"), std::string::npos) << r.err;
  const std::string one = (dir / "one.pcd").string();
  const std::string two = (dir / "two.pcd").string();
  r = runLocus("curvature '" + gt + "' '" + one + "' --threads 1");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("curvature: done in"), std::string::npos) << r.err;
  r = runLocus("curvature '" + gt + "' '" + two + "' --threads 2 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_FALSE(r.out.empty());
  r = runLocus("synth torus '" + gt + "' --points 2000 --noise 0.25h -q");
  EXPECT_TRUE(r.err.empty()) << r.err;
  // The thread count changes no result.
  ASSERT_TRUE(fs::exists(one) && fs::exists(two));
  EXPECT_EQ(slurp(one), slurp(two));
  // --verbose lets the library's own messages through (here the reader's,
  // besides the one-line error).
  std::ofstream(dir / "short.pcd")
      << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 "
         "4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\nHEIGHT "
         "1\nPOINTS 5\nDATA ascii\n0 0 0\n1 0 0\n";
  const std::string bad = "info '" + (dir / "short.pcd").string() + "'";
  r = runLocus(bad);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_EQ(r.err.find("[locus::io]"), std::string::npos) << r.err;
  r = runLocus(bad + " --verbose");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("[locus::io]"), std::string::npos) << r.err;
  EXPECT_GT(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("locus: error:"), std::string::npos) << r.err;
}

TEST(Cli, BadInputsExitOneWithOneLine)
{
  const auto dir = scratch("bad");
  std::ofstream(dir / "nan.xyz") << "0 0 0\n1 nan 0\n";
  std::ofstream(dir / "empty.pcd");
  std::ofstream(dir / "x.e57") << "0 0 0\n";
  std::ofstream(dir / "garbage.ply") << "hello\n";
  struct Case
  {
    std::string file, expect;
  };
  for (const auto& c :
       std::vector<Case>{{(dir / "nan.xyz").string(), "nan.xyz:2"},
                         {(dir / "empty.pcd").string(), "empty file"},
                         {(dir / "x.e57").string(), "unknown input extension"},
                         {(dir / "garbage.ply").string(), "not a PLY file"},
                         {(dir / "missing.pcd").string(), "no such file"}}) {
    const auto r = runLocus("info '" + c.file + "'");
    EXPECT_EQ(r.code, 1) << c.file;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("locus: error:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
  }
}

TEST(Cli, SynthThenEval)
{
  const auto dir = scratch("synth");
  const std::string gt = (dir / "torus.pcd").string();
  const std::string synthReport = (dir / "s.json").string();
  auto r = runLocus("synth torus '" + gt +
                    "' --points 2000 --noise 0.25h --outliers 0.05 -q --report '" +
                    synthReport + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("2100 points (100 outliers)"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(gt + ".json"));
  const Json s = readJson(synthReport);
  ASSERT_TRUE(s.is_object()) << slurp(synthReport);
  EXPECT_EQ(s["command"], "synth");
  EXPECT_EQ(s["points"], 2100);
  EXPECT_EQ(s["outliers"], 100);
  EXPECT_NEAR(s["noise_sigma"].get<double>(), 0.25 * s["spacing"].get<double>(), 1e-12);
  EXPECT_EQ(readJson(gt + ".json")["options"]["outlier_fraction"], 0.05);
  // The input scored against itself: no curvature fields, positions unchanged.
  const std::string evalReport = (dir / "e.json").string();
  r = runLocus("eval '" + gt + "' '" + gt + "' --report '" + evalReport + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("0.0% reduction"), std::string::npos) << r.out;
  const Json e = readJson(evalReport);
  ASSERT_TRUE(e.is_object()) << slurp(evalReport);
  EXPECT_EQ(e["command"], "eval");
  EXPECT_EQ(e["shape"], "torus");
  EXPECT_EQ(e["estimate_points"], 2100);
  EXPECT_EQ(e["positions"]["reduction"], 0.0);
  EXPECT_GT(e["positions"]["rms_before"].get<double>(), 0.0);
  EXPECT_FALSE(e.contains("curvature"));
  // Removing every point listed as an outlier... here: the first ten points.
  std::ofstream(dir / "removed.txt") << "0\n1\n2\n3\n4\n5\n6\n7\n8\n9\n";
  r = runLocus("eval '" + gt + "' '" + gt + "' --removed-indices '" +
               (dir / "removed.txt").string() + "'");
  EXPECT_EQ(r.code, 1); // the estimate still has every point: sizes disagree
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  // Bad shape, bad parameter (exit 1); a bad noise value is a usage error (2).
  for (const std::string args : {"synth blob x.pcd",
                                 "synth torus x.pcd --param R=0.1",
                                 "synth torus x.pcd --noise 3parsecs",
                                 "synth torus x.pcd --param Q=1"}) {
    r = runLocus(args + " -q");
    EXPECT_EQ(r.code, args.find("--noise") != std::string::npos ? 2 : 1) << args;
    EXPECT_EQ(lineCount(r.err), 1) << args << r.err;
  }
  r = runLocus("eval '" + gt + "' /nonexistent.pcd");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("sidecar"), std::string::npos) << r.err;
}

// A triangle mesh as a test shape: `synth mesh:FILE` samples it by area with
// its faces' normals and a near-edge band of 2 h; `eval` scores a denoised
// copy against the exact distance to the triangles.
TEST(Cli, SynthFromAMeshThenEval)
{
  const auto dir = scratch("synth_mesh");
  const std::string gt = (dir / "fandisk.pcd").string();
  const std::string fandisk = std::string(LOCUS_SOURCE_DIR) + "/data/fandisk.off";
  auto r = runLocus("synth 'mesh:" + fandisk + "' '" + gt +
                    "' --points 4000 --noise 0.5h --density-variation 3 -q --report '" +
                    (dir / "s.json").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json s = readJson((dir / "s.json").string());
  EXPECT_EQ(s["shape"], "mesh");
  EXPECT_NEAR(
      s["parameters"]["band"].get<double>(), 2.0 * s["spacing"].get<double>(), 1e-12);
  EXPECT_EQ(readJson(gt + ".json")["source"], fs::absolute(fandisk).string());
  const std::string smooth = (dir / "smooth.pcd").string();
  r = runLocus("denoise '" + gt + "' '" + smooth + "' -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string report = (dir / "e.json").string();
  r = runLocus("eval '" + smooth + "' '" + gt + "' -q --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json e = readJson(report);
  EXPECT_EQ(e["shape"], "mesh");
  EXPECT_LT(e["positions"]["rms_after"].get<double>(),
            0.7 * e["positions"]["rms_before"].get<double>());
  ASSERT_TRUE(e.contains("near_edge")) << e.dump();
  EXPECT_LT(e["near_edge"]["rms_after"].get<double>(),
            e["near_edge"]["rms_before"].get<double>());
  for (const std::string& args : std::vector<std::string>{
           "synth mesh:/nonexistent.off x.pcd",
           "synth 'mesh:" + std::string(LOCUS_SOURCE_DIR) + "/data/kitten.xyz' x.pcd",
           "synth 'mesh:" + fandisk + "' x.pcd --param R=1",
           "synth 'mesh:" + fandisk + "' x.pcd --param crease_angle=0"}) {
    r = runLocus(args + " -q");
    EXPECT_EQ(r.code, args.find("--param") != std::string::npos ? 2 : 1) << args;
    EXPECT_EQ(lineCount(r.err), 1) << args << r.err;
  }
}

TEST(Cli, SynthOptions)
{
  const auto dir = scratch("synth_options");
  auto synth = [&](const std::string& name, const std::string& args) {
    const std::string file = (dir / name).string();
    const auto r = runLocus("synth sphere '" + file + "' --points 1000 " + args +
                            " -q --report '" + file + ".report'");
    EXPECT_EQ(r.code, 0) << args << ": " << r.err;
    EXPECT_NE(r.out.find(" points ("), std::string::npos) << r.out;
    return file;
  };
  auto report = [](const std::string& file) { return readJson(file + ".report"); };
  auto sidecar = [](const std::string& file) {
    return readJson(file + ".json")["options"];
  };
  auto largest =
      [](const locus::io::CloudData& a, const locus::io::CloudData& b, bool normals) {
        double m = 0;
        EXPECT_EQ(a.cloud->size(), b.cloud->size());
        for (std::size_t i = 0; i < std::min(a.cloud->size(), b.cloud->size()); ++i)
          m = std::max<double>(m,
                               normals ? ((*a.cloud)[i].getNormalVector3fMap() -
                                          (*b.cloud)[i].getNormalVector3fMap())
                                             .norm()
                                       : ((*a.cloud)[i].getVector3fMap() -
                                          (*b.cloud)[i].getVector3fMap())
                                             .norm());
        return m;
      };

  // --points, absolute noise, --seed, --pca-k, --param, --ascii.
  const std::string a =
      synth("a.pcd", "--noise 0.002abs --seed 8 --pca-k 8 --param r=2 --ascii");
  Json ra = report(a);
  EXPECT_EQ(ra["points"], 1000);
  EXPECT_EQ(ra["outliers"], 0);
  EXPECT_EQ(ra["noise_sigma"], 0.002);
  EXPECT_EQ(ra["seed"], 8);
  EXPECT_EQ(ra["parameters"]["r"], 2.0);
  EXPECT_NEAR(
      ra["diagonal"].get<double>(), 4 * std::sqrt(3.0), 1e-9); // r = 1: 2 sqrt(3)
  EXPECT_EQ(sidecar(a)["pca_k"], 8);
  EXPECT_EQ(sidecar(a)["seed"], 8);
  EXPECT_EQ(sidecar(a)["noise_unit"], "absolute");
  EXPECT_EQ(sidecar(a)["normals"], "pca");
  EXPECT_TRUE(asciiPcd(a));
  // The same seed: the same points; another --pca-k: other normals.
  const std::string b = synth("b.pcd", "--noise 0.002abs --seed 8 --param r=2");
  EXPECT_EQ(sidecar(b)["pca_k"], 16);
  EXPECT_FALSE(asciiPcd(b));
  const auto ca = readOutput(a), cb = readOutput(b);
  EXPECT_LT(largest(ca, cb, false), 1e-6);
  EXPECT_GT(largest(ca, cb, true), 1e-3);
  // Another seed: other points.
  const std::string c = synth("c.pcd", "--noise 0.002abs --param r=2");
  EXPECT_EQ(report(c)["seed"], 7);
  const auto cc = readOutput(c);
  EXPECT_GT(largest(cb, cc, false), 1e-2);
  // --exact-normals: the written normals are the true ones (the PCA ones are
  // not).
  const std::string e = synth("e.pcd", "--noise 0.002abs --param r=2 --exact-normals");
  EXPECT_EQ(sidecar(e)["normals"], "exact");
  auto trueNormalError = [](const locus::io::CloudData& d) {
    const auto nx = field(d, "gt_normal_x"), ny = field(d, "gt_normal_y"),
               nz = field(d, "gt_normal_z");
    double m = 0;
    for (std::size_t i = 0; i < std::min(nx.size(), d.cloud->size()); ++i)
      m = std::max<double>(m,
                           ((*d.cloud)[i].getNormalVector3fMap().cast<double>() -
                            Eigen::Vector3d(nx[i], ny[i], nz[i]))
                               .norm());
    return m;
  };
  EXPECT_LT(trueNormalError(readOutput(e)), 1e-6);
  EXPECT_GT(trueNormalError(cc), 1e-3);

  // Noise in diagonals and in spacings.
  const Json rd = report(synth("d.pcd", "--noise 0.01diag"));
  EXPECT_NEAR(
      rd["noise_sigma"].get<double>(), 0.01 * rd["diagonal"].get<double>(), 1e-12);
  const Json rh = report(synth("h.pcd", "--noise 0.5"));
  EXPECT_NEAR(
      rh["noise_sigma"].get<double>(), 0.5 * rh["spacing"].get<double>(), 1e-12);

  // Holes: the widest gap between the samples of the unit sphere (the
  // farthest a probe on it is from them) grows to about the hole radius.
  auto gap = [](const std::string& file) {
    const auto d = readOutput(file);
    double widest = 0;
    const int probes = 2000;
    for (int k = 0; k < probes; ++k) { // a Fibonacci grid on the sphere
      const double z = 1 - (2 * k + 1.0) / probes, r = std::sqrt(1 - z * z);
      const double phi = 2.399963229728653 * k;
      const Eigen::Vector3f q(r * std::cos(phi), r * std::sin(phi), z);
      double nearest = 1e9;
      for (const auto& p : d.cloud->points)
        nearest = std::min<double>(nearest, (p.getVector3fMap() - q).norm());
      widest = std::max(widest, nearest);
    }
    return widest;
  };
  // Measured: 0.19 without holes (also with --hole-radius alone), 0.19 with
  // two holes of the default radius (0.05 diagonals: 0.17), 0.36 with two of
  // 0.1 diagonals (0.35).
  const std::string none = synth("none.pcd", "--hole-radius 0.1");
  const std::string small = synth("small.pcd", "--holes 2");
  const std::string large = synth("large.pcd", "--holes 2 --hole-radius 0.1");
  EXPECT_EQ(sidecar(small)["holes"], 2);
  EXPECT_EQ(sidecar(small)["hole_radius"], 0.05);
  EXPECT_EQ(sidecar(large)["hole_radius"], 0.1);
  EXPECT_LT(gap(none), 0.25);
  EXPECT_LT(gap(small), 0.25);
  EXPECT_GT(gap(large), 0.3);
  EXPECT_LT(gap(large), 0.45);

  // Density growing along x: more points on the x > 0 half.
  const std::string v = synth("v.pcd", "--density-variation 3");
  EXPECT_EQ(sidecar(v)["density_variation"], 3.0);
  const auto cv = readOutput(v);
  const auto right = std::count_if(
      cv.cloud->begin(), cv.cloud->end(), [](const auto& p) { return p.x > 0; });
  // Measured 639 of 1000; the expected share is (1 + 3 * 3/4) / (2 + 3) = 0.65
  // (a sphere's area is uniform in x), 0.5 when uniform.
  EXPECT_GT(right, 600);
  EXPECT_LT(right, 700);

  // Blobs: --blobs of --points outliers in tight clusters (0.5 h) of
  // --blob-size: each outlier has about blob-size - 1 outliers near it.
  auto neighbours = [&](const std::string& file) {
    const auto d = readOutput(file);
    const auto outlier = field(d, "gt_outlier");
    const double h = report(file)["spacing"].get<double>();
    std::vector<Eigen::Vector3f> o;
    for (std::size_t i = 0; i < std::min(outlier.size(), d.cloud->size()); ++i)
      if (outlier[i] != 0)
        o.push_back((*d.cloud)[i].getVector3fMap());
    EXPECT_EQ(o.size(), 100u);
    double n = 0;
    for (const auto& p : o)
      for (const auto& q : o)
        n += &p != &q && (p - q).norm() < 5 * h ? 1 : 0;
    return n / std::max<std::size_t>(o.size(), 1);
  };
  const std::string b10 = synth("b10.pcd", "--blobs 0.1 --blob-size 10");
  EXPECT_EQ(report(b10)["outliers"], 100);
  EXPECT_EQ(sidecar(b10)["blob_fraction"], 0.1);
  EXPECT_EQ(sidecar(b10)["blob_size"], 10);
  // Measured: 10.8 (two blobs touch) and 24 (the default 25).
  const double n10 = neighbours(b10);
  EXPECT_GT(n10, 8.0);
  EXPECT_LT(n10, 14.0);
  EXPECT_GT(neighbours(synth("b25.pcd", "--blobs 0.1")), 20.0);
}

TEST(Cli, CurvatureThenEval)
{
  const auto dir = scratch("curvature");
  const std::string gt = (dir / "sphere.pcd").string();
  auto r = runLocus("synth sphere '" + gt + "' --points 3000 --exact-normals -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string est = (dir / "est.pcd").string();
  const std::string report = (dir / "c.json").string();
  r = runLocus("curvature '" + gt + "' '" + est + "' --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("3000 points, 3000 estimated"), std::string::npos) << r.out;
  // The report with no option given: the estimator's documented defaults
  // (robust_curvature_options.h).
  const Json c = readJson(report);
  ASSERT_TRUE(c.is_object()) << slurp(report);
  EXPECT_EQ(c["success"], true);
  EXPECT_EQ(c["cancelled"], false);
  EXPECT_GT(c["seconds"].get<double>(), 0.0);
  EXPECT_GT(c["points_per_second"].get<double>(), 0.0);
  EXPECT_EQ(c["points"], 3000);
  EXPECT_EQ(c["estimated"], 3000);
  EXPECT_EQ(c["passes"], 2);
  EXPECT_EQ(c["candidates"], 24);
  EXPECT_GT(c["spacing"].get<double>(), 0.0);
  const Json& o = c["options"];
  EXPECT_EQ(o["region_factor"], 3.0);
  EXPECT_EQ(o["passes"], 2);
  EXPECT_EQ(o["candidates"], 24);
  EXPECT_EQ(o["boundary_radius"], 6.0);
  EXPECT_EQ(o["max_pairs"], 300);
  EXPECT_EQ(o["tolerance"], 0.01);
  EXPECT_EQ(o["sample_equation"], "three-row");
  EXPECT_EQ(o["select_scale"], false);
  EXPECT_EQ(o["scale_max_factor"], 6.0);
  EXPECT_EQ(o["scale_threshold"], 100.0);
  EXPECT_EQ(o["spacing"], 0.0);
  EXPECT_EQ(o["output_corrected_normals"], false);
  // Every contract field is there, and the ground-truth fields came along;
  // without --corrected-normals the input's normals are written unchanged.
  r = runLocus("info '" + est + "'");
  for (const std::string f :
       {"k1 k2 d1_x d1_y d1_z d2_x d2_y d2_z confidence flags", "gt_k1", "index"})
    EXPECT_NE(r.out.find(f), std::string::npos) << f << r.out;
  EXPECT_FALSE(asciiPcd(est));
  {
    const auto in = readOutput(gt), out = readOutput(est);
    ASSERT_EQ(out.cloud->size(), in.cloud->size());
    for (std::size_t i = 0; i < in.cloud->size(); ++i)
      ASSERT_EQ((*out.cloud)[i].getNormalVector3fMap(),
                (*in.cloud)[i].getNormalVector3fMap())
          << i;
  }
  r = runLocus("eval '" + est + "' '" + gt + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto pos = r.out.find("curvature relRMS | ");
  ASSERT_NE(pos, std::string::npos) << r.out;
  EXPECT_LT(std::stod(r.out.substr(pos + 19)), 0.01) << r.out;

  // A cloud without normals gets oriented PCA normals first (said on stderr).
  r = runLocus("curvature '" + kData + "cow.off' '" + (dir / "cow.ply").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("has no normals"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("2904 points"), std::string::npos) << r.out;
  // Bad output extension, bad option values.
  r = runLocus("curvature '" + gt + "' '" + (dir / "x.las").string() + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  r = runLocus("curvature '" + gt + "' '" + est + "' --passes 0");
  EXPECT_EQ(r.code, 2);
  r = runLocus("curvature '" + gt + "' '" + est + "' --tolerance -1");
  EXPECT_EQ(r.code, 2);
  // The levers: the paper's literal settings and the per-point scale, in the
  // report and as accurate on this clean sphere.
  r = runLocus("curvature '" + gt + "' '" + est +
               "' --passes 1 --max-pairs 0 --tolerance 1e-6 --scale select "
               "--scale-max 5 -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json levers = readJson(report);
  ASSERT_TRUE(levers.is_object()) << slurp(report);
  EXPECT_EQ(levers["options"]["select_scale"], true);
  EXPECT_EQ(levers["options"]["scale_max_factor"], 5.0);
  EXPECT_EQ(levers["options"]["max_pairs"], 0);
  EXPECT_EQ(levers["options"]["tolerance"], 1e-6);
  EXPECT_EQ(levers["options"]["passes"], 1);
  EXPECT_EQ(levers["passes"], 1);
  r = runLocus("eval '" + est + "' '" + gt + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(std::stod(r.out.substr(r.out.find("curvature relRMS | ") + 19)), 0.01)
      << r.out;
  // An unknown scale rule or an inverted range is a usage error.
  EXPECT_EQ(runLocus("curvature '" + gt + "' '" + est + "' --scale bogus").code, 2);
  EXPECT_EQ(runLocus("curvature '" + gt + "' '" + est + "' --scale-max 1").code, 2);
}

// The umbilic flags: by significance a noisy sphere is umbilic nearly
// everywhere, by the paper's ratio rule hardly anywhere; every setting reaches
// the report; the output has aniso_sigma and the flat bit.
TEST(Cli, CurvatureUmbilicRules)
{
  const auto dir = scratch("umbilic");
  const std::string gt = (dir / "sphere.pcd").string();
  auto r = runLocus("synth sphere '" + gt + "' --points 3000 --noise 0.5h -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string out = (dir / "k.pcd").string(), rep = (dir / "k.json").string();
  const auto run = [&](const std::string& args) {
    const auto c = runLocus("curvature '" + gt + "' '" + out + "' -q --report '" + rep +
                            "' " + args);
    EXPECT_EQ(c.code, 0) << args << ": " << c.err;
    return readJson(rep);
  };
  const Json sig = run("");
  EXPECT_EQ(sig["options"]["umbilic_rule"], "significance");
  EXPECT_GT(sig["umbilic"].get<double>(), 0.95 * 3000);
  EXPECT_GE(sig["umbilic"].get<double>(), sig["flat"].get<double>());
  {
    locus::io::CloudData d;
    std::string err;
    ASSERT_TRUE(locus::io::readCloud(out, d, &err)) << err;
    bool has_sigma = false;
    for (const auto& f : d.extra.fields)
      has_sigma = has_sigma || f.name == "aniso_sigma";
    EXPECT_TRUE(has_sigma);
  }
  const Json ratio =
      run("--umbilic-rule ratio --umbilic-ratio 0.9 --flat-curvature 0.02");
  EXPECT_EQ(ratio["options"]["umbilic_rule"], "ratio");
  EXPECT_EQ(ratio["options"]["umbilic_ratio"], 0.9);
  EXPECT_EQ(ratio["options"]["flat_curvature"], 0.02);
  EXPECT_LT(ratio["umbilic"].get<double>(), 0.5 * 3000);
  const Json set = run("--umbilic-confidence 0.9 --flat-confidence 0.999999 "
                       "--umbilic-floor 0.5 --umbilic-max 0");
  EXPECT_EQ(set["options"]["umbilic_confidence"], 0.9);
  EXPECT_EQ(set["options"]["flat_confidence"], 0.999999);
  EXPECT_EQ(set["options"]["umbilic_floor"], 0.5);
  EXPECT_EQ(set["options"]["umbilic_max_factor"], 0.0);
  EXPECT_GT(set["flat"].get<double>(), sig["flat"].get<double>());
  r = runLocus("curvature '" + gt + "' '" + out + "' --umbilic-rule paper");
  EXPECT_EQ(r.code, 2) << r.err;
}

TEST(Cli, CurvatureOptions)
{
  const auto dir = scratch("curvature_options");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt + "' --points 2000 --noise 0.25h -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string est = (dir / "est.pcd").string();
  const std::string report = (dir / "c.json").string();
  r = runLocus("curvature '" + gt + "' '" + est +
               "' --passes 1 --candidates 16 --region 2.5 --boundary-radius 5 "
               "--spacing 0.045 --two-row --corrected-normals --ascii -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json c = readJson(report);
  ASSERT_TRUE(c.is_object()) << slurp(report);
  const Json& o = c["options"];
  EXPECT_EQ(o["passes"], 1);
  EXPECT_EQ(c["passes"], 1);
  EXPECT_EQ(o["candidates"], 16);
  EXPECT_EQ(c["candidates"], 16);
  EXPECT_EQ(o["region_factor"], 2.5);
  EXPECT_EQ(o["boundary_radius"], 5.0);
  EXPECT_EQ(o["spacing"], 0.045);
  EXPECT_EQ(c["spacing"], 0.045);
  EXPECT_EQ(o["sample_equation"], "two-row");
  EXPECT_EQ(o["output_corrected_normals"], true);
  EXPECT_TRUE(asciiPcd(est));
  // The corrected normals replace the noisy PCA ones (CurvatureThenEval: they
  // are kept unchanged without the flag).
  const auto in = readOutput(gt), out = readOutput(est);
  ASSERT_EQ(out.cloud->size(), 2000u);
  ASSERT_EQ(in.cloud->size(), 2000u);
  double moved = 0;
  for (std::size_t i = 0; i < 2000; ++i)
    moved = std::max<double>(
        moved,
        ((*out.cloud)[i].getNormalVector3fMap() - (*in.cloud)[i].getNormalVector3fMap())
            .norm());
  EXPECT_GT(moved, 0.01);
}

// --first-order reaches the estimator (and its report), with its threshold;
// on clean exact normals it lowers the error; with --scale select or the
// two-row equation it is a usage error.
TEST(Cli, CurvatureFirstOrder)
{
  const auto dir = scratch("curvature_first_order");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt + "' --points 6000 --exact-normals -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string constant = (dir / "constant.pcd").string();
  const std::string first = (dir / "first.pcd").string();
  const std::string report = (dir / "f.json").string();
  ASSERT_EQ(runLocus("curvature '" + gt + "' '" + constant + "' -q").code, 0);
  r = runLocus("curvature '" + gt + "' '" + first +
               "' --first-order --first-order-threshold 50 -q --report '" + report +
               "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json o = readJson(report)["options"];
  EXPECT_EQ(o["first_order"], true);
  EXPECT_EQ(o["first_order_threshold"], 50.0);
  const std::string ec = (dir / "ec.json").string(), ef = (dir / "ef.json").string();
  ASSERT_EQ(
      runLocus("eval '" + constant + "' '" + gt + "' -q --report '" + ec + "'").code,
      0);
  ASSERT_EQ(runLocus("eval '" + first + "' '" + gt + "' -q --report '" + ef + "'").code,
            0);
  const double rc = readJson(ec)["curvature"]["rel_rms"].get<double>();
  const double rf = readJson(ef)["curvature"]["rel_rms"].get<double>();
  EXPECT_LT(rf, 0.6 * rc) << rc << " " << rf;
  r = runLocus("curvature '" + gt + "' '" + first + "' --first-order --scale select");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--first-order"), std::string::npos) << r.err;
  r = runLocus("curvature '" + gt + "' '" + first + "' --first-order --two-row");
  EXPECT_EQ(r.code, 2);
  r = runLocus("curvature '" + gt + "' '" + first + "' --first-order-threshold -1");
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, Normals)
{
  const auto dir = scratch("normals");
  // The sphere is centred at the origin, its exact normals point outwards.
  const std::string gt = (dir / "sphere.pcd").string();
  auto r = runLocus("synth sphere '" + gt + "' --points 2000 --exact-normals -q");
  ASSERT_EQ(r.code, 0) << r.err;
  auto facing = [](const locus::io::CloudData& d, const Eigen::Vector3f& vp) {
    int n = 0;
    for (const auto& p : d.cloud->points)
      n += p.getNormalVector3fMap().dot(vp - p.getVector3fMap()) > 0 ? 1 : 0;
    return n;
  };
  const Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  // Default: minimum spanning tree, the top point's normal up: all outwards.
  const std::string mst = (dir / "mst.pcd").string();
  const std::string report = (dir / "n.json").string();
  r = runLocus("normals '" + gt + "' '" + mst + "' --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("2000 points with oriented normals"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("the input's normals were replaced"), std::string::npos);
  Json n = readJson(report);
  EXPECT_EQ(n["k"], 16);
  EXPECT_EQ(n["mode"], "mst");
  EXPECT_EQ(n["points"], 2000);
  EXPECT_EQ(n["success"], true);
  EXPECT_EQ(n["options"]["k"], 16);
  EXPECT_EQ(n["options"]["radius_h"], 0.0);
  EXPECT_TRUE(n["options"]["viewpoint"].is_null());
  EXPECT_GE(n["threads"].get<int>(), 1); // every report has the thread count
  // A bad radius is a usage error, before the input is read.
  r = runLocus("normals '" + (dir / "missing.pcd").string() + "' '" + mst +
               "' --radius -1");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--radius"), std::string::npos) << r.err;
  const auto base = readOutput(mst);
  EXPECT_EQ(facing(base, origin), 0);
  EXPECT_FALSE(asciiPcd(mst));
  // Facing the file's viewpoint (the origin): all inwards.
  const std::string vp = (dir / "vp.pcd").string();
  r = runLocus("normals '" + gt + "' '" + vp + "' --mode viewpoint -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(readJson(report)["mode"], "viewpoint");
  EXPECT_EQ(facing(readOutput(vp), origin), 2000);
  // Facing a viewpoint above: up everywhere, so outwards on the upper half and
  // inwards on the lower.
  const Eigen::Vector3f above(0, 0, 10);
  r = runLocus("normals '" + gt + "' '" + vp +
               "' --mode viewpoint --viewpoint 0 0 10 --ascii -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto up = readOutput(vp);
  EXPECT_EQ(facing(up, above), 2000);
  EXPECT_GT(facing(up, origin), 500);
  EXPECT_LT(facing(up, origin), 1500);
  EXPECT_TRUE(asciiPcd(vp));
  // Other neighbourhoods: k neighbours (in the report) or a radius: other
  // normals.
  auto largest = [&](const std::string& file) {
    const auto d = readOutput(file);
    EXPECT_EQ(d.cloud->size(), 2000u);
    double m = 0;
    for (std::size_t i = 0; i < std::min<std::size_t>(d.cloud->size(), 2000); ++i)
      m = std::max<double>(m,
                           ((*d.cloud)[i].getNormalVector3fMap() -
                            (*base.cloud)[i].getNormalVector3fMap())
                               .norm());
    return m;
  };
  const std::string k = (dir / "k.pcd").string();
  r = runLocus("normals '" + gt + "' '" + k + "' --k 6 -q --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(readJson(report)["k"], 6);
  EXPECT_GT(largest(k), 0.01);
  const std::string radius = (dir / "radius.pcd").string();
  r = runLocus("normals '" + gt + "' '" + radius + "' --radius 4 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(largest(radius), 0.01);
  r = runLocus("normals '" + gt + "' '" + k + "' --mode sideways");
  EXPECT_EQ(r.code, 2);
  r = runLocus("normals '" + gt + "' '" + k + "' --k 2");
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, OutliersThenDenoise)
{
  const auto dir = scratch("outliers");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt +
                    "' --points 4000 --noise 0.25h --outliers 0.05 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string kept = (dir / "kept.pcd").string();
  const std::string removed = (dir / "removed.txt").string();
  const std::string report = (dir / "o.json").string();
  r = runLocus("outliers '" + gt + "' '" + kept + "' --removed-indices '" + removed +
               "' -q --report '" + report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  // The report with no option given: the filter's documented defaults.
  const Json o = readJson(report);
  ASSERT_TRUE(o.is_object()) << slurp(report);
  EXPECT_EQ(o["success"], true);
  EXPECT_EQ(o["cancelled"], false);
  EXPECT_GT(o["seconds"].get<double>(), 0.0);
  EXPECT_EQ(o["input_points"], 4200);
  EXPECT_EQ(o["removed"].get<int>() + o["kept"].get<int>(), 4200);
  EXPECT_EQ(o["options"]["vote_fraction"], 0.5);
  EXPECT_EQ(o["options"]["max_iterations"], 1);
  EXPECT_EQ(o["options"]["spacing"], 0.0);
  EXPECT_EQ(o["options"]["component_removal"], true);
  EXPECT_EQ(o["options"]["curvature_options"]["passes"], 2);
  EXPECT_EQ(o["iterations"], 1);
  EXPECT_EQ(o["removed_indices"], removed);
  // The component rule is on: it removes the two small clusters here (what
  // --no-components turns off in OutlierOptions).
  EXPECT_GT(o["components_removed"].get<int>(), 0);
  // Scored against the truth through the removed indices: measured precision
  // 0.975 (156 true, 4 false positives) and recall 1.0 (no outlier missed; 44
  // outliers lie within the noise band and are ignored). A filter removing
  // nothing (recall 0) or everything (precision 0.04) fails.
  const std::string scores = (dir / "e.json").string();
  r = runLocus("eval '" + kept + "' '" + gt + "' --removed-indices '" + removed +
               "' --report '" + scores + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("outliers precision / recall / F1 | "), std::string::npos)
      << r.out;
  const Json e = readJson(scores);
  ASSERT_TRUE(e.contains("outliers")) << slurp(scores);
  EXPECT_EQ(e["matching"], "removed indices");
  EXPECT_GT(e["outliers"]["precision"].get<double>(), 0.95) << e.dump();
  EXPECT_GT(e["outliers"]["recall"].get<double>(), 0.97) << e.dump();
  EXPECT_LE(e["outliers"]["false_negatives"].get<int>(), 5) << e.dump();
  // --keep-all marks instead of removing: every point, the same ones flagged.
  const std::string all = (dir / "all.pcd").string();
  r = runLocus("outliers '" + gt + "' '" + all + "' --keep-all -q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("every point written, outliers flagged"), std::string::npos)
      << r.out;
  const auto flags = field(readOutput(all), "flags");
  ASSERT_EQ(flags.size(), 4200u);
  int flagged = 0;
  for (double f : flags)
    flagged += (static_cast<unsigned>(f) & 4u) ? 1 : 0;
  EXPECT_EQ(flagged, o["removed"].get<int>());
  r = runLocus("eval '" + all + "' '" + gt + "'");
  EXPECT_NE(r.out.find("4200 / 4200"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("outliers precision"), std::string::npos) << r.out;
  // Denoising keeps count and order and brings the points closer to the torus.
  const std::string moved = (dir / "moved.pcd").string();
  r = runLocus("denoise '" + kept + "' '" + moved + "' -q --report '" +
               (dir / "d.json").string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json d = readJson((dir / "d.json").string());
  ASSERT_TRUE(d.is_object());
  EXPECT_EQ(d["success"], true);
  EXPECT_EQ(d["cancelled"], false);
  EXPECT_GT(d["seconds"].get<double>(), 0.0);
  EXPECT_EQ(d["points"], o["kept"]);
  EXPECT_GT(d["final_energy"].get<double>(), 0.0);
  EXPECT_LT(d["final_energy"].get<double>(), d["initial_energy"].get<double>());
  EXPECT_GT(d["noise_scale"].get<double>(), 0.0);
  EXPECT_TRUE(d.contains("edge_points"));
  EXPECT_EQ(d["outer_iterations"], 3);
  // The defaults documented in normal_driven_denoising_options.h.
  const Json& dopt = d["options"];
  EXPECT_EQ(dopt["outer_iterations"], 3);
  EXPECT_EQ(dopt["max_iterations"], 50);
  EXPECT_EQ(dopt["epsilon"], 0.01);
  EXPECT_EQ(dopt["tangent_bound"], 0.3);
  EXPECT_EQ(dopt["noise_scale"], 0.0);
  EXPECT_EQ(dopt["spacing"], 0.0);
  EXPECT_EQ(dopt["motion"], "bounded");
  EXPECT_EQ(dopt["crease_targets"], true);
  EXPECT_EQ(dopt["transport_targets"], true);
  EXPECT_EQ(dopt["curvature_options"]["passes"], 1);
  EXPECT_EQ(dopt["curvature_options"]["region_factor"], 3.0);
  const std::string denoised = (dir / "de.json").string();
  r = runLocus("eval '" + moved + "' '" + gt + "' --report '" + denoised + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("% reduction"), std::string::npos) << r.out;
  // Measured: RMS distance 0.00775 -> 0.00538, a 30.6% reduction.
  const Json de = readJson(denoised);
  ASSERT_TRUE(de.contains("positions")) << slurp(denoised);
  EXPECT_GT(de["positions"]["reduction"].get<double>(), 0.25) << de.dump();
  // Bad input.
  r = runLocus("outliers /nonexistent.pcd '" + kept + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  r = runLocus("denoise '" + kept + "' '" + (dir / "x.las").string() + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(lineCount(r.err), 1) << r.err;
  r = runLocus("denoise '" + kept + "' '" + moved + "' --noise-scale -1");
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, OutlierOptions)
{
  const auto dir = scratch("outlier_options");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt +
                    "' --points 2000 --noise 0.25h --outliers 0.05 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  // Each option lands in the report's options and shows its effect: two vote
  // rounds run (the default runs one), the given spacing is the one used, no
  // component is removed, and the output is ASCII.
  const std::string kept = (dir / "kept.pcd").string();
  const std::string report = (dir / "o.json").string();
  r = runLocus("outliers '" + gt + "' '" + kept +
               "' --vote-fraction 0.7 --iterations 2 --spacing 0.05 --no-components "
               "--ascii -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const Json o = readJson(report);
  ASSERT_TRUE(o.is_object()) << slurp(report);
  EXPECT_EQ(o["options"]["vote_fraction"], 0.7);
  EXPECT_EQ(o["options"]["max_iterations"], 2);
  EXPECT_EQ(o["iterations"], 2);
  EXPECT_EQ(o["options"]["spacing"], 0.05);
  EXPECT_EQ(o["spacing"], 0.05);
  EXPECT_EQ(o["options"]["component_removal"], false);
  EXPECT_EQ(o["small_components"], 0);
  EXPECT_EQ(o["components_removed"], 0);
  EXPECT_EQ(o["keep_all"], false);
  EXPECT_GT(o["removed"].get<int>(), 0);
  EXPECT_TRUE(asciiPcd(kept));
  EXPECT_EQ(readOutput(kept).cloud->size(), o["kept"].get<std::size_t>());
}

TEST(Cli, DenoiseOptions)
{
  const auto dir = scratch("denoise_options");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt +
                    "' --points 2000 --noise 0.25h --outliers 0.05 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  // The paper's energy (free motion, one target per point, no creases), with
  // the scales given: each option in the report's options, and its effect in
  // the report (one outer iteration of at most 5 steps, the given noise scale
  // and spacing used, no crease retargeting).
  const std::string moved = (dir / "moved.pcd").string();
  const std::string report = (dir / "d.json").string();
  r = runLocus("denoise '" + gt + "' '" + moved +
               "' --motion free --no-crease --no-transport --noise-scale 0.011 "
               "--tangent-bound 0.2 --spacing 0.044 --epsilon 0.02 --outer 1 "
               "--iterations 5 --ascii -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  Json d = readJson(report);
  ASSERT_TRUE(d.is_object()) << slurp(report);
  const Json& o = d["options"];
  EXPECT_EQ(o["motion"], "free");
  EXPECT_EQ(o["crease_targets"], false);
  EXPECT_EQ(o["transport_targets"], false);
  EXPECT_EQ(o["noise_scale"], 0.011);
  EXPECT_EQ(o["tangent_bound"], 0.2);
  EXPECT_EQ(o["spacing"], 0.044);
  EXPECT_EQ(o["epsilon"], 0.02);
  EXPECT_EQ(o["outer_iterations"], 1);
  EXPECT_EQ(o["max_iterations"], 5);
  EXPECT_EQ(d["outer_iterations"], 1);
  EXPECT_GT(d["iterations"].get<int>(), 0);
  EXPECT_LE(d["iterations"].get<int>(), 5);
  EXPECT_EQ(d["noise_scale"], 0.011);
  EXPECT_EQ(d["spacing"], 0.044);
  EXPECT_EQ(d["retargeted"], 0);
  EXPECT_EQ(d["edge_points"], 0);
  EXPECT_FALSE(d.contains("outlier_removal"));
  EXPECT_TRUE(asciiPcd(moved));
  EXPECT_EQ(readOutput(moved).cloud->size(), 2100u);
  // --along-normal, after --remove-outliers: the survivors only, each moved
  // along its target normal.
  r = runLocus("denoise '" + gt + "' '" + moved +
               "' --along-normal --remove-outliers --outer 1 --iterations 5 -q "
               "--report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  d = readJson(report);
  ASSERT_TRUE(d.is_object()) << slurp(report);
  EXPECT_EQ(d["options"]["motion"], "along-normal");
  EXPECT_EQ(d["input_points"], 2100);
  ASSERT_TRUE(d.contains("outlier_removal")) << d.dump();
  EXPECT_EQ(d["outlier_removal"]["success"], true);
  const int dropped = d["outliers_removed"].get<int>();
  EXPECT_GT(dropped, 50);
  EXPECT_EQ(d["points"], 2100 - dropped);
  EXPECT_EQ(readOutput(moved).cloud->size(), static_cast<std::size_t>(2100 - dropped));
  EXPECT_FALSE(asciiPcd(moved));
  r = runLocus("denoise '" + gt + "' '" + moved + "' --motion sideways");
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, Directions)
{
  const auto dir = scratch("directions");
  const std::string gt = (dir / "ellipsoid.pcd").string();
  auto r = runLocus("synth ellipsoid '" + gt + "' --points 3000 --noise 0.25h -q");
  ASSERT_EQ(r.code, 0) << r.err;
  // Without and with smoothing: the report has the singularity count; smoothing
  // lowers the d1 error against the truth.
  const std::string raw = (dir / "raw.pcd").string();
  const std::string smooth = (dir / "smooth.pcd").string();
  const std::string report = (dir / "d.json").string();
  r = runLocus("directions '" + gt + "' '" + raw + "' --smooth 0 -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("singularities"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("smoothed from"), std::string::npos) << r.out;
  // The report with only --smooth 0 given: the field's documented defaults
  // (principal_direction_field.h), no smoothing.
  {
    const Json d = readJson(report);
    ASSERT_TRUE(d.is_object()) << slurp(report);
    EXPECT_EQ(d["success"], true);
    EXPECT_EQ(d["cancelled"], false);
    EXPECT_GT(d["seconds"].get<double>(), 0.0);
    EXPECT_EQ(d["points"], 3000);
    EXPECT_EQ(d["smoothed"], false);
    EXPECT_EQ(d["iterations"], 0);
    EXPECT_EQ(d["singularity_count"], d["singularity_count_before_smoothing"]);
    const Json& o = d["options"];
    EXPECT_EQ(o["smoothing"], 0.0);
    EXPECT_EQ(o["anisotropy_clamp"], 10.0);
    EXPECT_EQ(o["max_iterations"], 200);
    EXPECT_EQ(o["region_normal_angle"], 30.0);
    EXPECT_EQ(o["min_region_size"], 4);
    EXPECT_EQ(o["curvature_options"]["passes"], 2);
    EXPECT_FALSE(asciiPcd(raw));
  }
  r = runLocus("directions '" + gt + "' '" + smooth + "' --smooth 0.3 -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string json = slurp(report);
  auto number = [&](const std::string& key) {
    const auto pos = json.find("\"" + key + "\": ");
    EXPECT_NE(pos, std::string::npos) << key << " missing in " << json;
    return pos == std::string::npos ? -1.0
                                    : std::stod(json.substr(pos + key.size() + 4));
  };
  EXPECT_NE(json.find("\"command\": \"directions\""), std::string::npos);
  const double count = number("singularity_count");
  EXPECT_GE(count, 0.0);
  EXPECT_GE(number("singularity_count_before_smoothing"), count);
  EXPECT_NE(json.find("\"singularities\": ["), std::string::npos);
  EXPECT_GT(number("umbilic_regions"), 0.0);
  EXPECT_GT(number("iterations"), 3.0); // 65 measured: more than the cap below
  r = runLocus("info '" + smooth + "'");
  EXPECT_NE(r.out.find("umbilic_region"), std::string::npos) << r.out;
  auto d1Error = [&](const std::string& file) {
    const auto e = runLocus("eval '" + file + "' '" + gt + "'");
    EXPECT_EQ(e.code, 0) << e.err;
    const auto pos = e.out.find("| d1 error (deg) | ");
    EXPECT_NE(pos, std::string::npos) << e.out;
    return pos == std::string::npos ? 0.0 : std::stod(e.out.substr(pos + 19));
  };
  // Measured 6.67 -> 5.53 degrees (with the paper's umbilic ratio rule, 4.57 ->
  // 3.43: the significance rule's umbilic regions around the four umbilics are
  // larger, and each takes one cross, docs/algorithm.md).
  EXPECT_LT(d1Error(smooth), 0.87 * d1Error(raw));
  // The other options: in the report's options; the iteration cap stops the
  // solve (it runs 65 iterations at --smooth 0.3); ASCII output.
  const std::string capped = (dir / "capped.pcd").string();
  r = runLocus("directions '" + gt + "' '" + capped +
               "' --smooth 0.2 --anisotropy-clamp 5 --iterations 3 "
               "--region-normal-angle 20 --ascii -q --report '" +
               report + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("smoothed from"), std::string::npos) << r.out;
  const Json c = readJson(report);
  ASSERT_TRUE(c.is_object()) << slurp(report);
  EXPECT_EQ(c["options"]["smoothing"], 0.2);
  EXPECT_EQ(c["options"]["anisotropy_clamp"], 5.0);
  EXPECT_EQ(c["options"]["max_iterations"], 3);
  EXPECT_EQ(c["options"]["region_normal_angle"], 20.0);
  EXPECT_EQ(c["smoothed"], true);
  EXPECT_GT(c["iterations"].get<int>(), 0);
  EXPECT_LE(c["iterations"].get<int>(), 3);
  EXPECT_TRUE(asciiPcd(capped));
  // Bad input exits 1 with one line; bad usage exits 2.
  for (const std::string& args :
       {std::string("directions /nonexistent.pcd '") + raw + "'",
        "directions '" + gt + "' '" + (dir / "x.las").string() + "'"}) {
    r = runLocus(args);
    EXPECT_EQ(r.code, 1) << args;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("locus: error:", 0), 0u) << r.err;
  }
  for (const std::string& args : {"directions '" + gt + "' '" + raw + "' --smooth 1.5",
                                  "directions '" + gt + "'"}) {
    r = runLocus(args);
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
  }
}

TEST(Cli, InvalidOptionValuesExitTwoBeforeAnyWork)
{
  const auto dir = scratch("invalid");
  const std::string gt = (dir / "torus.pcd").string();
  auto r = runLocus("synth torus '" + gt + "' --points 2000 -q");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string out = (dir / "out.pcd").string();
  const std::string report = (dir / "r.json").string();
  struct Case
  {
    std::string command, option, names;
  };
  // The message names the option of the stage that the flag sets.
  for (const auto& c : std::vector<Case>{
           {"curvature", "--region -1", "--region (region_factor) = -1"},
           {"curvature",
            "--umbilic-confidence 1",
            "--umbilic-confidence (umbilic_confidence) = 1"},
           {"curvature", "--umbilic-max -2", "--umbilic-max (umbilic_max_factor) = -2"},
           {"outliers", "--vote-fraction 1.5", "--vote-fraction (vote_fraction) = 1.5"},
           {"denoise", "--epsilon 0", "--epsilon (epsilon) = 0"},
           {"directions", "--smooth 1", "--smooth (smoothing) = 1"}}) {
    r = runLocus(c.command + " '" + gt + "' '" + out + "' " + c.option + " --report '" +
                 report + "'");
    EXPECT_EQ(r.code, 2) << c.command << " " << c.option << ": " << r.err;
    EXPECT_EQ(lineCount(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("locus: error:", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_FALSE(fs::exists(out)) << c.command << " " << c.option;
    EXPECT_FALSE(fs::exists(report)) << c.command << " " << c.option;
    // Checked before the input is read: a missing input is not what fails.
    r = runLocus(c.command + " '" + (dir / "missing.pcd").string() + "' '" + out +
                 "' " + c.option);
    EXPECT_EQ(r.code, 2) << c.command << " " << c.option << ": " << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
  }
}
