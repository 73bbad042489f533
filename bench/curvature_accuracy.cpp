/// \file curvature_accuracy.cpp
/// \brief Curvature accuracy of LOCUS against PCL (and CGAL in the
/// curvature_accuracy_cgal build) on synthetic shapes with exact ground truth.
/// Prints a markdown table; `--csv FILE` writes the rows as CSV. See
/// bench/README.md for the modes, the rows and the columns.
#include "bench_common.h"
#ifdef LOCUS_BENCH_HAVE_CGAL
#include "cgal_jet_fitting.h"
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using namespace locus_bench;

namespace {

struct Args
{
  bool quick{false};
  bool selftest{false};
  std::string csv;
  std::string md;
  int threads{0};
  std::size_t points{20000};
  std::uint64_t seed{7};
  std::vector<std::string> shapes;
  bool locus_options{true};
  bool all_rows{false};
  bool outliers{true};
};

void
usage()
{
  std::cout
      << "usage: curvature_accuracy [--quick | --selftest] [--csv FILE] [--md FILE]\n"
         "                          [--threads N] [--points N] [--seed S]\n"
         "                          [--shapes a,b,...] [--no-locus-options]\n"
         "                          [--all-rows] [--no-outliers]\n"
         "  (default)   full run: torus, sphere, saddle, cylinder, helicoid,\n"
         "              bumpy_sphere; noise 0, 0.1, 0.25, 0.5, 1.0 h with PCA\n"
         "              normals (k = 16) and with exact normals; PCA rows and the\n"
         "              clean exact row again with 5% uniform outliers; a summary\n"
         "              against CGAL tuned per cell\n"
         "  --quick     torus only, noise 0, 0.25h, 0.5h, PCA normals, no outliers\n"
         "  --selftest  every adapter on clean clouds with exact normals; exits 1\n"
         "              when a peer's sign, order or direction is wrong\n"
         "  --csv FILE  also write the rows as CSV\n"
         "  --md FILE   also write the markdown output to FILE\n"
         "  --threads N threads for LOCUS, MLS and CGAL (default: all cores)\n"
         "  --no-locus-options  LOCUS at its defaults and with the other region\n"
         "              rule (fixed / per-point scale) only\n"
         "  --all-rows  every LOCUS option row on every shape (default: the\n"
         "              two-row, region=5 and max_pairs rows on the torus only)\n"
         "  --no-outliers  without the 5% outlier clouds\n";
}

bool
parseArgs(int argc, char** argv, Args& a)
{
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto next = [&](std::string& value) {
      if (i + 1 >= argc)
        return false;
      value = argv[++i];
      return true;
    };
    std::string v;
    if (s == "--quick")
      a.quick = true;
    else if (s == "--selftest")
      a.selftest = true;
    else if (s == "--csv" && next(v))
      a.csv = v;
    else if (s == "--md" && next(v))
      a.md = v;
    else if (s == "--threads" && next(v))
      a.threads = std::atoi(v.c_str());
    else if (s == "--points" && next(v))
      a.points = static_cast<std::size_t>(std::atol(v.c_str()));
    else if (s == "--seed" && next(v))
      a.seed = static_cast<std::uint64_t>(std::atoll(v.c_str()));
    else if (s == "--shapes" && next(v)) {
      std::stringstream ss(v);
      std::string item;
      while (std::getline(ss, item, ','))
        if (!item.empty())
          a.shapes.push_back(item);
    } else if (s == "--no-locus-options")
      a.locus_options = false;
    else if (s == "--no-outliers")
      a.outliers = false;
    else if (s == "--all-rows")
      a.all_rows = true;
    else if (s == "--help" || s == "-h") {
      usage();
      std::exit(0);
    } else {
      std::cerr << "unknown or incomplete argument: " << s << "\n";
      return false;
    }
  }
  if (a.threads <= 0)
    a.threads = defaultThreads();
  return true;
}

/// A row's method with its family (for the notes) and whether it reads the
/// cloud's normals beyond orienting its result.
struct BenchMethod
{
  Method method;
  std::string family;
  bool uses_normals{true};
  /// Run on the reference torus only (unless --all-rows): the costly LOCUS
  /// option rows, to keep the full run within 30 minutes on 2 cores.
  bool torus_only{false};
};

std::vector<BenchMethod>
makeMethods(const Args& a)
{
  std::vector<BenchMethod> m;
  const int threads = a.threads;
  auto locus = [&](const std::string& name, LocusConfig config, bool torus_only) {
    m.push_back({{name,
                  true,
                  true,
                  [config, threads](const BenchCloud& c) {
                    return runLocus(c, config, threads);
                  }},
                 "LOCUS",
                 true,
                 torus_only});
  };
  locus("LOCUS defaults", LocusConfig(), false);
  LocusConfig other;
  other.options.select_scale = !other.options.select_scale;
  locus(other.options.select_scale ? "LOCUS per-point scale"
                                   : "LOCUS fixed region (3 h_i)",
        other,
        false);
  LocusConfig first;
  first.options.first_order = true;
  locus("LOCUS first-order tensor", first, false);
  if (a.locus_options) {
    LocusConfig paper;
    paper.passes = 1;
    paper.options.max_pairs = 1500;
    paper.options.tolerance = 1e-6;
    locus("LOCUS paper (1 pass, 1500 pairs, tol 1e-6)", paper, false);
    LocusConfig two_row;
    two_row.options.sample_equation = locus::SampleEquation::TwoRowSymmetric;
    locus("LOCUS two-row", two_row, true);
    LocusConfig region;
    region.options.region_factor = 5.0;
    locus("LOCUS region=5", region, true);
    LocusConfig pairs;
    pairs.options.max_pairs = 1500;
    locus("LOCUS max_pairs=1500", pairs, true);
    LocusConfig all_pairs;
    all_pairs.options.max_pairs = 0;
    locus("LOCUS max_pairs=0 (all)", all_pairs, true);
  }
  for (int k : {16, 32})
    m.push_back(
        {{"PCL PrincipalCurvatures k=" + std::to_string(k),
          false,
          true,
          [k](const BenchCloud& c) { return runPclPrincipalCurvatures(c, k, 0.0); }},
         "PCL",
         true,
         false});
  for (double f : {4.0, 8.0, 12.0}) {
    std::ostringstream name;
    name << "PCL MLS r=" << f << "h";
    m.push_back({{name.str(),
                  true,
                  true,
                  [f, threads](const BenchCloud& c) {
                    return runPclMls(c, f * c.synth.spacing, threads);
                  }},
                 "MLS",
                 false,
                 false});
  }
#ifdef LOCUS_BENCH_HAVE_CGAL
  for (int degree : {2, 3})
    for (int k : {16, 32, 64, 128})
      m.push_back({{"CGAL jet d" + std::to_string(degree) + " k" + std::to_string(k),
                    true,
                    true,
                    [degree, k, threads](const BenchCloud& c) {
                      return runCgalJetFitting(c, degree, k, threads);
                    }},
                   "CGAL",
                   false,
                   false});
#endif
  return m;
}

struct Row
{
  std::string method, shape, noise, normals;
  double outliers{0.0};
  double rel_rms{kNaN}, d1{kNaN}, valid{0.0}, points_per_s{0.0}, seconds{0.0};
  int threads{1};
  std::size_t points{0}, evaluated{0}, d1_count{0};
};

std::string
fmt(double v, int precision)
{
  if (!std::isfinite(v))
    return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", precision, v);
  return buf;
}

std::string
fmtRate(double v)
{
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.0f", v);
  return buf;
}

std::string
markdownRow(const Row& r, bool values, bool direction)
{
  std::ostringstream s;
  s << "| " << r.method << " | " << r.shape << " | " << r.noise << " | " << r.normals
    << " | " << (r.outliers > 0.0 ? fmt(100.0 * r.outliers, 0) + "%" : "0") << " | "
    << (values ? fmt(r.rel_rms, 4) : "n/a") << " | "
    << (direction ? fmt(r.d1, 2) : "n/a") << " | " << fmt(r.valid, 3) << " | "
    << fmtRate(r.points_per_s) << " | " << r.threads << " |";
  return s.str();
}

const char* kTableHead =
    "| method | shape | noise | normals | outliers | relRMS | d1 error (deg) | "
    "valid | points/s | threads |\n"
    "|---|---|---|---|---|---|---|---|---|---|";

std::string
csvRow(const Row& r, bool values, bool direction)
{
  std::ostringstream s;
  s << r.method << "," << r.shape << "," << r.noise << "," << r.normals << ","
    << r.outliers << "," << (values ? fmt(r.rel_rms, 6) : "n/a") << ","
    << (direction ? fmt(r.d1, 4) : "n/a") << "," << fmt(r.valid, 5) << ","
    << fmtRate(r.points_per_s) << "," << r.threads << "," << fmt(r.seconds, 3) << ","
    << r.points << "," << r.evaluated << "," << r.d1_count;
  return s.str();
}

std::string
cpuModel()
{
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  return "unknown";
}

std::string
today()
{
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d", std::localtime(&t));
  return buf;
}

std::string
shapeParameters(const BenchCloud& c)
{
  std::ostringstream s;
  bool first = true;
  for (const auto& kv : c.synth.parameters) {
    s << (first ? "" : ", ") << kv.first << " = " << kv.second;
    first = false;
  }
  return s.str();
}

Row
evaluate(const BenchMethod& bm, const BenchCloud& c)
{
  const MethodOutput out = bm.method.run(c);
  const locus::synth::CurvatureErrors e = score(c, out);
  Row r;
  r.method = bm.method.name;
  r.shape = c.synth.shape;
  r.noise = noiseLabel(c.noise_h);
  r.normals = c.exact_normals ? "exact" : "PCA k16";
  r.outliers = c.outlier_fraction;
  r.rel_rms = e.rel_rms;
  r.d1 = e.d1_error_deg;
  r.valid = e.valid_fraction;
  r.seconds = out.seconds;
  r.points = c.cloud->size();
  r.points_per_s =
      out.seconds > 0.0 ? static_cast<double>(r.points) / out.seconds : 0.0;
  r.threads = out.threads;
  r.evaluated = e.evaluated;
  r.d1_count = e.d1_count;
  return r;
}

// ---------------------------------------------------------------------------
// --selftest

int
selftest(const Args& a)
{
  const std::vector<BenchMethod> methods = makeMethods(a);
  int failures = 0;
  auto check = [&](bool ok, const std::string& what) {
    std::cout << (ok ? "  ok    " : "  FAIL  ") << what << "\n";
    if (!ok)
      ++failures;
  };
  std::cout << "curvature_accuracy --selftest: " << a.points << " points, seed "
            << a.seed << ", exact normals, no noise, threads " << a.threads << "\n";

  // Sphere r = 1: the sign (k1 = k2 = +1 with outward normals).
  {
    const BenchCloud c = makeBenchCloud("sphere", a.points, 0.0, true, 0.0, a.seed);
    std::cout << "sphere (relRMS; LOCUS defaults < 0.01, every other < 0.05)\n";
    for (const auto& bm : methods) {
      if (!bm.method.reports_values)
        continue;
      const Row r = evaluate(bm, c);
      const double limit = bm.method.name == "LOCUS defaults" ? 0.01 : 0.05;
      check(r.rel_rms < limit && r.valid > 0.99,
            bm.method.name + ": relRMS " + fmt(r.rel_rms, 5) + " (< " + fmt(limit, 2) +
                "), valid " + fmt(r.valid, 4));
    }
    MlsCheck mc;
    runPclMls(c, 8.0 * c.synth.spacing, a.threads, &mc);
    check(mc.checked > 0 && mc.max_value_mismatch < 1e-3,
          "MLS: calculatePrincipalCurvatures agrees with the adapter's "
          "eigen-decomposition (max relative difference " +
              fmt(mc.max_value_mismatch, 7) + " over " + std::to_string(mc.checked) +
              " points, " + std::to_string(mc.nan_fallbacks) + " NaN fallbacks)");
  }

  // Cylinder r = 0.5 (k1 = 2, k2 = 0): the order k1 >= k2 and the direction.
  // Scored away from the rims (|z| < 0.75 of the half-height 1) so that large
  // supports are not judged on one-sided neighbourhoods.
  {
    BenchCloud c = makeBenchCloud("cylinder", a.points, 0.0, true, 0.0, a.seed);
    for (std::size_t i = 0; i < c.mask.size(); ++i)
      c.mask[i] = c.mask[i] && std::abs(c.truth[i].position.z()) < 0.75;
    std::cout << "cylinder, |z| < 0.75 (relRMS < 0.05; d1 < 2 deg, PCL < 10 deg)\n";
    for (const auto& bm : methods) {
      const Row r = evaluate(bm, c);
      if (bm.method.reports_values)
        check(r.rel_rms < 0.05,
              bm.method.name + ": relRMS " + fmt(r.rel_rms, 5) + " (< 0.05)");
      const double limit = bm.family == "PCL" ? 10.0 : 2.0;
      check(r.d1 < limit,
            bm.method.name + ": d1 " + fmt(r.d1, 3) + " deg (< " + fmt(limit, 0) + ")");
    }
  }

  // Torus R = 1, r = 0.4: the direction where both curvatures vary.
  {
    const BenchCloud c = makeBenchCloud("torus", a.points, 0.0, true, 0.0, a.seed);
    std::cout << "torus (d1 < 5 deg, PCL < 10 deg)\n";
    for (const auto& bm : methods) {
      const Row r = evaluate(bm, c);
      const double limit = bm.family == "PCL" ? 10.0 : 5.0;
      check(r.d1 < limit,
            bm.method.name + ": d1 " + fmt(r.d1, 3) + " deg (< " + fmt(limit, 0) + ")" +
                (bm.method.reports_values ? ", relRMS " + fmt(r.rel_rms, 4) : ""));
    }
  }
  std::cout << (failures == 0
                    ? "selftest passed\n"
                    : "selftest FAILED: " + std::to_string(failures) + " check(s)\n");
  return failures == 0 ? 0 : 1;
}

// ---------------------------------------------------------------------------
// Table runs

struct CloudSpec
{
  std::string shape;
  double noise_h;
  bool exact;
  double outliers;
};

std::vector<CloudSpec>
cloudSpecs(const Args& a)
{
  std::vector<std::string> shapes = a.shapes;
  if (shapes.empty())
    shapes =
        a.quick
            ? std::vector<std::string>{"torus"}
            : std::vector<std::string>{
                  "torus", "sphere", "saddle", "cylinder", "helicoid", "bumpy_sphere"};
  std::vector<CloudSpec> specs;
  for (const auto& shape : shapes) {
    if (a.quick) {
      for (double noise : {0.0, 0.25, 0.5})
        specs.push_back({shape, noise, false, 0.0});
      continue;
    }
    // Exact normals at every noise level without outliers (the error the
    // input normals bring does not shrink with the region), clean with them.
    for (double outliers : {0.0, 0.05}) {
      if (outliers > 0.0 && !a.outliers)
        continue;
      for (double noise : {0.0, 0.1, 0.25, 0.5, 1.0}) {
        if (outliers == 0.0 || noise == 0.0)
          specs.push_back({shape, noise, true, outliers});
        specs.push_back({shape, noise, false, outliers});
      }
    }
  }
  return specs;
}

/// \brief Per cell without outliers (shape, noise, normals): LOCUS at its
/// defaults, with the other region rule and with the first-order tensor,
/// CGAL d2 k64 and CGAL tuned (the
/// best relRMS of its rows for that shape and noise: CGAL reads positions
/// only, so exact-normal cells compare with the same CGAL rows), and the
/// ratios to the tuned figure. Empty without CGAL rows.
std::string
summaryTable(const std::vector<Row>& rows)
{
  std::ostringstream out;
  bool any = false;
  out << "## Summary: relRMS / d1 error per cell, against CGAL tuned per cell\n\n"
         "| shape | noise | normals | LOCUS defaults | LOCUS other region rule | "
         "LOCUS first-order tensor | CGAL d2 k64 | CGAL tuned (row) | defaults / "
         "tuned | other / tuned | first-order / tuned |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& cell : rows) {
    if (cell.method != "LOCUS defaults" || cell.outliers != 0.0)
      continue;
    const Row* other = nullptr;
    const Row* first = nullptr;
    for (const Row& r : rows) {
      if (r.shape != cell.shape || r.noise != cell.noise || r.normals != cell.normals ||
          r.outliers != 0.0)
        continue;
      if (r.method.rfind("LOCUS per-point", 0) == 0 ||
          r.method.rfind("LOCUS fixed", 0) == 0)
        other = &r;
      if (r.method.rfind("LOCUS first-order", 0) == 0)
        first = &r;
    }
    const Row* best = nullptr;
    const Row* k64 = nullptr;
    for (const Row& r : rows)
      if (r.method.rfind("CGAL", 0) == 0 && r.shape == cell.shape &&
          r.noise == cell.noise && r.outliers == 0.0 && std::isfinite(r.rel_rms)) {
        if (!best || r.rel_rms < best->rel_rms)
          best = &r;
        if (r.method == "CGAL jet d2 k64")
          k64 = &r;
      }
    if (!best)
      continue;
    any = true;
    const auto pair = [](const Row* r) {
      return r ? fmt(r->rel_rms, 4) + " / " + fmt(r->d1, 2) : std::string("-");
    };
    out << "| " << cell.shape << " | " << cell.noise << " | " << cell.normals << " | "
        << pair(&cell) << " | " << pair(other) << " | " << pair(first) << " | "
        << pair(k64) << " | " << pair(best) << " (" << best->method.substr(9) << ") | "
        << fmt(cell.rel_rms / best->rel_rms, 2) << " | "
        << (other ? fmt(other->rel_rms / best->rel_rms, 2) : "-") << " | "
        << (first ? fmt(first->rel_rms / best->rel_rms, 2) : "-") << " |\n";
  }
  return any ? out.str() + "\n" : std::string();
}

int
run(const Args& a)
{
  const auto wall_start = std::chrono::steady_clock::now();
  const std::vector<BenchMethod> methods = makeMethods(a);
  const std::vector<CloudSpec> specs = cloudSpecs(a);

  std::ostringstream md;
  md << "# Curvature accuracy" << (a.quick ? " (quick)" : "") << "\n\n"
     << "Date " << today() << "; machine: " << std::thread::hardware_concurrency()
     << " cores, " << cpuModel() << ". Threads: " << a.threads
     << " for LOCUS, PCL MLS and CGAL; 1 for PCL PrincipalCurvaturesEstimation "
        "(no OpenMP variant).\n\n"
     << "Clouds: " << a.points << " area-uniform samples, seed " << a.seed
     << ", Gaussian noise per coordinate in units of the clean spacing h; normals "
        "PCA (k = 16, oriented to the truth) or exact; outliers uniform in the "
        "bounding box grown by 5% of the diagonal, as a fraction of the points. "
        "Scored over inliers outside the shape's rim band (saddle, cylinder: "
        "0.02). relRMS and d1 error as in QUALITY.md (d1 skips points with "
        "k1* - k2* < 0.1 max|k*|: none on the sphere, hence \"-\"); points/s = "
        "cloud size (outliers included) / wall clock of the estimate alone.\n\n"
     << "Rows: LOCUS at its defaults and with one option changed each; PCL "
        "PrincipalCurvaturesEstimation (k nearest; direction only, its values are "
        "not curvatures: relRMS n/a); PCL MovingLeastSquares order 2 at three "
        "radii, curvatures from MLSResult::calculatePrincipalCurvatures, d1 from "
        "the same polynomial"
#ifdef LOCUS_BENCH_HAVE_CGAL
     << "; CGAL Monge_via_jet_fitting, jet degree 2 and 3, Monge degree 2, k "
        "nearest neighbours"
#endif
     << ". MLS and CGAL read positions only, so exact-normal clouds have no MLS or "
        "CGAL rows (they would repeat the PCA rows)."
     << (a.all_rows ? ""
                    : " The LOCUS two-row, region=5 and max_pairs rows run on "
                      "the torus only (--all-rows for every shape).")
     << "\n\n";

  std::ofstream csv;
  if (!a.csv.empty()) {
    csv.open(a.csv);
    if (!csv) {
      std::cerr << "cannot write " << a.csv << "\n";
      return 1;
    }
    csv << "method,shape,noise,normals,outliers,rel_rms,d1_error_deg,valid_fraction,"
           "points_per_s,threads,seconds,points,evaluated,d1_count\n";
  }

  std::ostringstream shapes_md;
  shapes_md << "| shape | parameters | h | diagonal | max abs(k) h "
               "|\n|---|---|---|---|---|\n";
  std::vector<Row> rows;
  std::ostringstream table;
  std::string current_shape;
  for (const CloudSpec& spec : specs) {
    const BenchCloud c = makeBenchCloud(
        spec.shape, a.points, spec.noise_h, spec.exact, spec.outliers, a.seed);
    if (spec.shape != current_shape) {
      current_shape = spec.shape;
      double kmax = 0.0;
      for (const auto& p : c.synth.points)
        if (!p.outlier)
          kmax = std::max({kmax, std::abs(p.truth.k1), std::abs(p.truth.k2)});
      shapes_md << "| " << spec.shape << " | " << shapeParameters(c) << " | "
                << fmt(c.synth.spacing, 5) << " | " << fmt(c.synth.diagonal, 3) << " | "
                << fmt(kmax * c.synth.spacing, 3) << " |\n";
      table << "\n## " << spec.shape << "\n\n" << kTableHead << "\n";
    }
    std::cerr << "[" << spec.shape << " noise " << noiseLabel(spec.noise_h) << ", "
              << (spec.exact ? "exact" : "PCA") << " normals, outliers "
              << spec.outliers << "]\n";
    for (const BenchMethod& bm : methods) {
      // MLS and CGAL read positions only (the normal just orients their
      // result): an exact-normal row would repeat the PCA row.
      if (spec.exact && !bm.uses_normals)
        continue;
      if (bm.torus_only && spec.shape != "torus" && !a.all_rows)
        continue;
      const Row r = evaluate(bm, c);
      rows.push_back(r);
      const std::string line =
          markdownRow(r, bm.method.reports_values, bm.method.reports_direction);
      table << line << "\n";
      std::cerr << "  " << line << "  (" << fmt(r.seconds, 2) << " s)\n";
      if (csv)
        csv << csvRow(r, bm.method.reports_values, bm.method.reports_direction) << "\n";
    }
  }
  const double minutes =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start)
          .count() /
      60.0;
  md << shapes_md.str() << summaryTable(rows) << table.str() << "\nTotal run time "
     << fmt(minutes, 1) << " min.\n";
  std::cout << md.str();
  if (!a.md.empty()) {
    std::ofstream out(a.md);
    out << md.str();
  }
  return 0;
}

} // namespace

int
main(int argc, char** argv)
{
  Args a;
  if (!parseArgs(argc, argv, a)) {
    usage();
    return 2;
  }
  try {
    return a.selftest ? selftest(a) : run(a);
  } catch (const std::exception& e) {
    std::cerr << "curvature_accuracy: " << e.what() << "\n";
    return 1;
  }
}
