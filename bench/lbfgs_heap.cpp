/// \file lbfgs_heap.cpp
/// \brief The shared L-BFGS driver (detail::minimizeLbfgs) on a large separable
/// energy with and without the heap tuning of a large solve
/// (locus::setLargeSolveHeapTuning), Google Benchmark: Ceres' own time per
/// iteration, apart from the energy. Items processed = parameters times
/// iterations; wall-clock. See bench/README.md.
#include <locus/common/lbfgs.h>

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstddef>
#include <vector>

namespace {

/// A separable, non-quadratic energy (sum a_i d^4 / (1 + d^2), d = x_i - 1)
/// with 97 curvature scales, so that L-BFGS runs its whole iteration cap; its
/// evaluation is a few nanoseconds per parameter, so the solver's own work
/// dominates.
bool
evaluate(std::size_t n, const double* x, double* cost, double* gradient)
{
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 1.0 + 0.5 * static_cast<double>(i % 97);
    const double d = x[i] - 1.0, d2 = d * d, q = 1.0 + d2;
    sum += a * d2 * d2 / q;
    if (gradient)
      gradient[i] = a * (4.0 * d2 * d / q - 2.0 * d2 * d2 * d / (q * q));
  }
  *cost = sum;
  return std::isfinite(sum);
}

void
BM_Lbfgs(benchmark::State& state)
{
  const auto n = static_cast<std::size_t>(state.range(0));
  const bool tuned = state.range(1) != 0;
  locus::setLargeSolveHeapTuning(tuned);
  locus::detail::LbfgsSettings settings; // the denoiser's: rank 20, 50 iterations
  settings.function_tolerance = 0.0;
  settings.gradient_tolerance = 0.0;
  settings.parameter_tolerance = 0.0;
  int iterations = 0;
  for (auto _ : state) {
    std::vector<double> x(n, 0.0);
    const locus::detail::LbfgsResult r = locus::detail::minimizeLbfgs(
        static_cast<int>(n),
        [n](const double* p, double* c, double* g) { return evaluate(n, p, c, g); },
        settings,
        x,
        {});
    iterations += r.iterations;
    benchmark::DoNotOptimize(x.data());
  }
  locus::setLargeSolveHeapTuning(true);
  state.SetItemsProcessed(static_cast<std::int64_t>(n) * iterations);
  state.counters["iterations"] = benchmark::Counter(static_cast<double>(iterations),
                                                    benchmark::Counter::kAvgIterations);
}

} // namespace

// 600k parameters: the denoiser on 200k points; 3M: on 1M points.
BENCHMARK(BM_Lbfgs)
    ->ArgNames({"parameters", "tuned"})
    ->Args({600000, 0})
    ->Args({600000, 1})
    ->Args({3000000, 0})
    ->Args({3000000, 1})
    ->Unit(benchmark::kSecond)
    ->UseRealTime()
    ->Iterations(1);

BENCHMARK_MAIN();
