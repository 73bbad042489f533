// The shared L-BFGS driver (detail::minimizeLbfgs): the heap tuning of a large
// solve (locus::setLargeSolveHeapTuning) changes where Ceres' vectors live,
// never the result.
#include <locus/common/lbfgs.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <thread>
#include <vector>

namespace {

/// A separable non-quadratic energy, sum a_i d^4 / (1 + d^2), d = x_i - 1.
bool
separable(std::size_t n, const double* x, double* cost, double* gradient)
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

locus::detail::LbfgsResult
solve(std::size_t n, bool tuned, std::vector<double>& x)
{
  locus::setLargeSolveHeapTuning(tuned);
  locus::detail::LbfgsSettings settings;
  settings.max_iterations = 20;
  x.assign(n, 0.0);
  const locus::detail::LbfgsResult r = locus::detail::minimizeLbfgs(
      static_cast<int>(n),
      [n](const double* p, double* c, double* g) { return separable(n, p, c, g); },
      settings,
      x,
      {});
  locus::setLargeSolveHeapTuning(true);
  return r;
}

} // namespace

TEST(Lbfgs, HeapTuningKeepsTheResult)
{
  // 300k parameters (2.4 MB vectors: tuned) and 1000 (below the threshold).
  for (const std::size_t n : {std::size_t{300000}, std::size_t{1000}}) {
    std::vector<double> plain, tuned;
    const auto a = solve(n, false, plain);
    const auto b = solve(n, true, tuned);
    ASSERT_TRUE(a.usable && b.usable) << n;
    EXPECT_EQ(a.iterations, b.iterations) << n;
    EXPECT_LT(b.final_energy, 0.01 * b.initial_energy) << n;
    EXPECT_EQ(a.final_energy, b.final_energy) << n;
    ASSERT_EQ(plain.size(), tuned.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < n; ++i)
      differ += plain[i] != tuned[i];
    EXPECT_EQ(differ, 0u) << n;
  }
  // A second tuned solve after the first (thresholds restored in between).
  std::vector<double> again, first;
  solve(300000, true, first);
  solve(300000, true, again);
  EXPECT_EQ(first, again);
}

TEST(Lbfgs, ConcurrentTunedSolvesKeepTheResult)
{
  // Two large solves at once: the first to end must not end the other's
  // tuning in a way that changes anything but time.
  std::vector<double> alone, a, b;
  solve(300000, true, alone);
  std::thread other([&] { solve(300000, true, a); });
  solve(300000, true, b);
  other.join();
  EXPECT_EQ(a, alone);
  EXPECT_EQ(b, alone);
}
