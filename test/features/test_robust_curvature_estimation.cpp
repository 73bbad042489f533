// RobustCurvatureEstimation on analytic shapes with exact answers,
// invariances, the PCL output type and bad input.
#include "locus_test_support.h"

#include <locus/common/spacing.h>

#include <pcl/common/transforms.h>
#include <pcl/features/principal_curvatures.h>
#include <pcl/search/kdtree.h>

#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

using namespace locus_test;
using locus::FLAG_BOUNDARY;
using locus::FLAG_NOT_ESTIMATED;
using locus::FLAG_UMBILIC;
using PointCloudOut = pcl::PointCloud<locus::PointCurvature>;

namespace {

struct ShapeRun
{
  locus::synth::SynthCloud synth;
  PointCloudOut out;
  locus::CurvatureModel::ConstPtr model;
};

ShapeRun
runShape(const std::string& shape,
         std::size_t n,
         double noise,
         bool exact,
         const std::map<std::string, double>& params = {},
         double outliers = 0.0)
{
  ShapeRun r;
  r.synth = makeSynth(shape, n, noise, exact, outliers, 7, params);
  CurvatureEstimator est;
  r.out = estimate(toPcl(r.synth), est);
  r.model = est.getModel();
  return r;
}

/// Fraction of interior points (not near a rim) with the flag.
double
flagFraction(const ShapeRun& r, std::uint32_t flag)
{
  std::size_t n = 0, f = 0;
  for (std::size_t i = 0; i < r.out.size(); ++i) {
    if (r.synth.points[i].truth.boundary || r.synth.points[i].outlier)
      continue;
    ++n;
    f += (r.out[i].flags & flag) ? 1 : 0;
  }
  return n ? static_cast<double>(f) / static_cast<double>(n) : 0.0;
}

} // namespace

TEST(RobustCurvatureEstimation, SphereExactNormals)
{
  const ShapeRun r = runShape("sphere", 20000, 0.0, true);
  const auto e = score(r.synth, r.out);
  EXPECT_LT(e.rel_rms, 0.01);
  EXPECT_DOUBLE_EQ(e.valid_fraction, 1.0);
  for (const auto& p : r.out) {
    EXPECT_NEAR(p.k1, 1.0, 0.01);
    EXPECT_NEAR(p.k2, 1.0, 0.01);
    EXPECT_GE(p.k1, p.k2);
  }
  EXPECT_GT(flagFraction(r, FLAG_UMBILIC), 0.999);
  EXPECT_LT(flagFraction(r, FLAG_BOUNDARY), 0.005); // closed: hardly any boundary
  EXPECT_TRUE(r.out.is_dense);
}

TEST(RobustCurvatureEstimation, CylinderExactNormals)
{
  const ShapeRun r = runShape("cylinder", 20000, 0.0, true);
  const auto e = score(r.synth, r.out);
  EXPECT_LT(e.rel_rms, 0.01);
  EXPECT_LT(e.d1_error_deg, 1.0);
  std::size_t rim = 0, rim_flagged = 0, interior_flagged = 0, interior = 0;
  for (std::size_t i = 0; i < r.out.size(); ++i) {
    const auto& p = r.out[i];
    const double z = r.synth.points[i].truth.position.z();
    const bool at_rim = std::abs(std::abs(z) - 1.0) < 0.5 * r.synth.spacing;
    const bool far_from_rim = std::abs(std::abs(z) - 1.0) > 8 * r.synth.spacing;
    if (at_rim) {
      ++rim;
      rim_flagged += (p.flags & FLAG_BOUNDARY) ? 1 : 0;
    }
    if (far_from_rim) {
      ++interior;
      interior_flagged += (p.flags & FLAG_BOUNDARY) ? 1 : 0;
      EXPECT_NEAR(p.k1, 2.0, 0.02);
      EXPECT_NEAR(p.k2, 0.0, 0.02);
      // d2 along the axis.
      EXPECT_GT(std::abs(p.d2_z), 0.999);
      EXPECT_FALSE(p.flags & FLAG_UMBILIC);
    }
  }
  ASSERT_GT(rim, 50u);
  EXPECT_GT(static_cast<double>(rim_flagged) / static_cast<double>(rim), 0.9);
  EXPECT_LT(static_cast<double>(interior_flagged) / static_cast<double>(interior),
            0.005);
  // Rim points are estimated from the sectors they have.
  EXPECT_TRUE(r.out.is_dense);
}

TEST(RobustCurvatureEstimation, TorusExactNormals)
{
  const ShapeRun r = runShape("torus", 20000, 0.0, true);
  const auto e = score(r.synth, r.out);
  EXPECT_LT(e.rel_rms, 0.01);
  EXPECT_LT(e.d1_error_deg, 0.5);
  EXPECT_LT(flagFraction(r, FLAG_UMBILIC), 0.001);
  // k1 = 1/r along the meridians everywhere.
  double worst = 0.0;
  for (const auto& p : r.out)
    worst = std::max(worst, std::abs(p.k1 - 2.5) / 2.5);
  EXPECT_LT(worst, 0.05);
}

TEST(RobustCurvatureEstimation, SaddleSigns)
{
  const ShapeRun r = runShape("saddle", 20000, 0.0, true);
  const auto e = score(r.synth, r.out);
  EXPECT_LT(e.rel_rms, 0.01);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < r.out.size(); ++i) {
    if (r.synth.points[i].truth.boundary)
      continue;
    EXPECT_GT(r.out[i].k1, 0.f);
    EXPECT_LT(r.out[i].k2, 0.f);
    ++checked;
  }
  EXPECT_GT(checked, 15000u);
}

TEST(RobustCurvatureEstimation, HelicoidIsMinimal)
{
  // Pitch 0.8: the error of the pair fit grows with the relative curvature
  // gradient times the region size (the region's random asymmetry does not
  // cancel the linear variation of S). Measured relRMS at 20k points: pitch
  // 0.2 (the synth default, k up to 5 = 1 / (19 h)) 0.027, 0.5 0.0106, 0.8
  // 0.0076.
  const ShapeRun r = runShape("helicoid", 20000, 0.0, true, {{"c", 0.8}});
  const auto e = score(r.synth, r.out);
  EXPECT_LT(e.rel_rms, 0.01);
  double mean_sum = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < r.out.size(); ++i) {
    if (r.synth.points[i].truth.boundary)
      continue;
    mean_sum += std::abs(r.out[i].k1 + r.out[i].k2);
    scale += std::abs(r.out[i].k1) + std::abs(r.out[i].k2);
  }
  EXPECT_LT(mean_sum / scale, 0.01); // k1 = -k2
}

// The synth default helicoid (pitch 0.2, k up to 5 = 1 / (19 h) at 20k
// points), which HelicoidIsMinimal avoids: KNOWN GAP, its clean error is above
// docs/quality.md's target for clean data with exact normals (relRMS 0.01).
// Measured relRMS 0.0288; the bound (18% above) guards that figure, not the
// target.
TEST(RobustCurvatureEstimation, DefaultHelicoidKnownGap)
{
  const ShapeRun r = runShape("helicoid", 20000, 0.0, true);
  ASSERT_DOUBLE_EQ(r.synth.parameters.at("c"), 0.2);
  const auto e = score(r.synth, r.out);
  std::printf("[ measured ] default helicoid 20k, exact normals: relRMS %.4f (target "
              "0.01)\n",
              e.rel_rms);
  EXPECT_LT(e.rel_rms, 0.034);
  EXPECT_DOUBLE_EQ(e.valid_fraction, 1.0);
}

TEST(RobustCurvatureEstimation, PlaneIsFlatAndUmbilic)
{
  const ShapeRun r = runShape("plane", 20000, 0.0, true);
  const double h = r.synth.spacing;
  for (const auto& p : r.out) {
    EXPECT_LT(std::abs(p.k1), 1e-3 / h);
    EXPECT_LT(std::abs(p.k2), 1e-3 / h);
  }
  EXPECT_GT(flagFraction(r, FLAG_UMBILIC), 0.999);
}

TEST(RobustCurvatureEstimation, TorusWithPcaNormals)
{
  // Measured relRMS (defaults, two passes): 0.0322, 0.0753, 0.1283 at 0,
  // 0.25 h, 0.5 h; bounds about 20% above (were 0.085, 0.21, 0.36: the
  // literal prototype's 0.073, 0.189, 0.330 of ALGORITHM.md).
  const double bound[] = {0.039, 0.09, 0.155};
  const double noise[] = {0.0, 0.25, 0.5};
  for (int k = 0; k < 3; ++k) {
    const ShapeRun r = runShape("torus", 20000, noise[k], false);
    const auto e = score(r.synth, r.out);
    std::printf("[ measured ] torus 20k, PCA normals, noise %.2f h: relRMS %.4f\n",
                noise[k],
                e.rel_rms);
    EXPECT_LT(e.rel_rms, bound[k]) << "noise " << noise[k];
    EXPECT_DOUBLE_EQ(e.valid_fraction, 1.0);
  }
}

TEST(RobustCurvatureEstimation, UniformOutliersBarelyMatter)
{
  const ShapeRun clean = runShape("torus", 20000, 0.25, false);
  const ShapeRun dirty = runShape("torus", 20000, 0.25, false, {}, 0.05);
  const double e0 = score(clean.synth, clean.out).rel_rms;
  const double e1 = score(dirty.synth, dirty.out).rel_rms;
  std::printf("[ measured ] torus 20k, 0.25 h: relRMS %.4f clean, %.4f with 5%% "
              "outliers (%.3fx)\n",
              e0,
              e1,
              e1 / e0);
  // Target 1.25x (docs/quality.md); measured 1.007x (0.0753 -> 0.0759).
  EXPECT_LT(e1, 1.2 * e0) << e0 << " -> " << e1;
}

TEST(RobustCurvatureEstimation, InwardNormalsFlipSigns)
{
  auto s = makeSynth("ellipsoid", 5000, 0.0, true);
  auto out_cloud = toPcl(s);
  auto in_cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*out_cloud);
  for (auto& p : in_cloud->points)
    p.getNormalVector3fMap() *= -1.f;
  CurvatureEstimator a, b;
  const auto ra = estimate(out_cloud, a);
  const auto rb = estimate(in_cloud, b);
  for (std::size_t i = 0; i < ra.size(); ++i) {
    EXPECT_NEAR(rb[i].k1, -ra[i].k2, 1e-3 + 1e-3 * std::abs(ra[i].k2));
    EXPECT_NEAR(rb[i].k2, -ra[i].k1, 1e-3 + 1e-3 * std::abs(ra[i].k1));
    EXPECT_EQ(rb[i].flags & FLAG_UMBILIC, ra[i].flags & FLAG_UMBILIC) << i;
  }
}

TEST(RobustCurvatureEstimation, Invariances)
{
  // Per-point results may move a little where a neighbour sits on the edge of
  // a sector or of the operating region (float32 coordinates far from the
  // origin, rotated); the estimate as a whole must not.
  const auto s = makeSynth("torus", 5000, 0.25, false);
  auto base = toPcl(s);
  CurvatureEstimator est;
  const auto ref = estimate(base, est);
  const double ref_error = score(s, ref).rel_rms;
  const auto compare = [&](const PointCloudOut& o, double scale, const char* what) {
    std::vector<double> diff;
    double mean_k = 0.0;
    PointCloudOut scaled = o;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      scaled[i].k1 = static_cast<float>(o[i].k1 * scale);
      scaled[i].k2 = static_cast<float>(o[i].k2 * scale);
      diff.push_back(std::abs(scaled[i].k1 - ref[i].k1) +
                     std::abs(scaled[i].k2 - ref[i].k2));
      mean_k += std::abs(ref[i].k1) + std::abs(ref[i].k2);
    }
    mean_k /= static_cast<double>(ref.size());
    std::sort(diff.begin(), diff.end());
    EXPECT_LT(diff[diff.size() / 2] / mean_k, 1e-3) << what; // median: unchanged
    EXPECT_LT(diff[diff.size() * 95 / 100] / mean_k, 0.02) << what;
    EXPECT_NEAR(score(s, scaled).rel_rms, ref_error, 0.02 * ref_error) << what;
  };
  {
    // Far from the origin (float32 coordinates lose ~1e-4 there).
    auto far = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*base);
    for (auto& p : far->points)
      p.getVector3fMap() += Eigen::Vector3f(1000.f, -1000.f, 1000.f);
    CurvatureEstimator e2;
    compare(estimate(far, e2), 1.0, "translation");
  }
  {
    Eigen::Affine3f T = Eigen::Affine3f::Identity();
    T.rotate(Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()));
    auto rot = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    pcl::transformPointCloudWithNormals(*base, *rot, T);
    CurvatureEstimator e2;
    auto o = estimate(rot, e2);
    // Directions rotate with the cloud; curvatures do not change.
    const Eigen::Matrix3f R_inv = T.rotation().transpose();
    for (auto& p : o.points)
      p.getD1Vector3fMap() = R_inv * p.getD1Vector3fMap();
    compare(o, 1.0, "rotation");
    EXPECT_NEAR(score(s, o).d1_error_deg, score(s, ref).d1_error_deg, 0.2);
  }
  {
    auto big = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*base);
    for (auto& p : big->points)
      p.getVector3fMap() *= 10.f;
    CurvatureEstimator e2;
    compare(estimate(big, e2), 10.0, "scale"); // curvature scales by 1/s
  }
  {
    std::vector<std::size_t> perm(base->size());
    std::iota(perm.begin(), perm.end(), 0);
    std::mt19937 rng(42);
    std::shuffle(perm.begin(), perm.end(), rng);
    auto shuffled = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    for (auto i : perm)
      shuffled->push_back((*base)[i]);
    CurvatureEstimator e2;
    const auto o = estimate(shuffled, e2);
    PointCloudOut back(static_cast<std::uint32_t>(o.size()), 1);
    for (std::size_t k = 0; k < perm.size(); ++k)
      back[perm[k]] = o[k];
    compare(back, 1.0, "shuffle");
  }
}

TEST(RobustCurvatureEstimation, ThreadCountDoesNotChangeResults)
{
  auto cloud = toPcl(makeSynth("torus", 5000, 0.5, false));
  CurvatureEstimator one(1), two(2);
  one.setPasses(2);
  two.setPasses(2);
  const auto a = estimate(cloud, one);
  const auto b = estimate(cloud, two);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(samePoint(a[i], b[i])) << i;
  }
  const auto& ma = *one.getModel();
  const auto& mb = *two.getModel();
  for (std::size_t i = 0; i < ma.size(); i += 97) {
    const auto wa = ma.regionWeights(i), wb = mb.regionWeights(i);
    ASSERT_EQ(wa.size(), wb.size());
    for (std::size_t k = 0; k < wa.size(); ++k)
      EXPECT_EQ(wa[k], wb[k]);
  }
}

TEST(RobustCurvatureEstimation, PrincipalCurvaturesDropIn)
{
  auto s = makeSynth("cylinder", 5000, 0.0, true);
  auto cloud = toPcl(s);
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto normals = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  for (const auto& p : cloud->points) {
    xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    normals->push_back(pcl::Normal(p.normal_x, p.normal_y, p.normal_z));
  }
  locus::RobustCurvatureEstimation<pcl::PointXYZ, pcl::Normal, pcl::PrincipalCurvatures>
      pc;
  pc.setInputCloud(xyz);
  pc.setInputNormals(normals);
  pcl::PointCloud<pcl::PrincipalCurvatures> out;
  pc.compute(out);
  CurvatureEstimator full;
  const auto ref = estimate(cloud, full);
  ASSERT_EQ(out.size(), ref.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    EXPECT_FLOAT_EQ(out[i].pc1, ref[i].k1);
    EXPECT_FLOAT_EQ(out[i].pc2, ref[i].k2);
    EXPECT_FLOAT_EQ(out[i].principal_curvature_x, ref[i].d1_x);
    EXPECT_FLOAT_EQ(out[i].principal_curvature_z, ref[i].d1_z);
  }
  EXPECT_EQ(pc.getClassName(), "RobustCurvatureEstimation");
}

TEST(RobustCurvatureEstimation, IndicesAndSearchParameters)
{
  auto cloud = toPcl(makeSynth("sphere", 3000, 0.0, true));
  CurvatureEstimator full;
  const auto ref = estimate(cloud, full);
  auto indices = std::make_shared<pcl::Indices>();
  for (int i = 0; i < 3000; i += 7)
    indices->push_back(i);
  CurvatureEstimator sub;
  sub.setIndices(indices);
  const auto part = estimate(cloud, sub);
  ASSERT_EQ(part.size(), indices->size());
  ASSERT_EQ(sub.getModel()->size(), indices->size());
  for (std::size_t k = 0; k < indices->size(); ++k)
    EXPECT_EQ(part[k].k1, ref[static_cast<std::size_t>((*indices)[k])].k1);
  // A radius search for the candidates works too.
  CurvatureEstimator radius;
  radius.setRadiusSearch(6.0 * locus::meanSpacing(*cloud));
  const auto r = estimate(cloud, radius);
  for (const auto& p : r.points)
    EXPECT_NEAR(p.k1, 1.0, 0.02);
  // Both set is PCL's error: no output, no crash.
  CurvatureEstimator both;
  both.setKSearch(10);
  both.setRadiusSearch(0.1);
  const auto none = estimate(cloud, both);
  EXPECT_TRUE(none.empty());
}

TEST(RobustCurvatureEstimation, ModelRows)
{
  auto cloud = toPcl(makeSynth("torus", 3000, 0.25, false));
  CurvatureEstimator est;
  const auto out = estimate(cloud, est);
  const auto model = est.getModel();
  ASSERT_TRUE(model);
  EXPECT_EQ(model->size(), cloud->size());
  EXPECT_TRUE(model->matches(*cloud));
  auto other = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*cloud);
  (*other)[10].x += 1e-3f;
  EXPECT_FALSE(model->matches(*other));
  for (std::size_t i = 0; i < model->size(); ++i) {
    const auto& rec = (*model)[i];
    ASSERT_TRUE(rec.estimated());
    EXPECT_LE(model->minimumNeighbourhood(i).size(), 6u);
    EXPECT_GE(model->minimumNeighbourhood(i).size(), 3u);
    const auto w = model->regionWeights(i);
    const double sum = std::accumulate(w.begin(), w.end(), 0.0);
    EXPECT_NEAR(sum, 1.0, 1e-4);
    EXPECT_EQ(model->regionIndices(i)[0], i); // the centre first
    EXPECT_GT(rec.h, 0.f);
    EXPECT_GE(rec.confidence, 0.f);
    EXPECT_LE(rec.confidence, 1.f);
    EXPECT_NEAR(rec.corrected_normal.norm(), 1.f, 1e-5);
    EXPECT_NEAR(rec.d1.dot(rec.w), 0.f, 1e-5);
  }
  EXPECT_GT(model->memoryBytes(), 0u);
}

TEST(RobustCurvatureEstimation, CorrectedNormalsAreBetterThanPca)
{
  const auto s = makeSynth("torus", 10000, 0.5, false);
  CurvatureEstimator est;
  const auto out = estimate(toPcl(s), est);
  double before = 0.0, after = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& t = s.points[i].truth.normal;
    before += std::acos(std::min(1.0, std::abs(s.points[i].normal.dot(t))));
    after += std::acos(std::min(
        1.0, std::abs((*est.getModel())[i].corrected_normal.cast<double>().dot(t))));
  }
  EXPECT_LT(after, before);
}

TEST(RobustCurvatureEstimation, ProgressAndCancel)
{
  auto cloud = toPcl(makeSynth("sphere", 3000, 0.0, true));
  CurvatureEstimator est(1);
  double last = -1.0;
  est.setProgressCallback([&](double f) {
    EXPECT_GE(f, last);
    last = f;
    return true;
  });
  estimate(cloud, est);
  EXPECT_DOUBLE_EQ(last, 1.0);
  EXPECT_FALSE(est.getReport().cancelled);
  CurvatureEstimator stop(1);
  stop.setProgressCallback([](double) { return false; });
  const auto out = estimate(cloud, stop);
  EXPECT_TRUE(stop.getReport().cancelled);
  EXPECT_FALSE(out.is_dense);
  EXPECT_TRUE(std::isnan(out[5].k1));
}

TEST(RobustCurvatureEstimation, BadInput)
{
  CurvatureEstimator est;
  // Empty.
  auto empty = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  EXPECT_TRUE(estimate(empty, est).empty());
  // NaN points and zero normals: NaN records, the rest fine.
  auto cloud = toPcl(makeSynth("sphere", 3000, 0.0, true));
  (*cloud)[3].x = std::numeric_limits<float>::quiet_NaN();
  (*cloud)[4].getNormalVector3fMap().setZero();
  (*cloud)[5].normal_y = std::numeric_limits<float>::infinity();
  auto out = estimate(cloud, est);
  EXPECT_FALSE(out.is_dense);
  for (int i : {3, 4, 5}) {
    EXPECT_TRUE(std::isnan(out[static_cast<std::size_t>(i)].k1)) << i;
    EXPECT_TRUE(out[static_cast<std::size_t>(i)].flags & FLAG_NOT_ESTIMATED) << i;
  }
  EXPECT_NEAR(out[6].k1, 1.0, 0.02);
  // Every point duplicated: still estimated.
  auto dup = toPcl(makeSynth("sphere", 2000, 0.0, true));
  const auto copy = *dup;
  *dup += copy;
  out = estimate(dup, est);
  std::size_t good = 0;
  for (const auto& p : out.points)
    good += std::abs(p.k1 - 1.0) < 0.05 ? 1 : 0;
  EXPECT_GT(good, out.size() * 99 / 100);
  // Collinear points: degenerate, NaN, no crash.
  auto line = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (int i = 0; i < 200; ++i) {
    pcl::PointNormal p;
    p.getVector3fMap() = Eigen::Vector3f(0.01f * i, 0.f, 0.f);
    p.getNormalVector3fMap() = Eigen::Vector3f::UnitZ();
    line->push_back(p);
  }
  out = estimate(line, est);
  ASSERT_EQ(out.size(), 200u);
  for (const auto& p : out.points)
    EXPECT_TRUE(p.flags & FLAG_NOT_ESTIMATED);
  // Fewer points than a neighbourhood.
  auto tiny = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (int i = 0; i < 3; ++i) {
    pcl::PointNormal p;
    p.getVector3fMap() = Eigen::Vector3f(0.1f * i, 0.05f * (i % 2), 0.f);
    p.getNormalVector3fMap() = Eigen::Vector3f::UnitZ();
    tiny->push_back(p);
  }
  out = estimate(tiny, est);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_FALSE(out.is_dense);
  // A single point.
  auto one = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  one->push_back((*tiny)[0]);
  out = estimate(one, est);
  EXPECT_FALSE(out.is_dense);
  // Invalid options are refused.
  CurvatureEstimator bad;
  bad.setRegionFactor(-1.0);
  EXPECT_TRUE(estimate(cloud, bad).empty());
  CurvatureEstimator negative_tolerance;
  negative_tolerance.setTolerance(-1.0);
  EXPECT_TRUE(estimate(cloud, negative_tolerance).empty());
  locus::RobustCurvatureOptions inverted;
  inverted.select_scale = true;
  inverted.scale_max_factor = 1.0; // below scale_min_factor
  CurvatureEstimator bad_scale;
  bad_scale.setOptions(inverted);
  EXPECT_TRUE(estimate(cloud, bad_scale).empty());
}

TEST(RobustCurvatureEstimation, TwoRowSampleEquation)
{
  // The symmetric two-row reduction is as exact where S is constant (sphere,
  // cylinder) and close to the paper's three rows elsewhere.
  for (const std::string shape : {"sphere", "cylinder", "torus"}) {
    const auto s = makeSynth(shape, 5000, 0.0, true);
    CurvatureEstimator three, two;
    two.setSampleEquation(locus::SampleEquation::TwoRowSymmetric);
    const double e3 = score(s, estimate(toPcl(s), three)).rel_rms;
    const double e2 = score(s, estimate(toPcl(s), two)).rel_rms;
    EXPECT_LT(e2, 1.5 * e3 + 1e-3) << shape << ": three-row " << e3;
  }
}

TEST(RobustCurvatureEstimation, SearchSurfaceAndSearchMethod)
{
  auto cloud = toPcl(makeSynth("ellipsoid", 4000, 0.0, true));
  // With a separate search surface one pass runs (the surface's corrected
  // normals are not computed): compare with one pass on the whole cloud.
  CurvatureEstimator full;
  full.setPasses(1);
  const auto ref = estimate(cloud, full);
  // Query a copy of every 10th point against the whole cloud as the surface.
  auto queries = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (std::size_t i = 0; i < cloud->size(); i += 10)
    queries->push_back((*cloud)[i]);
  CurvatureEstimator partial;
  partial.setInputCloud(queries);
  partial.setSearchSurface(cloud);
  partial.setInputNormals(cloud); // the normals are the surface's, as in PCL
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointNormal>>();
  partial.setSearchMethod(tree);
  PointCloudOut out;
  partial.compute(out);
  ASSERT_EQ(out.size(), queries->size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_FLOAT_EQ(out[k].k1, ref[10 * k].k1) << k;
    EXPECT_FLOAT_EQ(out[k].k2, ref[10 * k].k2) << k;
  }
}

TEST(RobustCurvatureEstimation, CorrectedNormalsOutput)
{
  auto cloud = toPcl(makeSynth("torus", 3000, 0.5, false));
  CurvatureEstimator keep, corrected;
  corrected.setOutputCorrectedNormals(true);
  const auto a = estimate(cloud, keep);
  const auto b = estimate(cloud, corrected);
  std::size_t changed = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    // The input normals are written unchanged by default.
    EXPECT_EQ(a[i].normal_x, (*cloud)[i].normal_x);
    const Eigen::Vector3f n = b[i].getNormalVector3fMap();
    EXPECT_NEAR(n.norm(), 1.f, 1e-5);
    EXPECT_NEAR(b[i].getD1Vector3fMap().dot(n), 0.f, 1e-5); // d1 stays tangent
    changed += (n - (*corrected.getModel())[i].corrected_normal).norm() < 1e-6f ? 1 : 0;
  }
  EXPECT_EQ(changed, a.size());
}

namespace {

double
meanRegionSize(const locus::CurvatureModel& model)
{
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < model.size(); ++i)
    if (model[i].estimated()) {
      sum += static_cast<double>(model.regionIndices(i).size());
      ++n;
    }
  return n ? sum / static_cast<double>(n) : 0.0;
}

} // namespace

// The second pass reuses the first pass's neighbourhoods: it must equal a
// fresh one-pass run on the corrected normals (cold start, so that only the
// cache differs).
TEST(RobustCurvatureEstimation, SecondPassEqualsFreshRunOnCorrectedNormals)
{
  const auto cloud = toPcl(makeSynth("torus", 3000, 0.5, false));
  locus::RobustCurvatureOptions cold;
  cold.warm_start = false;
  CurvatureEstimator two;
  two.setOptions(cold);
  two.setPasses(2);
  const auto b = estimate(cloud, two);

  CurvatureEstimator first;
  first.setOptions(cold);
  first.setPasses(1);
  estimate(cloud, first);
  auto refreshed = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*cloud);
  const auto& model = *first.getModel();
  for (std::size_t i = 0; i < refreshed->size(); ++i)
    if (model[i].estimated())
      (*refreshed)[i].getNormalVector3fMap() = model[i].corrected_normal;
  CurvatureEstimator second;
  second.setOptions(cold);
  second.setPasses(1);
  second.setSpacing(first.getModel()->spacing());
  const auto c = estimate(refreshed, second);
  ASSERT_EQ(b.size(), c.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < b.size(); ++i)
    same += (b[i].k1 == c[i].k1 && b[i].k2 == c[i].k2) ? 1 : 0;
  EXPECT_EQ(same, b.size());
  // The model keeps the last pass's region rows and weights (an earlier
  // pass's go to scratch).
  const auto &mb = *two.getModel(), &mc = *second.getModel();
  ASSERT_EQ(mb.size(), mc.size());
  std::size_t rows = 0;
  for (std::size_t i = 0; i < mb.size(); ++i) {
    const auto ib = mb.regionIndices(i), ic = mc.regionIndices(i);
    const auto wb = mb.regionWeights(i), wc = mc.regionWeights(i);
    rows += std::equal(ib.begin(), ib.end(), ic.begin(), ic.end()) &&
            std::equal(wb.begin(), wb.end(), wc.begin(), wc.end());
  }
  EXPECT_EQ(rows, mb.size());
}

// UmbilicRule::None skips the covariance and every flag test, and changes
// nothing else: the records (flags but for umbilic and flat, the tensor, the
// corrected normals, sigma, confidence), the region rows and their weights
// are those of the significance rule, over both passes; s_cov is NaN.
TEST(RobustCurvatureEstimation, NoUmbilicRuleChangesOnlyTheFlags)
{
  for (const char* shape : {"torus", "plane"}) {
    const auto cloud = toPcl(makeSynth(shape, 3000, 0.25, false));
    CurvatureEstimator with, without;
    without.setUmbilicRule(locus::UmbilicRule::None);
    const auto a = estimate(cloud, with);
    const auto b = estimate(cloud, without);
    const auto &ma = *with.getModel(), &mb = *without.getModel();
    ASSERT_EQ(ma.size(), mb.size());
    std::size_t flagged = 0;
    for (std::size_t i = 0; i < ma.size(); ++i) {
      const auto &ra = ma[i], &rb = mb[i];
      const std::uint32_t shape_flags = locus::FLAG_UMBILIC | locus::FLAG_FLAT;
      flagged += (ra.flags & shape_flags) != 0;
      EXPECT_EQ(rb.flags & shape_flags, 0u) << i;
      EXPECT_EQ(ra.flags & ~shape_flags, rb.flags) << i;
      const auto fields = [](const locus::CurvatureRecord& r) {
        return std::array<float, 11>{r.s_uu,
                                     r.s_uv,
                                     r.s_vv,
                                     r.k1,
                                     r.k2,
                                     r.sigma,
                                     r.confidence,
                                     r.h,
                                     r.corrected_normal.x(),
                                     r.corrected_normal.z(),
                                     r.d1.y()};
      };
      const auto fa = fields(ra), fb = fields(rb);
      for (std::size_t f = 0; f < std::size(fa); ++f) {
        if (!(std::isnan(fa[f]) && std::isnan(fb[f]))) {
          ASSERT_EQ(fa[f], fb[f]) << shape << " " << i << " field " << f;
        }
      }
      for (float c : rb.s_cov)
        EXPECT_TRUE(std::isnan(c));
      ASSERT_TRUE(std::equal(ma.regionIndices(i).begin(),
                             ma.regionIndices(i).end(),
                             mb.regionIndices(i).begin(),
                             mb.regionIndices(i).end()));
      ASSERT_TRUE(std::equal(ma.regionWeights(i).begin(),
                             ma.regionWeights(i).end(),
                             mb.regionWeights(i).begin(),
                             mb.regionWeights(i).end()));
      EXPECT_TRUE(std::isnan(b[i].aniso_sigma)) << i;
    }
    if (std::string(shape) == "plane") { // the test had work to skip
      EXPECT_GT(flagged, ma.size() / 2);
    }
    EXPECT_EQ(without.getReport().umbilic, 0u);
    EXPECT_EQ(without.getReport().flat, 0u);
  }
}

// Warm-starting the second pass from the first changes little.
TEST(RobustCurvatureEstimation, WarmStartMatchesColdStart)
{
  const auto s = makeSynth("torus", 4000, 0.5, false);
  const auto cloud = toPcl(s);
  locus::RobustCurvatureOptions cold;
  cold.warm_start = false;
  CurvatureEstimator warm_est, cold_est;
  cold_est.setOptions(cold);
  const double warm = score(s, estimate(cloud, warm_est)).rel_rms;
  const double coldv = score(s, estimate(cloud, cold_est)).rel_rms;
  EXPECT_LT(warm, 1.1 * coldv);
  EXPECT_LT(coldv, 1.1 * warm);
}

// The data-driven region keeps the 3 h_i ball where the model's bias
// dominates (clean data, exact normals) and grows it where noise dominates,
// where it then lowers the error.
// The defaults against the paper's literal settings: two passes on the
// corrected normals at least halve the error under noise.
TEST(RobustCurvatureEstimation, DefaultsBeatThePaperSettingsUnderNoise)
{
  const auto s = makeSynth("torus", 5000, 0.5, false);
  const auto cloud = toPcl(s);
  CurvatureEstimator defaults, paper;
  locus::RobustCurvatureOptions literal;
  literal.max_pairs = 0;
  literal.tolerance = 1e-6;
  paper.setOptions(literal);
  paper.setPasses(1);
  const double e_defaults = score(s, estimate(cloud, defaults)).rel_rms;
  const double e_paper = score(s, estimate(cloud, paper)).rel_rms;
  EXPECT_LT(e_defaults, 0.6 * e_paper);
}

TEST(RobustCurvatureEstimation, MedianBySelection)
{
  std::vector<double> odd{5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(locus::detail::median(odd), 3.0);
  std::vector<double> even{4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(locus::detail::median(even), 2.5);
  std::vector<double> empty;
  EXPECT_DOUBLE_EQ(locus::detail::median(empty), 0.0);
  // medianNear is the same median whatever the hint (good, bad or none).
  std::mt19937 rng(3);
  std::lognormal_distribution<double> dist(-3.0, 0.8);
  std::vector<double> buffer;
  for (std::size_t n : {1u, 2u, 3u, 10u, 101u, 300u}) {
    std::vector<double> v(n);
    for (auto& x : v)
      x = dist(rng);
    std::vector<double> copy = v;
    const double exact = locus::detail::median(copy);
    for (double hint :
         {0.0, exact, 0.9 * exact, 1.3 * exact, 10.0 * exact, 0.01 * exact})
      EXPECT_DOUBLE_EQ(locus::detail::medianNear(v.data(), n, hint, 0.2, buffer), exact)
          << n << " " << hint;
    // From the squares: the median of their roots, to the last bit.
    std::vector<double> squares(n);
    for (std::size_t i = 0; i < n; ++i)
      squares[i] = v[i] * v[i];
    for (double hint : {0.0, exact, 0.9 * exact, 1.3 * exact, 10.0 * exact})
      EXPECT_EQ(locus::detail::medianRootNear(squares.data(), n, hint, 0.2, buffer),
                exact)
          << n << " " << hint;
  }
  // Ties and runs of equal values (the selection must not degrade or hang):
  // all equal, two values, many zeros, sorted and reversed input.
  for (std::size_t n : {2u, 17u, 300u, 5000u}) {
    std::vector<std::vector<double>> cases(5, std::vector<double>(n));
    for (std::size_t i = 0; i < n; ++i) {
      cases[0][i] = 0.25;
      cases[1][i] = i % 2 ? 1.0 : 2.0;
      cases[2][i] = i < 2 * n / 3 ? 0.0 : double(i);
      cases[3][i] = double(i);
      cases[4][i] = double(n - i);
    }
    for (auto& v : cases) {
      std::vector<double> copy = v;
      const double exact = locus::detail::median(copy);
      for (double hint : {0.0, exact + 0.5, 1.0})
        EXPECT_DOUBLE_EQ(locus::detail::medianNear(v.data(), n, hint, 0.2, buffer),
                         exact)
            << n << " " << hint;
    }
  }
}

// The minimum neighbourhood's sector by the signs against the boundary lines
// is the atan2 formula's, to the last case: random directions at every
// magnitude, directions within a few ulps of each boundary angle, the axes,
// lattice directions and subnormal ones.
TEST(RobustCurvatureEstimation, TangentSectorIsTheAngleFormulas)
{
  const double pi = 3.14159265358979323846;
  const auto formula = [pi](double x, double y) {
    double angle = std::atan2(y, x) + pi / 6.0;
    if (angle < 0)
      angle += 2.0 * pi;
    return std::min(std::max(static_cast<int>(angle / (pi / 3.0)), 0), 5);
  };
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> turn(-pi, pi), exponent(-300.0, 300.0);
  std::size_t checked = 0;
  const auto check = [&](double x, double y) {
    if (x == 0.0 && y == 0.0)
      return;
    ASSERT_EQ(locus::detail::tangentSector(x, y), formula(x, y)) << x << " " << y;
    ++checked;
  };
  for (int i = 0; i < 200000; ++i) {
    const double a = turn(rng), r = std::pow(10.0, exponent(rng));
    check(r * std::cos(a), r * std::sin(a));
  }
  // Near each boundary angle: steps of a few ulps in x and y either way.
  for (int k = -6; k <= 6; ++k) {
    const double a = pi / 6.0 + k * pi / 3.0;
    for (double r : {1e-200, 1e-3, 1.0, 7.5e4, 1e250}) {
      const double x0 = r * std::cos(a), y0 = r * std::sin(a);
      double x = x0;
      for (int sx = 0; sx < 40; ++sx, x = std::nextafter(x, 2.0 * x0 + 1.0)) {
        double y = y0;
        for (int sy = 0; sy < 40; ++sy, y = std::nextafter(y, -2.0 * y0 - 1.0))
          check(x, y);
      }
      for (double e : {1e-12, 1e-10, 1e-9, 2e-9, 1e-8, 1e-6})
        for (double side : {-1.0, 1.0}) {
          check(r * std::cos(a + side * e), r * std::sin(a + side * e));
        }
    }
  }
  // Axes, lattice directions, subnormal and mixed-scale ones.
  const double tiny = std::numeric_limits<double>::denorm_min();
  for (double x : {-3.0, -1.0, -tiny, 0.0, tiny, 1e-310, 1.0, 2.0})
    for (double y : {-2.0, -1.0, -1e-310, -tiny, 0.0, tiny, 1.0, 3.0, 1e300})
      check(x, y);
  for (int x = -20; x <= 20; ++x)
    for (int y = -20; y <= 20; ++y)
      check(x * 0.05, y * 0.05);
  EXPECT_GT(checked, 300000u);
}

// The IRLS sweep: the final tensor solves the normal equations of the final
// weights (summed in two lanes plus an odd last sample: odd and even sample
// counts), each weight is the geometric weight times a Geman-McClure factor
// in [0, 2], and a plane's zero residuals (residual scale at its floor, the
// smallest normal double) give full, finite weights.
TEST(RobustCurvatureEstimation, IrlsWeightsAndTensorAgree)
{
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY(),
                        w = Eigen::Vector3d::UnitZ();
  for (const double noise : {0.0, 0.02})
    for (const std::size_t m : {25u, 26u, 60u}) {
      std::vector<locus::detail::Neighbour> region;
      for (std::uint32_t j = 0; j < m; ++j) {
        const double r = 0.05 * std::sqrt(double(j)), a = 2.399963 * j;
        const double x = r * std::cos(a), y = r * std::sin(a);
        // A paraboloid z = (x^2 + 2 y^2) / 2 (its normal -(x, 2y, -1)), or a
        // plane without noise.
        const double c = noise > 0.0 ? 1.0 : 0.0;
        const Eigen::Vector3d n =
            Eigen::Vector3d(-c * x + noise * g(rng), -2 * c * y + noise * g(rng), 1.0)
                .normalized();
        region.push_back({Eigen::Vector3d(x, y, 0.5 * c * (x * x + 2 * y * y)), n, j});
      }
      locus::detail::CurvatureWorkspace ws;
      locus::detail::buildSamples(region, m, u, v, w, 0.05, 1.0, 0, ws);
      locus::RobustCurvatureOptions opt;
      const auto fit =
          locus::detail::robustFit(Eigen::Matrix<double, 3, 2>::Zero(), opt, ws);
      ASSERT_TRUE(fit.ok) << m;
      ASSERT_TRUE(fit.G.allFinite()) << m;
      for (std::size_t s = 0; s < ws.size(); ++s) {
        ASSERT_TRUE(std::isfinite(ws.w[s]));
        EXPECT_GE(ws.gm[s], 0.0);
        EXPECT_LE(ws.gm[s], 2.0);
        EXPECT_DOUBLE_EQ(ws.w[s], ws.geo[s] * ws.gm[s]);
        if (noise == 0.0) { // a plane: no residual, full weight
          EXPECT_DOUBLE_EQ(ws.gm[s], 2.0);
        }
      }
      Eigen::Matrix<double, 3, 2> G;
      ASSERT_TRUE(
          locus::detail::solveSampleEquation(ws, ws.w.data(), opt.sample_equation, G));
      EXPECT_LT((G - fit.G).norm(), 1e-9 * std::max(1.0, fit.G.norm())) << m;
      if (noise == 0.0) {
        EXPECT_LT(fit.G.norm(), 1e-12);
      } else { // the paraboloid's shape operator diag(1, 2), roughly
        EXPECT_NEAR(fit.G(1, 1) / fit.G(0, 0), 2.0, 0.5) << m;
      }
    }
}

// ---- Options -----------------------------------------------------------------

namespace {

using EstimatorOptions = locus::RobustCurvatureOptions;
#define LOCUS_BAD(field, ...) LOCUS_BAD_OPTION(EstimatorOptions, field, __VA_ARGS__)

/// Every rule of checkOptions(RobustCurvatureOptions): NaN, infinite,
/// negative, zero and out-of-range values.
std::vector<BadOption<EstimatorOptions>>
badEstimatorOptions()
{
  return joinBad<EstimatorOptions>(
      {LOCUS_BAD(candidates, 2, -1),
       LOCUS_BAD(boundary_radius, 0.0, -1.0, kNaN, kInf),
       LOCUS_BAD(region_factor, 0.0, kNaN),
       LOCUS_BAD(max_iterations, 0),
       LOCUS_BAD(tolerance, -1e-3, kNaN),
       LOCUS_BAD(trim, 0.0, kNaN),
       LOCUS_BAD(sigma_floor, -1.0, kNaN),
       LOCUS_BAD(geometric_floor, 0.0, kNaN),
       LOCUS_BAD(umbilic_confidence, 0.0, 1.0, kNaN),
       LOCUS_BAD(umbilic_floor, -0.1, 1.5, kNaN),
       LOCUS_BAD(flat_confidence, 0.0, 1.0, -1.0, kNaN),
       LOCUS_BAD(covariance_inflation, 0.0, -1.0, kNaN, kInf),
       LOCUS_BAD(umbilic_max_factor, -1.0, kNaN, kInf),
       LOCUS_BAD(umbilic_growth, 1.0, 0.5, kNaN, kInf),
       LOCUS_BAD(umbilic_ratio, 1.5, -0.1, kNaN),
       LOCUS_BAD(flat_curvature, -1.0, kNaN),
       LOCUS_BAD(scale_min_factor, 0.0, -1.0, kNaN, kInf),
       LOCUS_BAD(scale_max_factor, 1.0, kNaN, kInf),
       LOCUS_BAD(scale_count, 0, 17),
       LOCUS_BAD(scale_threshold, 0.0, -1.0, kNaN),
       LOCUS_BAD(scale_difference_floor, -0.1, kNaN),
       LOCUS_BAD(scale_select_passes, 0),
       LOCUS_BAD(first_order_threshold, -1.0, kNaN),
       LOCUS_BAD(passes, 0),
       LOCUS_BAD(spacing, -1.0, kNaN)});
}

#undef LOCUS_BAD

} // namespace

TEST(RobustCurvatureEstimation, DefaultOptionsValidate)
{
  auto cloud = toPcl(makeSynth("sphere", 2000, 0.0, true));
  CurvatureEstimator est;
  expectDefaultsValidate(est, [&](CurvatureEstimator& e) {
    e.setInputCloud(cloud);
    e.setInputNormals(cloud);
  });
  pcl::PointCloud<locus::PointCurvature> out;
  est.compute(out);
  expectAccepted(est.getReport());
  EXPECT_EQ(out.size(), cloud->size());
}

// Each bad option is refused by validate() with its name, and compute()
// fails cleanly: no output, the report says which option.
TEST(RobustCurvatureEstimation, RejectsEachBadOption)
{
  auto cloud = toPcl(makeSynth("sphere", 500, 0.0, true));
  expectRejectsEachBadOption<CurvatureEstimator>(
      badEstimatorOptions(),
      1u,
      [&](CurvatureEstimator& est) {
        est.setInputCloud(cloud);
        est.setInputNormals(cloud);
      },
      [](CurvatureEstimator& est, const std::string& name) {
        pcl::PointCloud<locus::PointCurvature> out;
        out.resize(3); // compute() must not leave stale records
        est.compute(out);
        expectRefused(est.getReport(), name);
        bool all_nan = true;
        for (const auto& p : out.points)
          all_nan = all_nan && std::isnan(p.k1) && std::isnan(p.k2);
        EXPECT_TRUE(out.empty() || all_nan) << name;
      });
}

// A compute() does not freeze the neighbourhood settings: setOptions with
// other candidates, and a later setRadiusSearch, take effect on the next one.
TEST(RobustCurvatureEstimation, LaterOptionsAndSearchTakeEffect)
{
  const auto s = makeSynth("ellipsoid", 3000, 0.25, false);
  auto cloud = toPcl(s);
  CurvatureEstimator est(2);
  const auto first = estimate(cloud, est);
  ASSERT_TRUE(est.getReport().success);
  EXPECT_EQ(est.getReport().candidates, 24);

  locus::RobustCurvatureOptions o = est.getOptions();
  o.candidates = 8;
  est.setOptions(o);
  const auto second = estimate(cloud, est);
  ASSERT_TRUE(est.getReport().success);
  EXPECT_EQ(est.getReport().candidates, 8);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < first.size(); ++i)
    differ += first[i].k1 != second[i].k1 ? 1 : 0;
  EXPECT_GT(differ, first.size() / 50); // measured 259 of 3000

  // A radius search now: no "both radius and K" error, every point estimated.
  est.setRadiusSearch(6.0 * locus::meanSpacing(*cloud));
  const auto third = estimate(cloud, est);
  EXPECT_TRUE(est.getReport().success) << est.getReport().message;
  EXPECT_EQ(est.getReport().candidates, 0);
  ASSERT_EQ(third.size(), cloud->size());
  EXPECT_EQ(est.getReport().not_estimated, 0u);
  EXPECT_LT(score(s, third).rel_rms, 2.0 * score(s, first).rel_rms);
  // And back to k-NN candidates of PCL's setKSearch.
  est.setRadiusSearch(0.0);
  est.setKSearch(16);
  estimate(cloud, est);
  EXPECT_TRUE(est.getReport().success);
  EXPECT_EQ(est.getReport().candidates, 16);
}

// ---- Against PCL ---------------------------------------------------------------

// The same cloud through pcl::PrincipalCurvaturesEstimation and LOCUS: the same
// records in the same order, the same principal direction (up to sign) where
// the surface is anisotropic, but LOCUS's pc1 / pc2 are the signed curvatures
// (cylinder of radius r: 1 / r and 0, negated with inward normals) where
// PCL's are eigenvalues of the normals' covariance (unsigned).
TEST(RobustCurvatureEstimation, AgreesWithPclPrincipalCurvaturesEstimation)
{
  const auto s = makeSynth("cylinder", 4000, 0.0, true);
  const double r = s.parameters.at("r");
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  auto outward = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  auto inward = std::make_shared<pcl::PointCloud<pcl::Normal>>();
  for (const auto& p : s.points) {
    xyz->push_back(pcl::PointXYZ(static_cast<float>(p.position.x()),
                                 static_cast<float>(p.position.y()),
                                 static_cast<float>(p.position.z())));
    const Eigen::Vector3f n = p.normal.cast<float>();
    outward->push_back(pcl::Normal(n.x(), n.y(), n.z()));
    inward->push_back(pcl::Normal(-n.x(), -n.y(), -n.z()));
  }
  using Curvatures = pcl::PointCloud<pcl::PrincipalCurvatures>;
  const auto runPcl = [&](const pcl::PointCloud<pcl::Normal>::Ptr& normals) {
    pcl::PrincipalCurvaturesEstimation<pcl::PointXYZ,
                                       pcl::Normal,
                                       pcl::PrincipalCurvatures>
        pcl_est;
    pcl_est.setInputCloud(xyz);
    pcl_est.setInputNormals(normals);
    pcl_est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    pcl_est.setKSearch(24);
    Curvatures out;
    pcl_est.compute(out);
    return out;
  };
  const auto runLocus = [&](const pcl::PointCloud<pcl::Normal>::Ptr& normals) {
    locus::
        RobustCurvatureEstimation<pcl::PointXYZ, pcl::Normal, pcl::PrincipalCurvatures>
            est(2);
    est.setInputCloud(xyz);
    est.setInputNormals(normals);
    Curvatures out;
    est.compute(out);
    EXPECT_TRUE(est.getReport().success);
    return out;
  };
  const Curvatures pcl_out = runPcl(outward), pcl_in = runPcl(inward);
  const Curvatures ours = runLocus(outward), ours_in = runLocus(inward);
  ASSERT_EQ(pcl_out.size(), xyz->size());
  ASSERT_EQ(ours.size(), pcl_out.size());
  ASSERT_EQ(ours_in.size(), pcl_out.size());
  std::size_t interior = 0, aligned = 0, signed_ok = 0, pcl_near_1_over_r = 0;
  std::size_t first_interior = 0;
  for (std::size_t i = 0; i < ours.size(); ++i) {
    // Far from the rims (the records are in input order: the truth matches).
    if (std::abs(std::abs(s.points[i].truth.position.z()) - 1.0) < 8 * s.spacing)
      continue;
    if (interior++ == 0)
      first_interior = i;
    const Eigen::Vector3f a(ours[i].principal_curvature_x,
                            ours[i].principal_curvature_y,
                            ours[i].principal_curvature_z);
    const Eigen::Vector3f b(pcl_out[i].principal_curvature_x,
                            pcl_out[i].principal_curvature_y,
                            pcl_out[i].principal_curvature_z);
    aligned += std::abs(a.normalized().dot(b.normalized())) > 0.99f ? 1 : 0;
    signed_ok += std::abs(ours[i].pc1 - 1.0 / r) < 0.02 / r &&
                         std::abs(ours[i].pc2) < 0.02 / r &&
                         std::abs(ours_in[i].pc1) < 0.02 / r &&
                         std::abs(ours_in[i].pc2 + 1.0 / r) < 0.02 / r
                     ? 1
                     : 0;
    pcl_near_1_over_r += std::abs(pcl_out[i].pc1 - 1.0 / r) < 0.2 / r ? 1 : 0;
    // PCL's values do not change sign with the normals.
    EXPECT_NEAR(pcl_in[i].pc1, pcl_out[i].pc1, 1e-4f + 1e-3f * pcl_out[i].pc1) << i;
    EXPECT_GE(pcl_out[i].pc1, 0.f);
    EXPECT_GE(pcl_out[i].pc2, -1e-6f);
  }
  ASSERT_GT(interior, ours.size() / 2);
  std::printf(
      "[ measured ] cylinder r = %.2f: LOCUS pc1 %.4f pc2 %.4f, PCL pc1 %.4f pc2 "
      "%.4f (point 0 of the interior)\n",
      r,
      ours[first_interior].pc1,
      ours[first_interior].pc2,
      pcl_out[first_interior].pc1,
      pcl_out[first_interior].pc2);
  EXPECT_GE(aligned, 0.99 * interior);
  EXPECT_EQ(signed_ok, interior);
  EXPECT_EQ(pcl_near_1_over_r, 0u);
}

// ---- Setters -------------------------------------------------------------------

namespace {

/// One run of the estimator with some setters called.
struct SetterRun
{
  PointCloudOut out;
  locus::CurvatureReport report;
  locus::RobustCurvatureOptions options;
  double region{0.0}; ///< mean operating-region size
};

template <typename Edit>
SetterRun
runWith(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, Edit edit)
{
  CurvatureEstimator est(2);
  edit(est);
  SetterRun r;
  r.out = estimate(cloud, est);
  r.report = est.getReport();
  r.options = est.getOptions();
  r.region = meanRegionSize(*est.getModel());
  EXPECT_TRUE(r.report.success) << r.report.message;
  return r;
}

/// Records whose k1 or k2 differ.
std::size_t
changed(const PointCloudOut& a, const PointCloudOut& b)
{
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    n += (a[i].k1 != b[i].k1 || a[i].k2 != b[i].k2) ? 1 : 0;
  return n;
}

} // namespace

// Every setter reaches getOptions() and changes the result the way its option
// says (noisy ellipsoid, 2k points: every point has k1 k2 > 0).
TEST(RobustCurvatureEstimation, EverySetterTakesEffect)
{
  const auto s = makeSynth("ellipsoid", 2000, 0.5, false);
  const auto cloud = toPcl(s);
  const SetterRun base = runWith(cloud, [](CurvatureEstimator&) {});
  const std::size_t n = base.out.size();
  ASSERT_EQ(base.report.estimated, n);

  const auto candidates = runWith(cloud, [](auto& e) { e.setCandidates(10); });
  EXPECT_EQ(candidates.options.candidates, 10);
  EXPECT_EQ(candidates.report.candidates, 10);
  EXPECT_GT(changed(candidates.out, base.out), 0u);

  // A sector empty within 0.8 h: many more boundary points.
  const auto boundary = runWith(cloud, [](auto& e) { e.setBoundaryRadius(0.8); });
  EXPECT_EQ(boundary.options.boundary_radius, 0.8);
  EXPECT_GT(boundary.report.boundary, base.report.boundary + n / 10);

  const auto region = runWith(cloud, [](auto& e) { e.setRegionFactor(2.0); });
  EXPECT_EQ(region.options.region_factor, 2.0);
  EXPECT_LT(region.region, 0.7 * base.region);

  // The setters whose option changes over a tenth of the records.
  struct ManyRow
  {
    const char* name;
    std::function<void(CurvatureEstimator&)> edit;
    std::function<bool(const locus::RobustCurvatureOptions&)> holds;
  };
  const std::vector<ManyRow> many = {
      {"max_iterations",
       [](auto& e) { e.setMaxIterations(1); },
       [](const auto& o) { return o.max_iterations == 1; }},
      {"tolerance",
       [](auto& e) { e.setTolerance(1e-8); },
       [](const auto& o) { return o.tolerance == 1e-8; }},
      {"trim",
       [](auto& e) { e.setTrim(1.0); },
       [](const auto& o) { return o.trim == 1.0; }},
      {"sigma_floor",
       [](auto& e) { e.setSigmaFloor(0.5); },
       [](const auto& o) { return o.sigma_floor == 0.5; }},
      {"geometric_floor",
       [](auto& e) { e.setGeometricFloor(20.0); },
       [](const auto& o) { return o.geometric_floor == 20.0; }},
      {"max_pairs",
       [](auto& e) { e.setMaxPairs(30); },
       [](const auto& o) { return o.max_pairs == 30u; }}};
  for (const ManyRow& row : many) {
    const auto r = runWith(cloud, row.edit);
    EXPECT_TRUE(row.holds(r.options)) << row.name;
    EXPECT_GT(changed(r.out, base.out), n / 10) << row.name;
  }

  // The paper's rule with umbilic ratio 0: every point with k1 k2 > 0 is
  // umbilic.
  const auto umbilic = runWith(cloud, [](auto& e) {
    e.setUmbilicRule(locus::UmbilicRule::Ratio);
    e.setUmbilicRatio(0.0);
  });
  EXPECT_EQ(umbilic.options.umbilic_rule, locus::UmbilicRule::Ratio);
  EXPECT_EQ(umbilic.options.umbilic_ratio, 0.0);
  EXPECT_LT(base.report.umbilic, n / 2);
  EXPECT_GT(umbilic.report.umbilic, 0.95 * n);
  // Flat below a huge curvature: every point is umbilic (flat).
  const auto flat = runWith(cloud, [](auto& e) {
    e.setUmbilicRule(locus::UmbilicRule::Ratio);
    e.setFlatCurvature(1e6);
  });
  EXPECT_EQ(flat.options.flat_curvature, 1e6);
  EXPECT_EQ(flat.report.umbilic, n);
  EXPECT_EQ(flat.report.flat, n);
  // The significance rule's settings: a confidence near 1 and a huge
  // inflation call everything umbilic; a floor of 1 as well; without the
  // wider scales or the region step the flags change.
  const auto sure = runWith(cloud, [](auto& e) {
    e.setUmbilicConfidence(1.0 - 1e-12);
    e.setFlatConfidence(1.0 - 1e-12);
    e.setCovarianceInflation(1e6);
  });
  EXPECT_EQ(sure.options.covariance_inflation, 1e6);
  EXPECT_EQ(sure.report.umbilic, sure.report.estimated);
  EXPECT_GT(sure.report.flat, n / 2);
  const auto floor1 = runWith(cloud, [](auto& e) { e.setUmbilicFloor(1.0); });
  EXPECT_EQ(floor1.options.umbilic_floor, 1.0);
  EXPECT_GT(floor1.report.umbilic, base.report.umbilic);
  const auto narrow = runWith(cloud, [](auto& e) {
    e.setUmbilicMaxFactor(0.0);
    e.setUmbilicGrowth(3.0);
    e.setUmbilicMinComponent(0);
  });
  EXPECT_EQ(narrow.options.umbilic_max_factor, 0.0);
  EXPECT_EQ(narrow.options.umbilic_growth, 3.0);
  EXPECT_EQ(narrow.options.umbilic_min_component, 0u);
  EXPECT_EQ(narrow.report.umbilic_settled, 0u);

  const auto warm = runWith(cloud, [](auto& e) { e.setWarmStart(false); });
  EXPECT_FALSE(warm.options.warm_start);
  EXPECT_GT(changed(warm.out, base.out), 0u);

  // A tenth of the spacing: the boundary radius (6 h) shrinks with it.
  const double h = base.report.spacing;
  const auto spacing = runWith(cloud, [&](auto& e) { e.setSpacing(0.1 * h); });
  EXPECT_EQ(spacing.options.spacing, 0.1 * h);
  EXPECT_EQ(spacing.report.spacing, 0.1 * h);
  EXPECT_GT(spacing.report.boundary, base.report.boundary + n / 10);

  // The per-point scale: chosen regions larger than the fixed one on this
  // noisy cloud; capped by the range; another threshold changes the choice.
  const auto fixed = runWith(cloud, [](auto& e) { e.setPasses(1); });
  const auto selectWith = [&](auto edit) {
    return runWith(cloud, [&](auto& e) {
      e.setPasses(1);
      e.setSelectScale(true);
      edit(e);
    });
  };
  const auto selected = selectWith([](auto&) {});
  EXPECT_TRUE(selected.options.select_scale);
  EXPECT_GT(selected.region, 2.0 * fixed.region);
  const auto capped = selectWith([](auto& e) { e.setScaleRange(1.5, 3.0); });
  EXPECT_EQ(capped.options.scale_max_factor, 3.0);
  EXPECT_LT(capped.region, 1.02 * fixed.region);
  const auto strict = selectWith([](auto& e) { e.setScaleThreshold(1.0); });
  EXPECT_EQ(strict.options.scale_threshold, 1.0);
  EXPECT_LT(strict.region, selected.region);
  const auto three = selectWith([](auto& e) { e.setScaleCount(3); });
  EXPECT_EQ(three.options.scale_count, 3);
  EXPECT_GT(changed(three.out, selected.out), n / 10);

  // The first-order tensor changes the estimates where it is significant
  // (142 of 2000 on this noisy cloud: the constant estimate stays elsewhere),
  // and everywhere without the test.
  const auto first = runWith(cloud, [](auto& e) { e.setFirstOrder(true); });
  EXPECT_TRUE(first.options.first_order);
  EXPECT_TRUE(first.report.success);
  EXPECT_GT(changed(first.out, base.out), n / 40);
  EXPECT_LT(changed(first.out, base.out), n / 2);
  const auto everywhere = runWith(cloud, [](auto& e) {
    auto o = e.getOptions();
    o.first_order = true;
    o.first_order_threshold = 0.0;
    e.setOptions(o);
  });
  EXPECT_GT(changed(everywhere.out, base.out), n * 9 / 10);
}
