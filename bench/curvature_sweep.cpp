/// \file curvature_sweep.cpp
/// \brief The tool that chose RobustCurvatureEstimation's defaults: LOCUS
/// configurations given on the command line, on any synthetic shapes and
/// noise levels, beside CGAL degree 2 at k = 64 (curvature_sweep_cgal build)
/// in the same run. Prints a markdown table (relRMS, d1 error, points/s).
/// \details Usage:
///   curvature_sweep [--shapes a,b] [--noise 0.1,0.25] [--points N]
///                   [--threads N] [--exact] [--outliers F] [--seed S]
///                   [--config "name:key=value,key=value"]...
/// Keys: passes, region, pairs, tolerance, iterations, equation (three|two),
/// trim, candidates, floor (geometric_floor), select (0|1), first (0|1:
/// first_order), scale_min,
/// scale_max, scale_count, scale_threshold, scale_floor, scale_passes,
/// inflation. See bench/README.md.
#include "bench_common.h"
#ifdef LOCUS_BENCH_HAVE_CGAL
#include "cgal_jet_fitting.h"
#endif

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

using namespace locus_bench;

namespace {

std::vector<std::string>
split(const std::string& s, char sep)
{
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep))
    if (!item.empty())
      out.push_back(item);
  return out;
}

bool
applyKey(LocusConfig& c, const std::string& key, const std::string& value)
{
  const double v = std::atof(value.c_str());
  auto& o = c.options;
  if (key == "passes")
    c.passes = static_cast<int>(v);
  else if (key == "region")
    o.region_factor = v;
  else if (key == "pairs")
    o.max_pairs = static_cast<std::size_t>(v);
  else if (key == "tolerance")
    o.tolerance = v;
  else if (key == "iterations")
    o.max_iterations = static_cast<int>(v);
  else if (key == "equation")
    o.sample_equation = value == "two" ? locus::SampleEquation::TwoRowSymmetric
                                       : locus::SampleEquation::ThreeRow;
  else if (key == "trim")
    o.trim = v;
  else if (key == "candidates")
    o.candidates = static_cast<int>(v);
  else if (key == "floor")
    o.geometric_floor = v;
  else if (key == "warm")
    o.warm_start = v != 0.0;
  else if (key == "select")
    o.select_scale = v != 0.0;
  else if (key == "first")
    o.first_order = v != 0.0;
  else if (key == "first_t")
    o.first_order_threshold = v;
  else if (key == "scale_min")
    o.scale_min_factor = v;
  else if (key == "scale_max")
    o.scale_max_factor = v;
  else if (key == "scale_count")
    o.scale_count = static_cast<int>(v);
  else if (key == "scale_threshold")
    o.scale_threshold = v;
  else if (key == "scale_floor")
    o.scale_difference_floor = v;
  else if (key == "scale_passes")
    o.scale_select_passes = static_cast<int>(v);
  else if (key == "inflation")
    o.covariance_inflation = v;
  else
    return false;
  return true;
}

struct Named
{
  std::string name;
  LocusConfig config;
};

} // namespace

int
main(int argc, char** argv)
{
  std::vector<std::string> shapes{"torus"};
  std::vector<double> noises{0.1, 0.25, 0.5, 1.0};
  std::size_t points = 20000;
  int threads = defaultThreads();
  bool exact = false;
  double outliers = 0.0;
  std::uint64_t seed = 7;
  std::vector<Named> configs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_next = i + 1 < argc;
    if (a == "--shapes" && has_next)
      shapes = split(argv[++i], ',');
    else if (a == "--noise" && has_next) {
      noises.clear();
      for (const auto& s : split(argv[++i], ','))
        noises.push_back(std::atof(s.c_str()));
    } else if (a == "--points" && has_next)
      points = static_cast<std::size_t>(std::atol(argv[++i]));
    else if (a == "--threads" && has_next)
      threads = std::atoi(argv[++i]);
    else if (a == "--exact")
      exact = true;
    else if (a == "--outliers" && has_next)
      outliers = std::atof(argv[++i]);
    else if (a == "--seed" && has_next)
      seed = static_cast<std::uint64_t>(std::atoll(argv[++i]));
    else if (a == "--config" && has_next) {
      const std::string spec = argv[++i];
      const auto colon = spec.find(':');
      Named n;
      n.name = spec.substr(0, colon);
      if (colon != std::string::npos)
        for (const auto& kv : split(spec.substr(colon + 1), ',')) {
          const auto eq = kv.find('=');
          if (eq == std::string::npos ||
              !applyKey(n.config, kv.substr(0, eq), kv.substr(eq + 1))) {
            std::cerr << "curvature_sweep: bad option " << kv << "\n";
            return 2;
          }
        }
      configs.push_back(n);
    } else {
      std::cerr << "usage: curvature_sweep [--shapes a,b] [--noise 0.1,0.25] "
                   "[--points N] [--threads N] [--exact] [--outliers F] [--seed S] "
                   "[--config name:key=value,...]...\n";
      return 2;
    }
  }
  if (configs.empty())
    configs.push_back({"defaults", LocusConfig()});
  std::printf("| shape | noise | method | relRMS | d1 (deg) | valid | points/s | "
              "points per CPU s | IRLS iterations | region points |\n"
              "|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& shape : shapes)
    for (double noise : noises) {
      const BenchCloud c = makeBenchCloud(shape, points, noise, exact, outliers, seed);
      // CPU time as well as wall clock: on a shared machine the CPU rate is
      // the steadier figure.
      auto timed = [](const auto& run) {
        const std::clock_t start = std::clock();
        MethodOutput out = run();
        const double cpu = static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
        return std::make_pair(out, cpu);
      };
      auto row = [&](const std::string& name,
                     const std::pair<MethodOutput, double>& oc) {
        const MethodOutput& out = oc.first;
        const auto e = score(c, out);
        std::printf(
            "| %s | %s | %s | %.4f | %.2f | %.3f | %.0f | %.0f | %.1f | %.1f |\n",
            shape.c_str(),
            noiseLabel(noise).c_str(),
            name.c_str(),
            e.rel_rms,
            e.d1_error_deg,
            e.valid_fraction,
            out.seconds > 0 ? static_cast<double>(c.cloud->size()) / out.seconds : 0.0,
            oc.second > 0 ? static_cast<double>(c.cloud->size()) / oc.second : 0.0,
            out.mean_iterations,
            out.mean_region);
        std::fflush(stdout);
      };
#ifdef LOCUS_BENCH_HAVE_CGAL
      if (!exact)
        row("CGAL d2 k64", timed([&] { return runCgalJetFitting(c, 2, 64, threads); }));
#endif
      for (const auto& n : configs)
        row(n.name, timed([&] { return runLocus(c, n.config, threads); }));
    }
  return 0;
}
