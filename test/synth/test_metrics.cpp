/// \file test_metrics.cpp
/// \brief curvatureErrors, outlierScores, rmsDistance and lineAngleDegrees on
/// cases with known answers.
#include <locus/synth/metrics.h>
#include <locus/synth/shapes.h>

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

using locus::synth::CurvatureErrors;
using locus::synth::curvatureErrors;
using locus::synth::CurvatureEstimate;
using locus::synth::lineAngleDegrees;
using locus::synth::makeShape;
using locus::synth::outlierScores;
using locus::synth::OutlierScores;
using locus::synth::Random;
using locus::synth::rmsDistance;
using locus::synth::SurfacePoint;

namespace {

std::vector<SurfacePoint>
torusTruth(int n)
{
  const auto torus = makeShape("torus", {});
  Random rng(3);
  std::vector<SurfacePoint> truth;
  for (int i = 0; i < n; ++i)
    truth.push_back(torus->sample(rng));
  return truth;
}

std::vector<CurvatureEstimate>
perfect(const std::vector<SurfacePoint>& truth)
{
  std::vector<CurvatureEstimate> e;
  for (const SurfacePoint& t : truth)
    e.push_back({t.k1, t.k2, t.d1});
  return e;
}

} // namespace

TEST(Metrics, LineAngle)
{
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  EXPECT_NEAR(lineAngleDegrees(x, x), 0.0, 1e-12);
  EXPECT_NEAR(lineAngleDegrees(x, -3.0 * x), 0.0, 1e-12);
  EXPECT_NEAR(lineAngleDegrees(x, Eigen::Vector3d::UnitY()), 90.0, 1e-12);
  EXPECT_NEAR(lineAngleDegrees(x, Eigen::Vector3d(1.0, 1.0, 0.0)), 45.0, 1e-12);
  EXPECT_NEAR(lineAngleDegrees(x, Eigen::Vector3d(-1.0, 1.0, 0.0)), 45.0, 1e-12);
  EXPECT_NEAR(
      lineAngleDegrees(x, Eigen::Vector3d(1.0, 1e-9, 0.0)), 1e-9 * 180.0 / M_PI, 1e-15);
  EXPECT_TRUE(std::isnan(lineAngleDegrees(x, Eigen::Vector3d::Zero())));
}

TEST(Metrics, PerfectEstimate)
{
  const auto truth = torusTruth(1000);
  const CurvatureErrors e = curvatureErrors(truth, perfect(truth));
  EXPECT_EQ(e.rel_rms, 0.0);
  EXPECT_NEAR(e.d1_error_deg, 0.0, 1e-6);
  EXPECT_EQ(e.valid_fraction, 1.0);
  EXPECT_EQ(e.evaluated, 1000u);
  EXPECT_EQ(e.valid, 1000u);
  EXPECT_EQ(e.d1_count, 1000u); // the torus is anisotropic everywhere
}

TEST(Metrics, RotatedDirections)
{
  const auto truth = torusTruth(500);
  auto estimate = perfect(truth);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const double angle = (i % 2 == 0 ? 10.0 : -10.0) * M_PI / 180.0;
    estimate[i].d1 = Eigen::AngleAxisd(angle, truth[i].normal) * truth[i].d1;
    if (i % 3 == 0)
      estimate[i].d1 *= -2.5; // sign and length do not matter
  }
  EXPECT_NEAR(curvatureErrors(truth, estimate).d1_error_deg, 10.0, 1e-9);
  // Beyond 90 degrees the line angle folds back: 170 degrees is 10.
  for (std::size_t i = 0; i < truth.size(); ++i)
    estimate[i].d1 =
        Eigen::AngleAxisd(170.0 * M_PI / 180.0, truth[i].normal) * truth[i].d1;
  EXPECT_NEAR(curvatureErrors(truth, estimate).d1_error_deg, 10.0, 1e-9);
}

TEST(Metrics, ScaledCurvatures)
{
  const auto truth = torusTruth(500);
  for (const double s : {0.1, -0.2, 0.5}) {
    auto estimate = perfect(truth);
    for (auto& e : estimate) {
      e.k1 *= 1.0 + s;
      e.k2 *= 1.0 + s;
    }
    EXPECT_NEAR(curvatureErrors(truth, estimate).rel_rms, std::abs(s), 1e-12);
  }
  // Hand-made: truth (1, 0) and (2, 1), estimates (1, 1) and (2, 1):
  // sqrt(1 / (1 + 5)).
  std::vector<SurfacePoint> t(2);
  t[0].k1 = 1.0;
  t[0].k2 = 0.0;
  t[1].k1 = 2.0;
  t[1].k2 = 1.0;
  const std::vector<CurvatureEstimate> e = {{1.0, 1.0, t[0].d1}, {2.0, 1.0, t[1].d1}};
  EXPECT_NEAR(curvatureErrors(t, e).rel_rms, std::sqrt(1.0 / 6.0), 1e-15);
}

TEST(Metrics, InvalidEstimatesAndMask)
{
  const auto truth = torusTruth(400);
  auto estimate = perfect(truth);
  for (std::size_t i = 0; i < truth.size(); i += 4)
    estimate[i].k1 = std::nan("");
  for (std::size_t i = 1; i < truth.size(); i += 4)
    estimate[i].d1 = Eigen::Vector3d::Zero(); // invalid for d1 only
  for (std::size_t i = 2; i < truth.size(); i += 8)
    estimate[i].k2 = std::numeric_limits<double>::infinity();
  CurvatureErrors e = curvatureErrors(truth, estimate);
  EXPECT_EQ(e.evaluated, 400u);
  EXPECT_EQ(e.valid, 400u - 100u - 50u);
  EXPECT_NEAR(e.valid_fraction, 250.0 / 400.0, 1e-15);
  EXPECT_EQ(e.rel_rms, 0.0);
  EXPECT_EQ(e.d1_count, 250u - 100u);
  // The mask selects points; outlier truth (NaN) is skipped.
  std::vector<bool> mask(truth.size(), false);
  for (std::size_t i = 0; i < truth.size(); i += 2)
    mask[i] = true;
  auto with_outlier = truth;
  with_outlier[2].k1 = with_outlier[2].k2 = std::nan("");
  e = curvatureErrors(with_outlier, perfect(truth), mask);
  EXPECT_EQ(e.evaluated, 199u);
  EXPECT_EQ(e.valid, 199u);
  EXPECT_THROW(curvatureErrors(truth, std::vector<CurvatureEstimate>(3)),
               std::invalid_argument);
  EXPECT_THROW(curvatureErrors(truth, estimate, std::vector<bool>(3, true)),
               std::invalid_argument);
  // Nothing valid: rel_rms is NaN, not a perfect 0.
  for (auto& x : estimate)
    x.k1 = std::nan("");
  e = curvatureErrors(truth, estimate);
  EXPECT_EQ(e.valid_fraction, 0.0);
  EXPECT_TRUE(std::isnan(e.rel_rms));
}

TEST(Metrics, AnisotropyRule)
{
  // Umbilic (sphere) points are not scored for d1; cylinder points are.
  std::vector<SurfacePoint> truth(4);
  truth[0].k1 = truth[0].k2 = 1.0;       // umbilic
  truth[1].k1 = 1.0, truth[1].k2 = 0.95; // 0.05 < 0.1: skipped
  truth[2].k1 = 2.0, truth[2].k2 = 0.0;  // scored
  truth[3].k1 = truth[3].k2 = 0.0;       // flat: skipped
  std::vector<CurvatureEstimate> estimate = perfect(truth);
  for (auto& e : estimate)
    e.d1 = Eigen::Vector3d::UnitY(); // truth d1 = x: 90 degrees
  const CurvatureErrors e = curvatureErrors(truth, estimate);
  EXPECT_EQ(e.d1_count, 1u);
  EXPECT_NEAR(e.d1_error_deg, 90.0, 1e-12);
  truth.resize(1);
  estimate.resize(1);
  EXPECT_TRUE(std::isnan(curvatureErrors(truth, estimate).d1_error_deg));
}

TEST(Metrics, OutlierScoresHandMade)
{
  // 0-3 inliers, 4-9 outliers; 8 and 9 lie near the surface (ignored).
  const std::vector<bool> is_outlier = {
      false, false, false, false, true, true, true, true, true, true};
  const std::vector<bool> removed = {
      true, false, false, false, true, true, true, false, true, false};
  const std::vector<double> distance = {
      0.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.2, 0.3, 0.05, 0.01};
  const OutlierScores s = outlierScores(removed, is_outlier, distance, 0.1);
  EXPECT_EQ(s.true_positives, 3u);
  EXPECT_EQ(s.false_positives, 1u);
  EXPECT_EQ(s.false_negatives, 1u);
  EXPECT_EQ(s.ignored, 2u);
  EXPECT_DOUBLE_EQ(s.precision, 0.75);
  EXPECT_DOUBLE_EQ(s.recall, 0.75);
  EXPECT_DOUBLE_EQ(s.f1, 0.75);

  // Precision 1 with no removals, recall 1 with no outliers.
  const OutlierScores none = outlierScores(std::vector<bool>(4, false),
                                           std::vector<bool>(4, false),
                                           std::vector<double>(4, 0.0),
                                           0.1);
  EXPECT_EQ(none.precision, 1.0);
  EXPECT_EQ(none.recall, 1.0);
  EXPECT_EQ(none.f1, 1.0);
  // Removing only inliers and keeping every outlier: F1 = 0.
  const OutlierScores wrong =
      outlierScores({true, false}, {false, true}, {0.0, 1.0}, 0.1);
  EXPECT_EQ(wrong.precision, 0.0);
  EXPECT_EQ(wrong.recall, 0.0);
  EXPECT_EQ(wrong.f1, 0.0);
  // Precision 1/2, recall 1: F1 = 2/3.
  const OutlierScores half =
      outlierScores({true, true}, {false, true}, {0.0, 1.0}, 0.1);
  EXPECT_NEAR(half.f1, 2.0 / 3.0, 1e-15);
  EXPECT_THROW(outlierScores({true}, {true, false}, {0.0, 0.0}, 0.1),
               std::invalid_argument);
}

TEST(Metrics, RmsDistance)
{
  const auto sphere = makeShape("sphere", {});
  std::vector<Eigen::Vector3d> positions;
  Random rng(9);
  for (int i = 0; i < 1000; ++i)
    positions.push_back((i % 2 == 0 ? 1.1 : 0.9) * rng.unitVector());
  EXPECT_NEAR(rmsDistance(*sphere, positions), 0.1, 1e-12);
  EXPECT_EQ(rmsDistance(*sphere, {}), 0.0);
  const auto cube = makeShape("cube", {});
  EXPECT_NEAR(rmsDistance(*cube,
                          {Eigen::Vector3d(0.5, 0.5, 0.5 + 0.3),
                           Eigen::Vector3d(0.8, 0.9, 0.5)}),
              std::sqrt((0.09 + 0.25) / 2.0),
              1e-12);
}
