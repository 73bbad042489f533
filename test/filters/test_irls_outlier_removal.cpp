// IRLSOutlierRemoval: precision and recall on analytic shapes with uniform and
// blob outliers (QUALITY.md's near-surface rule), false positives on clean
// surfaces, a real scan, PCL semantics (negative, removed indices, organized
// clouds, indices), threads, the model interface and bad input.
#include "locus_test_support.h"

#include <locus/common/point_types.h>
#include <locus/common/spacing.h>
#include <locus/features/normal_orientation.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/irls_outlier_removal.h>
#include <locus/io/cloud_io.h>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/common/io.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <set>

using namespace locus_test;
using locus::IRLSOutlierRemoval;
using locus::OutlierReason;

namespace {

struct Synthetic
{
  locus::synth::SynthCloud synth;
  Cloud::Ptr cloud;
};

/// A shape sampled with noise 0.25 h, PCA normals (k = 16) and outliers.
Synthetic
makeCloud(const std::string& shape,
          std::size_t points,
          double outliers,
          double blobs = 0.0,
          double noise_h = 0.25,
          std::uint64_t seed = 7)
{
  Synthetic s;
  s.synth = makeSynth(shape, points, noise_h, false, outliers, seed, {}, blobs);
  s.cloud = toPcl(s.synth);
  return s;
}

/// Runs the filter at its defaults (2 threads, no survivor model: not scored).
pcl::Indices
runFilter(const Cloud::Ptr& cloud, IRLSOutlierRemoval<pcl::PointNormal>* out = nullptr)
{
  IRLSOutlierRemoval<pcl::PointNormal> local(true);
  IRLSOutlierRemoval<pcl::PointNormal>& f = out ? *out : local;
  f.setInputCloud(cloud);
  f.setNumberOfThreads(2);
  f.setComputeSurvivorModel(false);
  pcl::Indices kept;
  f.filter(kept);
  return kept;
}

void
expectScores(const std::string& shape,
             std::size_t points,
             double outliers,
             double blobs,
             double min_precision,
             double min_recall,
             double min_f1)
{
  const Synthetic s = makeCloud(shape, points, outliers, blobs);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  const pcl::Indices kept = runFilter(s.cloud, &f);
  const auto sc = outlierScore(s.synth, kept);
  const auto& r = f.getReport();
  std::printf("[ scores   ] %s %zu points, %.0f%% uniform, %.0f%% blobs: P %.4f R %.4f "
              "F1 %.4f (TP %zu FP %zu FN %zu ignored %zu; voted %zu, isolated %zu, "
              "unsupported %zu, components %zu)\n",
              shape.c_str(),
              points,
              100 * outliers,
              100 * blobs,
              sc.precision,
              sc.recall,
              sc.f1,
              sc.true_positives,
              sc.false_positives,
              sc.false_negatives,
              sc.ignored,
              r.voted_out,
              r.isolated_boundary,
              r.unsupported,
              r.small_components);
  EXPECT_TRUE(r.success);
  EXPECT_GE(sc.precision, min_precision) << shape;
  EXPECT_GE(sc.recall, min_recall) << shape;
  EXPECT_GE(sc.f1, min_f1) << shape;
  EXPECT_EQ(r.removed, s.cloud->size() - kept.size());
  EXPECT_EQ(r.removed,
            r.non_finite + r.voted_out + r.isolated_boundary + r.unsupported +
                r.small_components);
}

} // namespace

// ---- Accuracy --------------------------------------------------------------

TEST(IRLSOutlierRemoval, TorusUniformOutliers5Percent)
{
  expectScores("torus", 5000, 0.05, 0.0, 0.95, 0.95, 0.972);
}

TEST(IRLSOutlierRemoval, TorusUniformOutliers20Percent)
{
  expectScores("torus", 5000, 0.20, 0.0, 0.95, 0.95, 0.983);
}

TEST(IRLSOutlierRemoval, SphereUniformOutliers5Percent)
{
  expectScores("sphere", 5000, 0.05, 0.0, 0.95, 0.95, 0.95);
}

TEST(IRLSOutlierRemoval, SphereUniformOutliers20Percent)
{
  expectScores("sphere", 5000, 0.20, 0.0, 0.95, 0.95, 0.95);
}

// Blobs of 25 points 1.5-4% of the diagonal off the surface (QUALITY.md): the
// component rule. 10k points: at 5k the blobs sit within 2-6 h of the surface.
TEST(IRLSOutlierRemoval, TorusBlobOutliers)
{
  expectScores("torus", 10000, 0.0, 0.05, 0.0, 0.0, 0.9);
}

TEST(IRLSOutlierRemoval, SphereBlobOutliers)
{
  expectScores("sphere", 10000, 0.0, 0.05, 0.0, 0.0, 0.9);
}

TEST(IRLSOutlierRemoval, NoisySurfaceWithoutOutliersKeepsAlmostEverything)
{
  // An open surface (a cylinder: boundary rims) with noise 0.5 h.
  const Synthetic s = makeCloud("cylinder", 5000, 0.0, 0.0, 0.5);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  const pcl::Indices kept = runFilter(s.cloud, &f);
  const double fp_rate =
      1.0 - static_cast<double>(kept.size()) / static_cast<double>(s.cloud->size());
  std::printf("[ scores   ] cylinder 5000 points, noise 0.5 h, no outliers: %.3f%% "
              "removed\n",
              100 * fp_rate);
  EXPECT_LT(fp_rate, 0.01);
  EXPECT_EQ(f.getReport().non_finite, 0u);
}

// ---- A real scan -------------------------------------------------------------

TEST(IRLSOutlierRemoval, TableSceneScan)
{
  locus::io::CloudData data;
  std::string error;
  ASSERT_TRUE(locus::io::readCloud(
      LOCUS_SOURCE_DIR "/data/table_scene_lms400.pcd", data, &error))
      << error;
  // Every 18th point (about 25k): deterministic and fast.
  pcl::PointCloud<pcl::PointXYZ> xyz;
  for (std::size_t i = 0; i < data.cloud->size(); i += 18) {
    const auto& p = (*data.cloud)[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      xyz.push_back(pcl::PointXYZ(p.x, p.y, p.z));
  }
  auto cloud = std::make_shared<Cloud>();
  locus::OrientedNormalsOptions normal_options;
  normal_options.threads = 2;
  ASSERT_TRUE(locus::estimateOrientedNormals(xyz, *cloud, normal_options));
  const double h = locus::meanSpacing(*cloud);
  ASSERT_TRUE(h > 0);

  // Points farther than 10 h from every other point.
  auto xyz_ptr = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>(xyz);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(xyz_ptr);
  std::vector<std::size_t> isolated;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    pcl::Indices idx;
    std::vector<float> d2;
    tree.nearestKSearch(xyz[i], 2, idx, d2);
    if (d2.size() < 2 || std::sqrt(d2[1]) > 10 * h)
      isolated.push_back(i);
  }
  // The table top: PCL's RANSAC plane (fixed iterations; SACSegmentation's
  // default seed is the fixed 12345).
  pcl::SACSegmentation<pcl::PointXYZ> seg(false);
  seg.setModelType(pcl::SACMODEL_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(2 * h);
  seg.setMaxIterations(1000);
  seg.setInputCloud(xyz_ptr);
  pcl::PointIndices plane;
  pcl::ModelCoefficients coefficients;
  seg.segment(plane, coefficients);
  ASSERT_GT(plane.indices.size(), xyz.size() / 3);

  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  const pcl::Indices kept = runFilter(cloud, &f);
  std::vector<std::uint8_t> removed(cloud->size(), 1);
  for (const auto k : kept)
    removed[static_cast<std::size_t>(k)] = 0;
  std::size_t isolated_kept = 0, plane_removed = 0;
  for (const auto i : isolated)
    isolated_kept += removed[i] ? 0 : 1;
  for (const auto i : plane.indices)
    plane_removed += removed[static_cast<std::size_t>(i)];
  const double plane_fraction =
      static_cast<double>(plane_removed) / static_cast<double>(plane.indices.size());
  std::printf(
      "[ scores   ] LMS400 scan, %zu points: %zu removed; %zu isolated (> 10 h), "
      "%zu kept; table top %zu points, %.3f%% removed\n",
      cloud->size(),
      f.getReport().removed,
      isolated.size(),
      isolated_kept,
      plane.indices.size(),
      100 * plane_fraction);
  EXPECT_FALSE(isolated.empty());
  EXPECT_EQ(isolated_kept, 0u);
  EXPECT_LT(plane_fraction, 0.01);
}

// ---- PCL semantics -------------------------------------------------------------

TEST(IRLSOutlierRemoval, NegativeModeAndRemovedIndices)
{
  const Synthetic s = makeCloud("torus", 2000, 0.05);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(s.cloud);
  f.setNumberOfThreads(2);
  // The cloud output: the survivors in input order; the survivor model is theirs.
  Cloud out;
  f.filter(out);
  const pcl::Indices kept = f.getSurvivorIndices();
  const pcl::Indices removed = *f.getRemovedIndices();
  ASSERT_FALSE(removed.empty());
  ASSERT_EQ(out.size(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i)
    EXPECT_EQ(out[i].x, (*s.cloud)[static_cast<std::size_t>(kept[i])].x);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  EXPECT_TRUE(std::is_sorted(removed.begin(), removed.end()));
  EXPECT_EQ(kept.size() + removed.size(), s.cloud->size());
  std::set<pcl::index_t> all(kept.begin(), kept.end());
  all.insert(removed.begin(), removed.end());
  EXPECT_EQ(all.size(), s.cloud->size());
  for (const auto k : removed)
    EXPECT_NE(f.getRemovalReasons()[static_cast<std::size_t>(k)], OutlierReason::Kept);
  for (const auto k : kept)
    EXPECT_EQ(f.getRemovalReasons()[static_cast<std::size_t>(k)], OutlierReason::Kept);
  ASSERT_TRUE(f.getCurvatureModel());
  EXPECT_TRUE(f.getCurvatureModel()->matches(out));
  EXPECT_EQ(f.getSurvivorModel(), f.getCurvatureModel());
  ASSERT_TRUE(f.getInputModel());
  EXPECT_TRUE(f.getInputModel()->matches(*s.cloud));
  const auto input_model = f.getInputModel();

  // Negative: the complement; the removed indices are then the survivors.
  f.setNegative(true);
  f.setComputeSurvivorModel(false);
  ASSERT_TRUE(f.setCurvatureModel(input_model)); // no second estimate
  pcl::Indices negative;
  f.filter(negative);
  EXPECT_EQ(negative, removed);
  EXPECT_EQ(*f.getRemovedIndices(), kept);
  Cloud negative_cloud;
  f.filter(negative_cloud);
  EXPECT_EQ(negative_cloud.size(), removed.size());

  // Without extract_removed_indices the removed list stays empty, as in PCL.
  IRLSOutlierRemoval<pcl::PointNormal> g(false);
  g.setInputCloud(s.cloud);
  ASSERT_TRUE(g.setCurvatureModel(input_model));
  g.setComputeSurvivorModel(false);
  pcl::Indices kept_g;
  g.filter(kept_g);
  EXPECT_EQ(kept_g, kept);
  EXPECT_TRUE(g.getRemovedIndices()->empty());
}

namespace {

/// The points of `indices` not in `result`, in the order of `indices`.
pcl::Indices
complementWithin(const pcl::Indices& indices, const pcl::Indices& result)
{
  const std::set<pcl::index_t> in(result.begin(), result.end());
  pcl::Indices out;
  for (const auto k : indices)
    if (!in.count(k))
      out.push_back(k);
  return out;
}

/// The FilterIndices contract of `make()`'s filter on `cloud` restricted to
/// `indices` (as pcl::StatisticalOutlierRemoval keeps it): negative mode
/// returns the complement of the positive result within the indices, the
/// removed indices complement the result, an organized output keeps the
/// cloud's size with the xyz of the removed points set to the user value.
template <typename Make>
void
expectFilterIndicesSemantics(Make make,
                             const Cloud::Ptr& cloud,
                             const pcl::IndicesPtr& indices,
                             const char* name)
{
  SCOPED_TRACE(name);
  auto positive = make();
  positive->setInputCloud(cloud);
  positive->setIndices(indices);
  pcl::Indices kept;
  positive->filter(kept);
  const pcl::Indices removed = *positive->getRemovedIndices();
  ASSERT_FALSE(kept.empty());
  ASSERT_FALSE(removed.empty());
  EXPECT_EQ(complementWithin(*indices, kept), removed);
  EXPECT_TRUE(complementWithin(kept, *indices).empty()); // kept within the indices

  auto negative = make();
  negative->setInputCloud(cloud);
  negative->setIndices(indices);
  negative->setNegative(true);
  pcl::Indices flipped;
  negative->filter(flipped);
  EXPECT_EQ(flipped, complementWithin(*indices, kept));
  EXPECT_EQ(*negative->getRemovedIndices(), kept);

  for (const float value : {std::numeric_limits<float>::quiet_NaN(), -7.f}) {
    auto organized = make();
    organized->setInputCloud(cloud);
    organized->setIndices(indices);
    organized->setKeepOrganized(true);
    if (!std::isnan(value))
      organized->setUserFilterValue(value);
    Cloud out;
    organized->filter(out);
    ASSERT_EQ(out.size(), cloud->size());
    EXPECT_EQ(out.width, cloud->width);
    EXPECT_EQ(out.height, cloud->height);
    EXPECT_EQ(out.is_dense, !std::isnan(value));
    std::vector<std::uint8_t> gone(cloud->size(), 0);
    for (const auto k : removed)
      gone[static_cast<std::size_t>(k)] = 1;
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const auto& p = out[i];
      const auto& q = (*cloud)[i];
      // Only xyz is filtered; every other field is the input's.
      bool ok = sameBits(p.normal_x, q.normal_x) && sameBits(p.normal_z, q.normal_z);
      if (gone[i])
        ok = ok &&
             (std::isnan(value) ? std::isnan(p.x) && std::isnan(p.y) && std::isnan(p.z)
                                : p.x == value && p.y == value && p.z == value);
      else // returned, or outside the indices: unchanged
        ok = ok && samePoint(p, q);
      mismatches += ok ? 0 : 1;
    }
    EXPECT_EQ(mismatches, 0u) << "user value " << value;
  }
}

} // namespace

// The same contract as pcl::StatisticalOutlierRemoval, checked on both with
// the same cloud and the same setIndices.
TEST(IRLSOutlierRemoval, SameIndicesSemanticsAsStatisticalOutlierRemoval)
{
  const Synthetic s = makeCloud("torus", 2000, 0.05);
  auto indices = std::make_shared<pcl::Indices>();
  for (std::size_t i = 0; i < s.cloud->size(); ++i)
    if (i % 3 != 0)
      indices->push_back(static_cast<pcl::index_t>(i));
  expectFilterIndicesSemantics(
      [] {
        auto f = std::make_shared<IRLSOutlierRemoval<pcl::PointNormal>>(true);
        f->setNumberOfThreads(2);
        f->setComputeSurvivorModel(false);
        return f;
      },
      s.cloud,
      indices,
      "IRLSOutlierRemoval");
  expectFilterIndicesSemantics(
      [] {
        auto f =
            std::make_shared<pcl::StatisticalOutlierRemoval<pcl::PointNormal>>(true);
        f->setMeanK(16);
        f->setStddevMulThresh(1.0);
        return f;
      },
      s.cloud,
      indices,
      "pcl::StatisticalOutlierRemoval");
}

TEST(IRLSOutlierRemoval, IndicesRestrictTheFilter)
{
  const Synthetic s = makeCloud("torus", 2000, 0.05);
  // Every other point.
  auto indices = std::make_shared<pcl::Indices>();
  for (std::size_t i = 0; i < s.cloud->size(); i += 2)
    indices->push_back(static_cast<pcl::index_t>(i));
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(s.cloud);
  f.setIndices(indices);
  f.setComputeSurvivorModel(false);
  pcl::Indices kept;
  f.filter(kept);
  const pcl::Indices& removed = *f.getRemovedIndices();
  EXPECT_EQ(kept.size() + removed.size(), indices->size());
  for (const auto k : kept)
    EXPECT_EQ(k % 2, 0);
  for (const auto k : removed)
    EXPECT_EQ(k % 2, 0);
  EXPECT_EQ(f.getReport().input_points, indices->size());
  // Same as filtering the subset as a cloud of its own.
  auto subset = std::make_shared<Cloud>();
  pcl::copyPointCloud(*s.cloud, *indices, *subset);
  const pcl::Indices kept_subset = runFilter(subset);
  ASSERT_EQ(kept_subset.size(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i)
    EXPECT_EQ(kept[i], (*indices)[static_cast<std::size_t>(kept_subset[i])]);
}

TEST(IRLSOutlierRemoval, OrganizedCloudKeepOrganized)
{
  const Synthetic s = makeCloud("torus", 1995, 0.05); // 2095 points
  auto organized = std::make_shared<Cloud>(*s.cloud);
  // A few NaN points, as an organized scan has; 2100 = 70 x 30.
  pcl::PointNormal nan_point;
  nan_point.x = nan_point.y = nan_point.z = std::numeric_limits<float>::quiet_NaN();
  while (organized->size() < 2100)
    organized->push_back(nan_point);
  organized->width = 70;
  organized->height = 30;
  organized->is_dense = false;
  ASSERT_TRUE(organized->isOrganized());

  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(organized);
  f.setKeepOrganized(true);
  f.setComputeSurvivorModel(false);
  Cloud out;
  f.filter(out);
  EXPECT_EQ(out.width, 70u);
  EXPECT_EQ(out.height, 30u);
  ASSERT_EQ(out.size(), organized->size());
  EXPECT_FALSE(out.is_dense);
  EXPECT_EQ(f.getReport().non_finite, 5u);
  const auto& removed = *f.getRemovedIndices();
  std::vector<std::uint8_t> is_removed(out.size(), 0);
  for (const auto k : removed)
    is_removed[static_cast<std::size_t>(k)] = 1;
  std::size_t nan_count = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (is_removed[i]) {
      EXPECT_TRUE(std::isnan(out[i].x));
      ++nan_count;
    } else {
      EXPECT_EQ(out[i].x, (*organized)[i].x);
      EXPECT_EQ(out[i].normal_z, (*organized)[i].normal_z);
    }
  }
  EXPECT_GT(nan_count, 5u); // the NaN points and the outliers
}

TEST(IRLSOutlierRemoval, OneVersusTwoThreadsIdentical)
{
  const Synthetic s = makeCloud("torus", 2000, 0.1);
  IRLSOutlierRemoval<pcl::PointNormal> one(true), two(true);
  for (auto* f : {&one, &two}) {
    f->setInputCloud(s.cloud);
    f->setNumberOfThreads(f == &one ? 1 : 2);
  }
  pcl::Indices a, b;
  one.filter(a);
  two.filter(b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(*one.getRemovedIndices(), *two.getRemovedIndices());
  EXPECT_EQ(one.getRemovalReasons(), two.getRemovalReasons());
  const auto ma = one.getCurvatureModel(), mb = two.getCurvatureModel();
  ASSERT_TRUE(ma && mb);
  ASSERT_EQ(ma->size(), mb->size());
  for (std::size_t i = 0; i < ma->size(); ++i) {
    const auto wa = ma->regionWeights(i), wb = mb->regionWeights(i);
    ASSERT_EQ(wa.size(), wb.size());
    for (std::size_t k = 0; k < wa.size(); ++k)
      ASSERT_EQ(wa[k], wb[k]);
  }
}

// The votes read no umbilic or flat flag, so the estimator's umbilic test
// (its covariance and the test across scales, which set only those) cannot
// change what is removed: the pipeline and the tools switch it off for the
// filter's estimates (IRLSOutlierOptions::votesOnly: UmbilicRule::None).
TEST(IRLSOutlierRemoval, UmbilicTestAcrossScalesChangesNothingRemoved)
{
  for (const char* shape : {"torus", "cube"}) {
    const Synthetic s = makeCloud(shape, 3000, 0.1);
    IRLSOutlierRemoval<pcl::PointNormal> wide(true), narrow(true);
    locus::IRLSOutlierOptions o;
    o.max_iterations = 2; // a second round on the survivors too
    ASSERT_GT(o.curvature_options.umbilic_max_factor,
              o.curvature_options.region_factor);
    wide.setOptions(o);
    const locus::IRLSOutlierOptions votes = o.votesOnly();
    EXPECT_EQ(votes.curvature_options.umbilic_max_factor, 0.0);
    EXPECT_EQ(votes.curvature_options.umbilic_rule, locus::UmbilicRule::None);
    EXPECT_EQ(votes.max_iterations, o.max_iterations); // the rest kept
    narrow.setOptions(votes);
    pcl::Indices a, b;
    for (auto* f : {&wide, &narrow}) {
      f->setInputCloud(s.cloud);
      f->setNumberOfThreads(2);
      f->filter(f == &wide ? a : b);
    }
    EXPECT_EQ(a, b) << shape;
    EXPECT_EQ(wide.getRemovalReasons(), narrow.getRemovalReasons()) << shape;
    EXPECT_GT(wide.getRemovedIndices()->size(), 100u) << shape;
    // The flags do differ: the test had work to skip.
    const auto ma = wide.getInputModel(), mb = narrow.getInputModel();
    ASSERT_TRUE(ma && mb);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ma->size(); ++i)
      differ += (*ma)[i].flags != (*mb)[i].flags;
    EXPECT_GT(differ, 0u) << shape;
  }
}

TEST(IRLSOutlierRemoval, GivenModelGivesTheSameResult)
{
  const Synthetic s = makeCloud("sphere", 2000, 0.05);
  locus::RobustCurvatureEstimation<pcl::PointNormal,
                                   pcl::PointNormal,
                                   pcl::PrincipalCurvatures>
      est(2);
  est.setInputCloud(s.cloud);
  est.setInputNormals(s.cloud);
  est.setPasses(2); // as the filter's own estimates
  pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
  est.compute(curvatures);

  IRLSOutlierRemoval<pcl::PointNormal> given(true);
  given.setInputCloud(s.cloud);
  ASSERT_TRUE(given.setCurvatureModel(est.getModel()));
  given.setComputeSurvivorModel(false);
  pcl::Indices a;
  given.filter(a);
  EXPECT_EQ(given.getReport().estimations, 0);
  EXPECT_EQ(given.getInputModel(), est.getModel());
  EXPECT_EQ(runFilter(s.cloud), a);
}

TEST(IRLSOutlierRemoval, IterationsReestimateOnTheSurvivors)
{
  const Synthetic s = makeCloud("torus", 2000, 0.2);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(s.cloud);
  f.setMaxIterations(3);
  pcl::Indices kept;
  f.filter(kept);
  const auto& r = f.getReport();
  EXPECT_GE(r.iterations, 1);
  EXPECT_LE(r.iterations, 3);
  if (r.iterations < 3) {
    EXPECT_TRUE(r.converged);
  }
  ASSERT_TRUE(f.getCurvatureModel());
  Cloud survivors;
  pcl::copyPointCloud(*s.cloud, kept, survivors);
  EXPECT_TRUE(f.getCurvatureModel()->matches(survivors));
  const auto sc = outlierScore(s.synth, kept);
  EXPECT_GE(sc.precision, 0.95);
  EXPECT_GE(sc.recall, 0.95);
}

TEST(IRLSOutlierRemoval, OtherPointTypes)
{
  const Synthetic s = makeCloud("sphere", 1500, 0.05);
  pcl::PointCloud<pcl::PointXYZRGBNormal>::Ptr rgb(
      new pcl::PointCloud<pcl::PointXYZRGBNormal>);
  pcl::PointCloud<locus::PointCurvature>::Ptr curv(
      new pcl::PointCloud<locus::PointCurvature>);
  pcl::copyPointCloud(*s.cloud, *rgb);
  pcl::copyPointCloud(*s.cloud, *curv);
  const pcl::Indices reference = runFilter(s.cloud);
  IRLSOutlierRemoval<pcl::PointXYZRGBNormal> f_rgb;
  f_rgb.setInputCloud(rgb);
  f_rgb.setComputeSurvivorModel(false);
  pcl::Indices a;
  f_rgb.filter(a);
  IRLSOutlierRemoval<locus::PointCurvature> f_curv;
  f_curv.setInputCloud(curv);
  f_curv.setComputeSurvivorModel(false);
  pcl::Indices b;
  f_curv.filter(b);
  EXPECT_EQ(a, reference);
  EXPECT_EQ(b, reference);
}

// ---- Bad input -------------------------------------------------------------------

TEST(IRLSOutlierRemoval, EmptyCloud)
{
  auto empty = std::make_shared<Cloud>();
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(empty);
  pcl::Indices kept;
  f.filter(kept);
  EXPECT_TRUE(kept.empty());
  EXPECT_TRUE(f.getRemovedIndices()->empty());
  EXPECT_EQ(f.getReport().removed, 0u);
  EXPECT_FALSE(f.getCurvatureModel());
}

TEST(IRLSOutlierRemoval, NonFinitePointsAndZeroNormalsAreRemovedAndCounted)
{
  const Synthetic s = makeCloud("torus", 2000, 0.0);
  auto cloud = std::make_shared<Cloud>(*s.cloud);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  (*cloud)[10].x = nan;                                          // NaN xyz
  (*cloud)[20].z = std::numeric_limits<float>::infinity();       // infinite xyz
  (*cloud)[30].normal_y = nan;                                   // NaN normal
  (*cloud)[40].getNormalVector3fMap() = Eigen::Vector3f::Zero(); // zero normal
  cloud->is_dense = false;
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(cloud);
  f.setComputeSurvivorModel(false);
  pcl::Indices kept;
  f.filter(kept);
  EXPECT_EQ(f.getReport().non_finite, 4u);
  const auto& removed = *f.getRemovedIndices();
  for (const pcl::index_t k : {10, 20, 30, 40}) {
    EXPECT_NE(std::find(removed.begin(), removed.end(), k), removed.end());
    EXPECT_EQ(f.getRemovalReasons()[static_cast<std::size_t>(k)],
              OutlierReason::NonFinite);
  }
  // The rest of a clean torus survives almost entirely.
  EXPECT_GT(kept.size(), cloud->size() * 99 / 100);
}

TEST(IRLSOutlierRemoval, ModelOfAnotherCloudIsRejected)
{
  const Synthetic a = makeCloud("sphere", 800, 0.0, 0.0, 0.25, 1);
  const Synthetic b = makeCloud("sphere", 800, 0.0, 0.0, 0.25, 2);
  locus::RobustCurvatureEstimation<pcl::PointNormal,
                                   pcl::PointNormal,
                                   pcl::PrincipalCurvatures>
      est;
  est.setInputCloud(a.cloud);
  est.setInputNormals(a.cloud);
  pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
  est.compute(curvatures);

  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(b.cloud);
  EXPECT_FALSE(f.setCurvatureModel(est.getModel())); // same size, other cloud
  // Set before the input: caught at filter time.
  IRLSOutlierRemoval<pcl::PointNormal> g(true);
  EXPECT_TRUE(g.setCurvatureModel(est.getModel()));
  g.setInputCloud(b.cloud);
  pcl::Indices kept;
  g.filter(kept);
  EXPECT_TRUE(kept.empty());
  EXPECT_FALSE(g.getReport().success);
  // The model of its own cloud is taken.
  g.setInputCloud(a.cloud);
  g.filter(kept);
  EXPECT_TRUE(g.getReport().success);
  EXPECT_GT(kept.size(), a.cloud->size() * 9 / 10);
}

TEST(IRLSOutlierRemoval, InvalidOptions)
{
  const Synthetic s = makeCloud("sphere", 500, 0.0);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(s.cloud);
  f.setVoteFraction(1.5);
  pcl::Indices kept;
  f.filter(kept);
  EXPECT_TRUE(kept.empty());
  EXPECT_FALSE(f.getReport().success);
  f.setVoteFraction(0.5);
  f.setMaxIterations(0);
  f.filter(kept);
  EXPECT_FALSE(f.getReport().success);
}

TEST(IRLSOutlierRemoval, ProgressAndCancellation)
{
  const Synthetic s = makeCloud("sphere", 1000, 0.0);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(s.cloud);
  double last = -1.0;
  bool monotone = true;
  f.setProgressCallback([&](double p) {
    monotone = monotone && p >= last;
    last = p;
    return true;
  });
  pcl::Indices kept;
  f.filter(kept);
  EXPECT_TRUE(monotone);
  EXPECT_DOUBLE_EQ(last, 1.0);
  f.setProgressCallback([](double) { return false; });
  f.filter(kept);
  EXPECT_TRUE(kept.empty());
  EXPECT_FALSE(f.getReport().success);
}

// ---- Options -------------------------------------------------------------------

namespace {

using FilterOptions = locus::IRLSOutlierOptions;
#define LOCUS_BAD(field, ...) LOCUS_BAD_OPTION(FilterOptions, field, __VA_ARGS__)

/// Every rule of checkOptions(IRLSOutlierOptions), and the estimator's
/// options it holds.
std::vector<BadOption<FilterOptions>>
badFilterOptions()
{
  return joinBad<FilterOptions>({LOCUS_BAD(vote_fraction, 1.0, -0.1, kNaN),
                                 LOCUS_BAD(max_voter_scale, kNaN),
                                 LOCUS_BAD(weight_threshold, -0.1, kNaN),
                                 LOCUS_BAD(normal_tolerance, 90.0, -1.0, kNaN),
                                 LOCUS_BAD(height_band, 0.0, kNaN),
                                 LOCUS_BAD(height_floor, -1.0, kNaN),
                                 LOCUS_BAD(isolated_minimum_neighbourhood, -1),
                                 LOCUS_BAD(isolation_radius, -1.0, kNaN),
                                 LOCUS_BAD(min_component_fraction, 1.5, -0.1, kNaN),
                                 LOCUS_BAD(component_distance, -1.0, kNaN),
                                 LOCUS_BAD(spacing, -1.0, kNaN),
                                 LOCUS_BAD(max_iterations, 0),
                                 LOCUS_BAD(curvature_options.candidates, 2),
                                 LOCUS_BAD(curvature_options.region_factor, 0.0),
                                 LOCUS_BAD(curvature_options.tolerance, kNaN),
                                 LOCUS_BAD(curvature_options.passes, 0)});
}

#undef LOCUS_BAD

} // namespace

TEST(IRLSOutlierRemoval, DefaultOptionsValidate)
{
  const Synthetic s = makeCloud("sphere", 800, 0.0);
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  expectDefaultsValidate(
      f, [&](IRLSOutlierRemoval<pcl::PointNormal>& g) { g.setInputCloud(s.cloud); });
  pcl::Indices kept;
  f.filter(kept);
  expectAccepted(f.getReport());
  EXPECT_FALSE(kept.empty());
}

// Each bad option is refused by validate() with its name; filter() returns
// nothing (positive or negative), removes nothing and says which option.
TEST(IRLSOutlierRemoval, RejectsEachBadOption)
{
  using Stage = IRLSOutlierRemoval<pcl::PointNormal>;
  const Synthetic s = makeCloud("sphere", 500, 0.0);
  for (const bool negative : {false, true})
    expectRejectsEachBadOption<Stage>(
        badFilterOptions(),
        true,
        [&](Stage& f) {
          f.setInputCloud(s.cloud);
          f.setNegative(negative);
        },
        [](Stage& f, const std::string& name) {
          pcl::Indices kept{1, 2, 3}; // filter() must clear it
          f.filter(kept);
          EXPECT_TRUE(kept.empty()) << name;
          EXPECT_TRUE(f.getRemovedIndices()->empty()) << name;
          EXPECT_FALSE(f.getCurvatureModel()) << name;
          expectRefused(f.getReport(), name);
          EXPECT_EQ(f.getReport().removed, 0u) << name;
        });
}

// ---- Setters -------------------------------------------------------------------

namespace {

/// A torus of 4k points with 5% uniform and 5% blob outliers and its model
/// (two passes, as the filter's own), shared by the setter tests.
struct SetterCase
{
  Synthetic s;
  locus::CurvatureModel::ConstPtr model;
};

const SetterCase&
setterCase()
{
  static const SetterCase c = [] {
    SetterCase k;
    k.s = makeCloud("torus", 4000, 0.05, 0.05);
    k.model = modelOf(k.s.cloud, 2, 2);
    return k;
  }();
  return c;
}

/// One filter() on the setter case with the model given and no survivor model
/// (no estimate), after `edit`.
struct FilterRun
{
  locus::IRLSOutlierReport report;
  locus::IRLSOutlierOptions options;
  std::vector<OutlierReason> reasons;
};

template <typename Edit>
FilterRun
filterWith(Edit edit)
{
  const SetterCase& c = setterCase();
  IRLSOutlierRemoval<pcl::PointNormal> f(true);
  f.setInputCloud(c.s.cloud);
  f.setNumberOfThreads(2);
  f.setComputeSurvivorModel(false);
  EXPECT_TRUE(f.setCurvatureModel(c.model));
  edit(f);
  pcl::Indices kept;
  f.filter(kept);
  EXPECT_TRUE(f.getReport().success) << f.getReport().message;
  EXPECT_EQ(f.getReport().estimations, 0);
  return {f.getReport(), f.getOptions(), f.getRemovalReasons()};
}

using Filter = IRLSOutlierRemoval<pcl::PointNormal>;

} // namespace

// The vote rules. Measured at the defaults: 362 removed, 304 voted out, 13
// isolated, 4 unsupported, 41 small components.
TEST(IRLSOutlierRemoval, VoteSettersTakeEffect)
{
  const FilterRun base = filterWith([](Filter&) {});
  ASSERT_GT(base.report.voted_out, 100u);

  // A lower fraction of "outlier" votes suffices: more voted out (measured
  // 367); a higher one: fewer (225).
  const auto low = filterWith([](Filter& f) { f.setVoteFraction(0.2); });
  EXPECT_EQ(low.options.vote_fraction, 0.2);
  EXPECT_GT(low.report.voted_out, base.report.voted_out);
  const auto high = filterWith([](Filter& f) { f.setVoteFraction(0.9); });
  EXPECT_LT(high.report.voted_out, base.report.voted_out);
  // Every point a fit uses votes, zero weights included: more voted out (321).
  const auto used =
      filterWith([](Filter& f) { f.setVoteScope(locus::OutlierVoteScope::Used); });
  EXPECT_EQ(used.options.vote_scope, locus::OutlierVoteScope::Used);
  EXPECT_GT(used.report.voted_out, base.report.voted_out);
  // Weighted votes: another count (306), other reasons.
  const auto weighted = filterWith([](Filter& f) { f.setWeightedVotes(true); });
  EXPECT_TRUE(weighted.options.weighted_votes);
  EXPECT_NE(weighted.reasons, base.reasons);
  EXPECT_NE(weighted.report.voted_out, base.report.voted_out);
  // Hardly any reliable fit: most points unsupported (1142); every fit
  // votes (<= 0): the unreliable ones accept outliers, fewer go (278 removed).
  const auto strict = filterWith([](Filter& f) { f.setMaxVoterScale(0.05); });
  EXPECT_EQ(strict.options.max_voter_scale, 0.05);
  EXPECT_GT(strict.report.unsupported, base.report.unsupported + 500);
  const auto everyone = filterWith([](Filter& f) { f.setMaxVoterScale(0.0); });
  EXPECT_LT(everyone.report.removed, base.report.removed);
  // A higher weight threshold turns more weights to zero: more voted out
  // (320); the literal > 0: fewer (296).
  const auto threshold = filterWith([](Filter& f) { f.setWeightThreshold(0.5); });
  EXPECT_EQ(threshold.options.weight_threshold, 0.5);
  EXPECT_GT(threshold.report.voted_out, base.report.voted_out);
  const auto literal = filterWith([](Filter& f) { f.setWeightThreshold(0.0); });
  EXPECT_LT(literal.report.voted_out, base.report.voted_out);
  // A wider normal tolerance accepts more: fewer voted out (294).
  const auto tolerant = filterWith([](Filter& f) { f.setNormalTolerance(45.0); });
  EXPECT_EQ(tolerant.options.normal_tolerance, 45.0);
  EXPECT_LT(tolerant.report.voted_out, base.report.voted_out);
}

// The acceptance rules (height test).
TEST(IRLSOutlierRemoval, AcceptanceSettersTakeEffect)
{
  const FilterRun base = filterWith([](Filter&) {});
  // The weight test alone keeps the outliers whose normals agree: fewer
  // removed (217); the height test alone: fewer voted out (269).
  const auto weight =
      filterWith([](Filter& f) { f.setAcceptance(locus::OutlierAcceptance::Weight); });
  EXPECT_EQ(weight.options.acceptance, locus::OutlierAcceptance::Weight);
  EXPECT_LT(weight.report.removed, 0.8 * base.report.removed);
  const auto height =
      filterWith([](Filter& f) { f.setAcceptance(locus::OutlierAcceptance::Height); });
  EXPECT_EQ(height.options.acceptance, locus::OutlierAcceptance::Height);
  EXPECT_LT(height.report.voted_out, base.report.voted_out);
  // A narrow band rejects surface points too (1440 voted out); a wide one
  // keeps outliers (194).
  const auto narrow = filterWith([](Filter& f) { f.setHeightBand(1.0); });
  EXPECT_EQ(narrow.options.height_band, 1.0);
  EXPECT_GT(narrow.report.voted_out, 2 * base.report.voted_out);
  const auto wide = filterWith([](Filter& f) { f.setHeightBand(20.0); });
  EXPECT_LT(wide.report.voted_out, base.report.voted_out);
  // A floor of one h_i under the heights' scale: a wider band (179).
  const auto floor = filterWith([](Filter& f) { f.setHeightFloor(1.0); });
  EXPECT_EQ(floor.options.height_floor, 1.0);
  EXPECT_LT(floor.report.voted_out, base.report.voted_out);
}

// The isolated-point and component rules.
TEST(IRLSOutlierRemoval, IsolationAndComponentSettersTakeEffect)
{
  const FilterRun base = filterWith([](Filter&) {});
  ASSERT_GT(base.report.small_components, 0u);
  // A larger minimum neighbourhood isolates more boundary points (20).
  const auto minimum =
      filterWith([](Filter& f) { f.setIsolatedMinimumNeighbourhood(6); });
  EXPECT_EQ(minimum.options.isolated_minimum_neighbourhood, 6);
  EXPECT_GT(minimum.report.isolated_boundary, base.report.isolated_boundary);
  // An isolation radius of 1.5 h isolates many points (626), 0 fewer (11).
  const auto radius = filterWith([](Filter& f) { f.setIsolationRadius(1.5); });
  EXPECT_EQ(radius.options.isolation_radius, 1.5);
  EXPECT_GT(radius.report.isolated_boundary, 10 * base.report.isolated_boundary);
  const auto no_radius = filterWith([](Filter& f) { f.setIsolationRadius(0.0); });
  EXPECT_LT(no_radius.report.isolated_boundary, base.report.isolated_boundary);
  // The extensions off.
  const auto supported = filterWith([](Filter& f) { f.setRemoveUnsupported(false); });
  EXPECT_FALSE(supported.options.remove_unsupported);
  EXPECT_GT(base.report.unsupported, 0u);
  EXPECT_EQ(supported.report.unsupported, 0u);
  const auto no_components =
      filterWith([](Filter& f) { f.setComponentRemoval(false); });
  EXPECT_FALSE(no_components.options.component_removal);
  EXPECT_EQ(no_components.report.small_components, 0u);
  EXPECT_EQ(no_components.report.components_removed, 0u);
  // The small components left here are single points: small below 2 points
  // (or 0.05% of 4400) they go, below 1 point (or a zero fraction) none is small.
  const auto sized = [](std::size_t points, double fraction) {
    return filterWith([&](Filter& f) {
      f.setMinComponentPoints(points);
      f.setMinComponentFraction(fraction);
    });
  };
  const auto by_points = sized(2, 0.0);
  EXPECT_EQ(by_points.options.min_component_points, 2u);
  EXPECT_EQ(by_points.options.min_component_fraction, 0.0);
  EXPECT_EQ(by_points.report.small_components, base.report.small_components);
  EXPECT_EQ(sized(1, 0.0).report.small_components, 0u);
  const auto by_fraction = sized(0, 0.0005);
  EXPECT_EQ(by_fraction.options.min_component_fraction, 0.0005);
  EXPECT_EQ(by_fraction.report.small_components, base.report.small_components);
  EXPECT_EQ(sized(0, 0.0).report.small_components, 0u);
  // Small components at any distance go (57); none is far enough at 20 h.
  const auto near = filterWith([](Filter& f) { f.setComponentDistance(0.0); });
  EXPECT_EQ(near.options.component_distance, 0.0);
  EXPECT_GT(near.report.small_components, base.report.small_components);
  const auto far = filterWith([](Filter& f) { f.setComponentDistance(20.0); });
  EXPECT_EQ(far.report.small_components, 0u);
  // Mutual edges only: fewer links, more small components (52).
  const auto mutual = filterWith(
      [](Filter& f) { f.setComponentEdges(locus::OutlierComponentEdges::Mutual); });
  EXPECT_EQ(mutual.options.component_edges, locus::OutlierComponentEdges::Mutual);
  EXPECT_GT(mutual.report.components_removed, base.report.components_removed);
  // The spacing of the length rules: 3x the measured one (0.0326) puts every
  // small component within the component distance (3 left).
  const auto spacing = filterWith([&](Filter& f) { f.setSpacing(0.1); });
  EXPECT_EQ(spacing.options.spacing, 0.1);
  EXPECT_EQ(spacing.report.spacing, 0.1);
  EXPECT_LT(spacing.report.small_components, base.report.small_components / 4);
}

// The setters of the estimates the filter runs itself.
TEST(IRLSOutlierRemoval, EstimateSettersTakeEffect)
{
  const Synthetic s = makeCloud("torus", 2000, 0.1);
  const auto run = [&](auto edit) {
    auto f = std::make_unique<Filter>(true);
    f->setInputCloud(s.cloud);
    f->setNumberOfThreads(2);
    edit(*f);
    pcl::Indices kept;
    f->filter(kept);
    EXPECT_TRUE(f->getReport().success);
    return f;
  };
  const auto base = run([](Filter&) {});
  EXPECT_EQ(base->getReport().estimations, 2); // the votes and the survivors
  ASSERT_TRUE(base->getCurvatureModel());
  // No survivor model: one estimate less, no model of the survivors.
  const auto no_model = run([](Filter& f) { f.setComputeSurvivorModel(false); });
  EXPECT_FALSE(no_model->getOptions().compute_survivor_model);
  EXPECT_EQ(no_model->getReport().estimations, 1);
  EXPECT_FALSE(no_model->getCurvatureModel());
  // More rounds: a second estimate on the survivors, more removed.
  const auto rounds = run([](Filter& f) {
    f.setMaxIterations(3);
    f.setComputeSurvivorModel(false);
  });
  EXPECT_EQ(rounds->getOptions().max_iterations, 3);
  EXPECT_GT(rounds->getReport().iterations, 1);
  EXPECT_GE(rounds->getReport().removed, base->getReport().removed);
  // The estimator's options reach its estimates: smaller operating regions.
  locus::RobustCurvatureOptions small;
  small.region_factor = 2.0;
  const auto curvature = run([&](Filter& f) {
    f.setCurvatureOptions(small);
    f.setComputeSurvivorModel(false);
  });
  EXPECT_EQ(curvature->getOptions().curvature_options.region_factor, 2.0);
  const auto meanRegion = [](const locus::CurvatureModel& m) {
    double sum = 0.0;
    for (std::size_t i = 0; i < m.size(); ++i)
      sum += static_cast<double>(m.regionIndices(i).size());
    return sum / static_cast<double>(m.size());
  };
  EXPECT_LT(meanRegion(*curvature->getInputModel()),
            0.7 * meanRegion(*base->getInputModel()));
  // A spacing given reaches the estimator too.
  const double h = base->getInputModel()->spacing();
  const auto spacing = run([&](Filter& f) {
    f.setSpacing(1.5 * h);
    f.setComputeSurvivorModel(false);
  });
  EXPECT_DOUBLE_EQ(spacing->getInputModel()->spacing(), 1.5 * h);
  EXPECT_DOUBLE_EQ(spacing->getReport().spacing, 1.5 * h);
}

// The complete region (a tile of a larger scan): a small far component with a
// point within component_distance h of the region's faces may go on beyond
// them, so it stays; one wholly inside still goes. Here the region ends at
// the plane x = 0 (infinite elsewhere).
TEST(IRLSOutlierRemoval, CompleteRegionKeepsComponentsAtItsFaces)
{
  const FilterRun base = filterWith([](Filter&) {});
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::AlignedBox3d region(Eigen::Vector3d::Constant(-inf),
                                   Eigen::Vector3d(0.0, inf, inf));
  const FilterRun cut = filterWith([&](Filter& f) {
    locus::IRLSOutlierOptions o = f.getOptions();
    o.complete_region = region;
    f.setOptions(o);
  });
  const Cloud& cloud = *setterCase().s.cloud;
  const double far = base.options.component_distance * base.report.spacing;
  std::size_t inside = 0, near_face = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (base.reasons[i] != OutlierReason::SmallComponent)
      continue;
    if (cloud[i].x < -far - 0.2) // wholly inside: the same verdict
      inside += cut.reasons[i] == OutlierReason::SmallComponent;
    if (cloud[i].x >= -far)
      ++near_face;
  }
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud[i].x >= -far) {
      EXPECT_NE(cut.reasons[i], OutlierReason::SmallComponent) << i;
    }
  }
  EXPECT_GT(near_face, 0u);
  EXPECT_GT(inside, 0u);
  EXPECT_LT(cut.report.small_components, base.report.small_components);
  // The whole space as the region changes nothing.
  const FilterRun whole = filterWith([&](Filter& f) {
    locus::IRLSOutlierOptions o = f.getOptions();
    o.complete_region = Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-inf),
                                            Eigen::Vector3d::Constant(inf));
    f.setOptions(o);
  });
  EXPECT_EQ(whole.reasons, base.reasons);
  // A NaN bound is refused.
  locus::IRLSOutlierOptions bad;
  bad.complete_region =
      Eigen::AlignedBox3d(Eigen::Vector3d(std::nan(""), 0, 0), Eigen::Vector3d::Ones());
  Filter f(true);
  f.setOptions(bad);
  std::string message;
  EXPECT_FALSE(f.validate(&message));
  EXPECT_NE(message.find("complete_region"), std::string::npos) << message;
}

// A spacing given to the filter's estimates wins over the rules' spacing.
TEST(IRLSOutlierRemoval, EstimateSpacingWinsOverTheRulesSpacing)
{
  const Synthetic s = makeCloud("torus", 3000, 0.05);
  const double h = locus::meanSpacing(*s.cloud);
  IRLSOutlierRemoval<pcl::PointNormal> a(true), b(true);
  locus::IRLSOutlierOptions oa;
  oa.spacing = 2.0 * h;
  locus::IRLSOutlierOptions ob = oa;
  ob.curvature_options.spacing = h;
  a.setOptions(oa);
  b.setOptions(ob);
  runFilter(s.cloud, &a);
  runFilter(s.cloud, &b);
  ASSERT_TRUE(a.getReport().success && b.getReport().success);
  EXPECT_EQ(a.getReport().spacing, 2.0 * h);
  EXPECT_EQ(b.getReport().spacing, 2.0 * h);
  ASSERT_TRUE(a.getInputModel() && b.getInputModel());
  EXPECT_DOUBLE_EQ(a.getInputModel()->spacing(), 2.0 * h);
  EXPECT_DOUBLE_EQ(b.getInputModel()->spacing(), h);
}
