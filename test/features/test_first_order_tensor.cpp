// The first-order tensor model of RobustCurvatureEstimation (first_order):
// exact on a cubic height field, less bias on clean shapes with exact
// normals, rejected where it does not apply, deterministic.
#include "locus_test_support.h"

#include <locus/features/robust_curvature_core.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace locus_test;

namespace {

/// The height field z = (a x^2 + 2 b x y + c y^2) / 2 + (p x^3 + q x^2 y + r x
/// y^2 + s y^3) / 6: its shape operator at the origin is [[a, b], [b, c]]
/// (normal up), and it varies linearly around it.
struct CubicPatch
{
  double a{1.2}, b{-0.4}, c{-0.7};
  double p{6.0}, q{-3.0}, r{4.0}, s{2.5};

  Eigen::Vector3d point(double x, double y) const
  {
    const double z =
        0.5 * (a * x * x + 2 * b * x * y + c * y * y) +
        (p * x * x * x + q * x * x * y + r * x * y * y + s * y * y * y) / 6.0;
    return {x, y, z};
  }
  /// The unit normal (-f_x, -f_y, 1) / norm.
  Eigen::Vector3d normal(double x, double y) const
  {
    const double fx = a * x + b * y + (3 * p * x * x + 2 * q * x * y + r * y * y) / 6.0;
    const double fy = b * x + c * y + (q * x * x + 2 * r * x * y + 3 * s * y * y) / 6.0;
    return Eigen::Vector3d(-fx, -fy, 1.0).normalized();
  }
};

/// `count` points of the patch within `radius` of the origin and with x above
/// `-radius / 4` (a region cut by a scan's border, where the constant
/// tensor's bias does not cancel), the centre first, as region neighbours
/// relative to the centre.
std::vector<locus::detail::Neighbour>
patchRegion(const CubicPatch& f, std::size_t count, double radius)
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-radius, radius);
  std::vector<locus::detail::Neighbour> region;
  region.push_back({Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 0u});
  while (region.size() < count) {
    const double x = U(rng), y = U(rng);
    if (x * x + y * y > radius * radius || x < -0.25 * radius)
      continue;
    region.push_back(
        {f.point(x, y), f.normal(x, y), static_cast<std::uint32_t>(region.size())});
  }
  return region;
}

double
shapeError(const Eigen::Matrix<double, 3, 2>& G, const CubicPatch& f)
{
  Eigen::Matrix2d S = G.topRows<2>();
  S = 0.5 * (S + S.transpose());
  Eigen::Matrix2d truth;
  truth << f.a, f.b, f.b, f.c;
  // dn = S dp with the upward normal: the surface z = x^2 / 2 has dn_x = -dx.
  return (S + truth).norm() / truth.norm();
}

struct ShapeErrors
{
  double rel_rms;
  std::size_t estimated;
  double normal_deg; ///< mean angle of the corrected normals to the input's
};

ShapeErrors
runShape(const std::string& shape,
         double noise,
         bool first_order,
         double region,
         bool exact = true,
         double threshold = locus::RobustCurvatureOptions().first_order_threshold,
         std::size_t points = 20000)
{
  const auto synth = makeSynth(shape, points, noise, exact, 0.0, 7);
  CurvatureEstimator est(2);
  locus::RobustCurvatureOptions o;
  o.first_order = first_order;
  o.first_order_threshold = threshold;
  o.region_factor = region;
  o.output_corrected_normals = true;
  est.setOptions(o);
  const auto out = estimate(toPcl(synth), est);
  EXPECT_TRUE(est.getReport().success) << est.getReport().message;
  double angle = 0.0;
  std::size_t counted = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Eigen::Vector3d a = out[i].getNormalVector3fMap().cast<double>();
    if (!a.allFinite() || synth.points[i].truth.boundary)
      continue;
    angle += std::acos(std::min(1.0, a.normalized().dot(synth.points[i].normal)));
    ++counted;
  }
  return {score(synth, out).rel_rms,
          est.getReport().estimated,
          counted ? angle / double(counted) * 180.0 / M_PI : 0.0};
}

} // namespace

// On a cubic height field with exact normals the constant tensor is biased by
// the cubic terms over the region; the first-order model is exact but for
// the normals' own nonlinearity (second order in the radius).
TEST(FirstOrderTensor, NearlyExactOnACubicHeightField)
{
  const CubicPatch f;
  const double radius = 0.05;
  const auto region = patchRegion(f, 45, radius);
  locus::RobustCurvatureOptions opt;
  locus::detail::CurvatureWorkspace ws;
  const Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY(),
                        w = Eigen::Vector3d::UnitZ();
  const double h_i = radius / 3.0;
  locus::detail::buildSamples(
      region, region.size(), u, v, w, h_i, opt.geometric_floor, opt.max_pairs, ws);
  ASSERT_GT(ws.size(), 200u);
  locus::detail::FitResult fit =
      locus::detail::robustFit(Eigen::Matrix<double, 3, 2>::Zero(), opt, ws);
  ASSERT_TRUE(fit.ok);
  const double constant = shapeError(fit.G, f);
  locus::detail::FirstOrderTensor C;
  ASSERT_TRUE(locus::detail::firstOrderFit(opt, ws, fit, C));
  const double first = shapeError(fit.G, f);
  std::printf("[ measured ] cubic patch: constant tensor %.2e, first order %.2e\n",
              constant,
              first);
  EXPECT_GT(constant, 0.03);
  EXPECT_LT(first, 0.003);
  EXPECT_LT(first, 0.1 * constant);
  // The whole model: G the first two columns of C, the gradient the cubic
  // coefficients (the u row of the tensor at m is -(a + p m_u + q m_v / 3, b +
  // q m_u / 3 + r m_v / 3)), and its v row's last entry -(c + r m_u / 3 + s
  // m_v)'s coefficient of m_v).
  EXPECT_EQ(fit.G, (C.leftCols<2>()));
  EXPECT_NEAR(C(0, 2), -f.p, 0.02 * std::abs(f.p));
  EXPECT_NEAR(C(0, 3), -f.q / 3.0, 0.02 * std::abs(f.p));
  EXPECT_NEAR(C(0, 4), -f.q / 3.0, 0.02 * std::abs(f.p));
  EXPECT_NEAR(C(1, 5), -f.s, 0.02 * std::abs(f.p));
  // Most samples keep a weight (the trim drops the largest misfits).
  std::size_t kept = 0;
  for (std::size_t s = 0; s < ws.size(); ++s)
    kept += ws.w[s] > 0.0;
  EXPECT_GT(kept, ws.size() * 8 / 10);
}

// Too few samples, or midpoints on one line: no first-order fit, and the
// constant fit and its weights are left as they were.
TEST(FirstOrderTensor, DegenerateSamplesKeepTheConstantFit)
{
  const CubicPatch f;
  const locus::RobustCurvatureOptions opt;
  locus::detail::CurvatureWorkspace ws;
  // Every pair of `points` as samples in the patch's frame, unit weights.
  const auto samplesOf = [&](const std::vector<locus::detail::Neighbour>& points) {
    locus::detail::buildSamples(points,
                                points.size(),
                                Eigen::Vector3d::UnitX(),
                                Eigen::Vector3d::UnitY(),
                                Eigen::Vector3d::UnitZ(),
                                0.01,
                                opt.geometric_floor,
                                0,
                                ws);
    ws.w.assign(ws.size(), 1.0);
    ws.gm.assign(ws.size(), 1.0);
    ws.r.assign(ws.size(), 0.0);
  };
  std::vector<locus::detail::Neighbour> line;
  line.push_back({Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 0u});
  for (int k = 1; k <= 12; ++k) {
    // Points on one line through the centre: every dp and midpoint on it.
    const double x = 0.004 * k;
    line.push_back({f.point(x, 0.0), f.normal(x, 0.0), static_cast<std::uint32_t>(k)});
  }
  samplesOf(line);
  locus::detail::FitResult fit;
  fit.ok = true;
  fit.G.setConstant(0.5);
  const locus::detail::FitResult before = fit;
  locus::detail::FirstOrderTensor C;
  EXPECT_FALSE(locus::detail::firstOrderFit(opt, ws, fit, C));
  EXPECT_EQ(fit.G, before.G);
  for (std::size_t s = 0; s < ws.size(); ++s)
    EXPECT_EQ(ws.w[s], 1.0);
  // Fewer than 12 samples, spread over the plane (10 pairs of 5 points,
  // enough equations for the 6 unknowns of a row, too few to trust).
  samplesOf(patchRegion(f, 5, 0.05));
  ASSERT_EQ(ws.size(), 10u);
  EXPECT_FALSE(locus::detail::firstOrderFit(opt, ws, fit, C));
  EXPECT_EQ(fit.G, before.G);
}

// Clean shapes with exact normals: most of the region's bias goes (measured
// at 20k points: torus 0.0090 -> 0.0029; the default helicoid 0.0288 ->
// 0.0121 at 3 h_i and 0.0060 at 2 h_i with the first-order fit everywhere,
// under the clean target of 0.01).
TEST(FirstOrderTensor, LessBiasOnCleanShapesWithExactNormals)
{
  const auto torus_constant = runShape("torus", 0.0, false, 3.0);
  const auto torus_first = runShape("torus", 0.0, true, 3.0);
  std::printf(
      "[ measured ] torus clean exact normals: constant %.4f, first order %.4f\n",
      torus_constant.rel_rms,
      torus_first.rel_rms);
  EXPECT_LT(torus_first.rel_rms, 0.004);
  EXPECT_LT(torus_first.rel_rms, 0.4 * torus_constant.rel_rms);
  EXPECT_EQ(torus_first.estimated, torus_constant.estimated);
  // The corrected normals predict each neighbour's normal with the tensor at
  // the pair's midpoint: nearer the exact normals than the constant
  // tensor's.
  std::printf("[ measured ] torus corrected normals: constant %.4f deg, first order "
              "%.4f deg\n",
              torus_constant.normal_deg,
              torus_first.normal_deg);
  EXPECT_LT(torus_first.normal_deg, 0.5 * torus_constant.normal_deg);
  const auto helicoid = runShape("helicoid", 0.0, true, 2.0, true, 0.0);
  std::printf("[ measured ] default helicoid clean exact normals, first order at 2 "
              "h_i: %.4f (target 0.01)\n",
              helicoid.rel_rms);
  EXPECT_LT(helicoid.rel_rms, 0.008);
}

// Under noise with PCA normals the first-order fit everywhere is much worse
// (its extra unknowns fit the normals' errors); the significance test keeps
// the constant estimate there (measured, sphere at 0.25 h, 20k points:
// constant 0.163, everywhere 0.321, with the test 0.163).
TEST(FirstOrderTensor, SignificanceTestKeepsTheConstantFitUnderNoise)
{
  const double t = locus::RobustCurvatureOptions().first_order_threshold;
  const auto constant = runShape("sphere", 0.25, false, 3.0, false, t, 6000);
  const auto everywhere = runShape("sphere", 0.25, true, 3.0, false, 0.0, 6000);
  const auto tested = runShape("sphere", 0.25, true, 3.0, false, t, 6000);
  std::printf("[ measured ] sphere 0.25 h PCA normals: constant %.4f, first order "
              "everywhere %.4f, where significant %.4f\n",
              constant.rel_rms,
              everywhere.rel_rms,
              tested.rel_rms);
  EXPECT_GT(everywhere.rel_rms, 1.5 * constant.rel_rms);
  EXPECT_LT(tested.rel_rms, 1.02 * constant.rel_rms);
}

// The option needs the three-row equation and the fixed region: validate()
// names it otherwise, and nothing is computed.
TEST(FirstOrderTensor, RejectedWithTheTwoRowEquationOrSelectScale)
{
  auto cloud = toPcl(makeSynth("sphere", 500, 0.0, true));
  for (int variant = 0; variant < 2; ++variant) {
    locus::RobustCurvatureOptions o;
    o.first_order = true;
    if (variant == 0)
      o.sample_equation = locus::SampleEquation::TwoRowSymmetric;
    else
      o.select_scale = true;
    CurvatureEstimator est(1);
    est.setOptions(o);
    est.setInputCloud(cloud);
    est.setInputNormals(cloud);
    pcl::PointCloud<locus::PointCurvature> out;
    est.compute(out);
    expectRefused(est.getReport(), "first_order");
  }
}

// The same records for 1 and 2 threads, with noise and outliers.
TEST(FirstOrderTensor, ThreadCountDoesNotChangeResults)
{
  auto cloud = toPcl(makeSynth("torus", 4000, 0.25, false, 0.05));
  pcl::PointCloud<locus::PointCurvature> runs[2];
  for (unsigned t = 1; t <= 2; ++t) {
    CurvatureEstimator est(t);
    est.setFirstOrder(true);
    runs[t - 1] = estimate(cloud, est);
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    const auto& a = runs[0][i];
    const auto& b = runs[1][i];
    ASSERT_TRUE((std::isnan(a.k1) && std::isnan(b.k1)) || a.k1 == b.k1) << i;
    ASSERT_TRUE((std::isnan(a.k2) && std::isnan(b.k2)) || a.k2 == b.k2) << i;
    ASSERT_EQ(a.flags, b.flags) << i;
  }
}
