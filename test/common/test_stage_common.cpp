// The code every stage shares: the median, the quantile, the quadric height,
// the option checks.
#include <locus/common/local_frame.h>
#include <locus/common/robust_statistics.h>
#include <locus/common/stage.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

TEST(RobustStatistics, MedianOfOddEvenAndNone)
{
  std::vector<double> odd{5, 1, 3}, even{4, 1, 3, 2}, none;
  EXPECT_DOUBLE_EQ(locus::detail::median(odd), 3.0);
  EXPECT_DOUBLE_EQ(locus::detail::median(even), 2.5); // the mean of 2 and 3
  EXPECT_DOUBLE_EQ(locus::detail::median(none), 0.0);
  std::vector<float> f{2.f, 8.f};
  EXPECT_FLOAT_EQ(locus::detail::median(f), 5.f);
}

TEST(RobustStatistics, QuantileIsTheRankFloorQn)
{
  std::vector<double> v{7, 0, 6, 1, 5, 2, 4, 3}; // 0 .. 7
  auto copy = v;
  EXPECT_DOUBLE_EQ(locus::detail::quantile(copy, 0.25), 2.0); // rank 8 / 4
  copy = v;
  EXPECT_DOUBLE_EQ(locus::detail::quantile(copy, 0.0), 0.0);
  copy = v;
  EXPECT_DOUBLE_EQ(locus::detail::quantile(copy, 1.0), 7.0); // clamped to n - 1
  std::vector<double> none;
  EXPECT_DOUBLE_EQ(locus::detail::quantile(none, 0.5), 0.0);
}

// On a sphere of radius r with outward normals (S = I / r), points of the
// sphere near the pole have height 0 to second order; off the sphere, their
// offset along the normal.
TEST(LocalFrame, QuadricHeightOnASphere)
{
  const double r = 2.0;
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d u, v;
  locus::detail::tangentBasis(n, u, v);
  EXPECT_NEAR(u.dot(n), 0.0, 1e-15);
  EXPECT_NEAR(v.dot(n), 0.0, 1e-15);
  EXPECT_NEAR(u.cross(v).dot(n), 1.0, 1e-15);
  for (const double a : {0.01, 0.05, 0.1}) {
    // The sphere through the origin with centre (0, 0, -r): z = sqrt(r^2 - a^2) - r.
    const Eigen::Vector3d d(a, 0.5 * a, std::sqrt(r * r - 1.25 * a * a) - r);
    const double height =
        locus::detail::quadricHeight<double>(d, n, u, v, 1 / r, 0, 1 / r);
    EXPECT_LT(std::abs(height), 0.2 * std::pow(1.25 * a * a, 2) / (r * r * r)) << a;
    const double flat = locus::detail::quadricHeight<double>(d, n, u, v, 0, 0, 0);
    EXPECT_NEAR(flat, d.z(), 1e-15); // no quadric: the plain offset
    EXPECT_GT(std::abs(flat), 100 * std::abs(height));
    // The sign flips the quadric with the normal.
    const double flipped = locus::detail::quadricHeight<double>(
        d, Eigen::Vector3d(-n), u, v, 1 / r, 0, 1 / r, -1.0);
    EXPECT_NEAR(flipped, -height, 1e-15);
  }
}

TEST(OptionCheck, NamesTheFirstBadOptionWithItsPrefix)
{
  locus::detail::OptionCheck check("Stage");
  check.positive("a", 1.0).nonNegative("b", 0.0).inRange("c", 0.5, 0.0, 1.0, true);
  EXPECT_TRUE(check.ok());
  std::string message = "untouched";
  EXPECT_TRUE(check.result(&message));
  EXPECT_TRUE(message.empty());
  const std::string outer = check.setPrefix("nested.");
  EXPECT_TRUE(outer.empty());
  check.positive("x", std::numeric_limits<double>::quiet_NaN());
  check.atLeast("y", 0, 1); // a second failure: the first one is kept
  check.setPrefix(outer);
  check.inRange("z", 1.0, 0.0, 1.0, true);
  EXPECT_FALSE(check.result(&message));
  EXPECT_EQ(message, "option nested.x = nan: must be finite and > 0");
  locus::detail::OptionCheck other("Stage");
  other.inRange("z", 1.0, 0.0, 1.0, true);
  EXPECT_EQ(other.message(), "option z = 1: must be in [0, 1)");
  other.fail("ignored: not the first");
  EXPECT_EQ(other.message(), "option z = 1: must be in [0, 1)");
}
