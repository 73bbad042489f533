/// \file curvature_speed.cpp
/// \brief Throughput of LOCUS RobustCurvatureEstimation (per option) and of
/// PCL PrincipalCurvaturesEstimation, Google Benchmark. Items processed =
/// points; wall-clock (UseRealTime) so that threads count. See bench/README.md.
#include "bench_common.h"

#include <locus/common/point_types.h>
#include <locus/features/robust_curvature_estimation.h>

#include <pcl/features/principal_curvatures.h>
#include <pcl/search/kdtree.h>

#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

using namespace locus_bench;

namespace {

/// Noise of the timed clouds, in h: typical of a scan, and IRLS iterates more
/// than on clean data.
constexpr double kNoiseH = 0.25;

/// The reference torus (R = 1, r = 0.4), PCA normals k = 16, seed 7, made once
/// per size.
const BenchCloud&
torus(std::size_t points)
{
  static std::map<std::size_t, std::unique_ptr<BenchCloud>> cache;
  auto& slot = cache[points];
  if (!slot)
    slot = std::make_unique<BenchCloud>(
        makeBenchCloud("torus", points, kNoiseH, false, 0.0, 7));
  return *slot;
}

void
locusBenchmark(benchmark::State& state,
               std::size_t points,
               int threads,
               const LocusConfig& config)
{
  const BenchCloud& c = torus(points);
  for (auto _ : state) {
    locus::RobustCurvatureEstimation<pcl::PointNormal,
                                     pcl::PointNormal,
                                     locus::PointCurvature>
        est(static_cast<unsigned int>(threads));
    est.setOptions(config.options);
    if (config.passes > 0)
      est.setPasses(config.passes);
    est.setInputCloud(c.cloud);
    est.setInputNormals(c.cloud);
    pcl::PointCloud<locus::PointCurvature> out;
    est.compute(out);
    benchmark::DoNotOptimize(out.points.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(points));
  state.counters["threads"] = threads;
}

void
pclBenchmark(benchmark::State& state, std::size_t points, int k)
{
  const BenchCloud& c = torus(points);
  for (auto _ : state) {
    pcl::PrincipalCurvaturesEstimation<pcl::PointNormal,
                                       pcl::PointNormal,
                                       pcl::PrincipalCurvatures>
        est;
    est.setInputCloud(c.cloud);
    est.setInputNormals(c.cloud);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
    est.setKSearch(k);
    pcl::PointCloud<pcl::PrincipalCurvatures> out;
    est.compute(out);
    benchmark::DoNotOptimize(out.points.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(points));
  state.counters["threads"] = 1;
}

void
registerAll()
{
  std::vector<std::pair<std::string, LocusConfig>> configs;
  configs.emplace_back("defaults", LocusConfig());
  LocusConfig paper;
  paper.passes = 1;
  paper.options.max_pairs = 1500;
  paper.options.tolerance = 1e-6;
  configs.emplace_back("paper(1pass,1500pairs,tol1e-6)", paper);
  LocusConfig fixed;
  fixed.options.select_scale = !fixed.options.select_scale;
  configs.emplace_back(fixed.options.select_scale ? "select_scale" : "fixed_region",
                       fixed);
  LocusConfig one_pass;
  one_pass.passes = 1;
  configs.emplace_back("passes=1", one_pass);
  LocusConfig two_row;
  two_row.options.sample_equation = locus::SampleEquation::TwoRowSymmetric;
  configs.emplace_back("two-row", two_row);
  LocusConfig all_pairs;
  all_pairs.options.max_pairs = 0;
  configs.emplace_back("max_pairs=0", all_pairs);

  const int max_threads = std::max(1, defaultThreads());
  std::vector<int> thread_counts{1};
  if (max_threads >= 2)
    thread_counts.push_back(2);

  for (std::size_t points : {std::size_t{20000}, std::size_t{200000}}) {
    const int iterations = points <= 20000 ? 3 : 1;
    for (const auto& [name, config] : configs)
      for (int threads : thread_counts) {
        const std::string id = "LOCUS/" + name + "/points:" + std::to_string(points) +
                               "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(id.c_str(),
                                     [points, threads, config](benchmark::State& s) {
                                       locusBenchmark(s, points, threads, config);
                                     })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime()
            ->Iterations(iterations);
      }
    for (int k : {16, 32}) {
      const std::string id = "PCL_PrincipalCurvatures/k=" + std::to_string(k) +
                             "/points:" + std::to_string(points) + "/threads:1";
      benchmark::RegisterBenchmark(
          id.c_str(), [points, k](benchmark::State& s) { pclBenchmark(s, points, k); })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->Iterations(iterations);
    }
  }
}

} // namespace

int
main(int argc, char** argv)
{
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv))
    return 1;
  benchmark::AddCustomContext("cloud",
                              "torus R=1 r=0.4, seed 7, noise 0.25h, PCA normals k=16");
  benchmark::AddCustomContext("hardware_threads",
                              std::to_string(std::thread::hardware_concurrency()));
  registerAll();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
