/// \file test_generator.cpp
/// \brief generate(): spacing of the reference torus, noise levels, outliers,
/// blobs, holes, density variation, PCA normals and determinism.
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

using locus::synth::generate;
using locus::synth::GeneratorOptions;
using locus::synth::LengthUnit;
using locus::synth::makeShape;
using locus::synth::meanNearestNeighbourDistance;
using locus::synth::NormalMode;
using locus::synth::Shape;
using locus::synth::SynthCloud;
using locus::synth::SynthPoint;

namespace {

GeneratorOptions
exactOptions()
{
  GeneratorOptions o;
  o.normals = NormalMode::Exact;
  return o;
}

std::size_t
countOutliers(const SynthCloud& cloud)
{
  std::size_t n = 0;
  for (const SynthPoint& p : cloud.points)
    n += p.outlier;
  return n;
}

} // namespace

TEST(Generator, MeanNearestNeighbourDistanceOfAGrid)
{
  std::vector<Eigen::Vector3d> grid, far;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      grid.emplace_back(0.1 * i, 0.1 * j, 0.0);
      far.push_back(grid.back() + Eigen::Vector3d(1e6, -1e6, 1e6));
    }
  EXPECT_NEAR(meanNearestNeighbourDistance(grid), 0.1, 1e-9);
  EXPECT_NEAR(meanNearestNeighbourDistance(far), 0.1, 1e-6);
  EXPECT_EQ(meanNearestNeighbourDistance({}), 0.0);
  EXPECT_EQ(meanNearestNeighbourDistance({Eigen::Vector3d::Zero()}), 0.0);
}

TEST(Generator, ReferenceTorusSpacing)
{
  const Shape::Ptr torus = makeShape("torus", {});
  const SynthCloud cloud = generate(*torus, exactOptions());
  ASSERT_EQ(cloud.points.size(), 20000u);
  EXPECT_EQ(cloud.shape, "torus");
  EXPECT_EQ(cloud.parameters, torus->parameters());
  // QUALITY.md: h = 0.01395 on the reference torus, diagonal 4.04.
  EXPECT_NEAR(cloud.spacing / 0.01395, 1.0, 0.02) << cloud.spacing;
  EXPECT_NEAR(cloud.diagonal, 4.04, 0.001);
  EXPECT_EQ(cloud.noise_sigma, 0.0);
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const SynthPoint& p = cloud.points[i];
    ASSERT_EQ(p.index, i);
    ASSERT_FALSE(p.outlier);
    ASSERT_EQ(p.position, p.truth.position);
    ASSERT_EQ(p.normal, p.truth.normal);
  }
}

TEST(Generator, NoiseLevelAsRequested)
{
  const Shape::Ptr torus = makeShape("torus", {});
  GeneratorOptions o = exactOptions();
  o.noise = 0.5;
  const SynthCloud cloud = generate(*torus, o);
  EXPECT_NEAR(cloud.noise_sigma, 0.5 * cloud.spacing, 1e-15);
  double sum = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const SynthPoint& p : cloud.points) {
    const Eigen::Vector3d d = p.position - p.truth.position;
    sum += d.squaredNorm();
    mean += d;
  }
  const double n = static_cast<double>(cloud.points.size());
  EXPECT_NEAR(std::sqrt(sum / (3.0 * n)) / cloud.noise_sigma, 1.0, 0.02);
  EXPECT_LT((mean / n).norm(), 0.05 * cloud.noise_sigma);

  o.points = 2000;
  o.noise = 0.005;
  o.noise_unit = LengthUnit::Diagonal;
  EXPECT_NEAR(generate(*torus, o).noise_sigma,
              0.005 * torus->boundingBox().diagonal().norm(),
              1e-15);
  o.noise = 0.01;
  o.noise_unit = LengthUnit::Absolute;
  const SynthCloud absolute = generate(*torus, o);
  EXPECT_EQ(absolute.noise_sigma, 0.01);
  // The RMS distance to the surface of noisy points is about sigma (the
  // normal component of the noise).
  std::vector<Eigen::Vector3d> positions;
  for (const SynthPoint& p : absolute.points)
    positions.push_back(p.position);
  EXPECT_NEAR(locus::synth::rmsDistance(*torus, positions) / 0.01, 1.0, 0.08);
}

TEST(Generator, Deterministic)
{
  const Shape::Ptr shape = makeShape("saddle", {});
  GeneratorOptions o;
  o.points = 3000;
  o.noise = 0.3;
  o.outlier_fraction = 0.05;
  o.blob_fraction = 0.02;
  o.holes = 2;
  o.density_variation = 1.0;
  const SynthCloud a = generate(*shape, o);
  const SynthCloud b = generate(*shape, o);
  ASSERT_EQ(a.points.size(), b.points.size());
  EXPECT_EQ(a.spacing, b.spacing);
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    ASSERT_EQ(a.points[i].position, b.points[i].position);
    ASSERT_EQ(a.points[i].normal, b.points[i].normal);
    ASSERT_EQ(a.points[i].outlier, b.points[i].outlier);
    ASSERT_EQ(a.points[i].index, b.points[i].index);
  }
  o.seed = 8;
  const SynthCloud c = generate(*shape, o);
  std::size_t same = 0;
  for (std::size_t i = 0; i < std::min(a.points.size(), c.points.size()); ++i)
    same += a.points[i].position == c.points[i].position;
  EXPECT_EQ(same, 0u);
  // Exact and PCA normals see the same positions.
  o.seed = 7;
  o.normals = NormalMode::Exact;
  const SynthCloud d = generate(*shape, o);
  for (std::size_t i = 0; i < a.points.size(); ++i)
    ASSERT_EQ(a.points[i].position, d.points[i].position);
}

TEST(Generator, UniformOutliers)
{
  const Shape::Ptr torus = makeShape("torus", {});
  GeneratorOptions o = exactOptions();
  o.points = 10000;
  o.outlier_fraction = 0.05;
  const SynthCloud cloud = generate(*torus, o);
  ASSERT_EQ(cloud.points.size(), 10500u);
  EXPECT_EQ(countOutliers(cloud), 500u);
  Eigen::AlignedBox3d box = torus->boundingBox();
  const double margin = 0.05 * cloud.diagonal;
  Eigen::AlignedBox3d grown(box.min() - Eigen::Vector3d::Constant(margin),
                            box.max() + Eigen::Vector3d::Constant(margin));
  std::size_t outside_box = 0, first_inlier = cloud.points.size();
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const SynthPoint& p = cloud.points[i];
    if (!p.outlier) {
      first_inlier = std::min(first_inlier, i);
      continue;
    }
    EXPECT_TRUE(grown.contains(p.position));
    outside_box += !box.contains(p.position);
    EXPECT_TRUE(std::isnan(p.truth.k1));
    EXPECT_TRUE(std::isnan(p.truth.position.x()));
    EXPECT_NEAR(p.normal.norm(), 1.0, 1e-12);
  }
  EXPECT_GT(outside_box, 0u);
  // Shuffled: outliers are not all at the end.
  EXPECT_FALSE(cloud.points.front().outlier && cloud.points.back().outlier &&
               first_inlier > 500);
  std::size_t outliers_in_first_half = 0;
  for (std::size_t i = 0; i < cloud.points.size() / 2; ++i)
    outliers_in_first_half += cloud.points[i].outlier;
  EXPECT_GT(outliers_in_first_half, 150u);
  EXPECT_LT(outliers_in_first_half, 350u);
}

TEST(Generator, BlobOutliers)
{
  const Shape::Ptr torus = makeShape("torus", {});
  GeneratorOptions o = exactOptions();
  o.points = 10000;
  o.blob_fraction = 0.0213; // 213 points: 8 full blobs of 25 and one of 13
  const SynthCloud cloud = generate(*torus, o);
  ASSERT_EQ(countOutliers(cloud), 213u);
  const double lo = o.blob_offset_min * cloud.diagonal;
  const double hi = o.blob_offset_max * cloud.diagonal;
  const double sigma = o.blob_radius * cloud.spacing;
  for (const SynthPoint& p : cloud.points) {
    if (!p.outlier)
      continue;
    const double d = torus->distance(p.position);
    EXPECT_GT(d, lo - 5.0 * sigma);
    EXPECT_LT(d, hi + 5.0 * sigma);
  }
  // Points of a blob are close together: each blob point has another outlier
  // within a few blob radii.
  for (const SynthPoint& p : cloud.points) {
    if (!p.outlier)
      continue;
    double nearest = 1e9;
    for (const SynthPoint& q : cloud.points)
      if (q.outlier && q.index != p.index)
        nearest = std::min(nearest, (q.position - p.position).norm());
    EXPECT_LT(nearest, 4.0 * sigma);
  }
}

TEST(Generator, HolesAreEmpty)
{
  const Shape::Ptr plane = makeShape("plane", {});
  GeneratorOptions o = exactOptions();
  o.points = 10000;
  o.holes = 4;
  o.hole_radius = 0.05;
  const SynthCloud cloud = generate(*plane, o);
  ASSERT_EQ(cloud.points.size(), 10000u);
  ASSERT_EQ(cloud.hole_centres.size(), 4u);
  const double radius = 0.05 * cloud.diagonal;
  for (const Eigen::Vector3d& c : cloud.hole_centres) {
    EXPECT_LT(plane->distance(c), 1e-12);
    for (const SynthPoint& p : cloud.points)
      ASSERT_GE((p.truth.position - c).norm(), radius);
  }
  // Without holes the same discs hold points.
  o.holes = 0;
  const SynthCloud full = generate(*plane, o);
  std::size_t inside = 0;
  for (const SynthPoint& p : full.points)
    inside += (p.truth.position - cloud.hole_centres[0]).norm() < radius;
  EXPECT_GT(inside, 20u);
}

TEST(Generator, DensityVariation)
{
  const Shape::Ptr plane = makeShape("plane", {});
  GeneratorOptions o = exactOptions();
  o.density_variation = 3.0;
  const SynthCloud cloud = generate(*plane, o);
  ASSERT_EQ(cloud.points.size(), 20000u);
  double low = 0, high = 0;
  for (const SynthPoint& p : cloud.points) {
    low += p.truth.position.x() < -0.4;
    high += p.truth.position.x() > 0.4;
  }
  // Density 1 + 3 t: slab means t = 0.05 and 0.95.
  EXPECT_NEAR((high / low) / (3.85 / 1.15), 1.0, 0.12);
}

TEST(Generator, PcaNormalsAreOrientedAndAccurate)
{
  const Shape::Ptr torus = makeShape("torus", {});
  GeneratorOptions o; // PCA, k = 16
  const SynthCloud clean = generate(*torus, o);
  double angle = 0.0;
  for (const SynthPoint& p : clean.points) {
    ASSERT_GT(p.normal.dot(p.truth.normal), 0.0);
    angle += std::acos(std::min(1.0, p.normal.dot(p.truth.normal)));
  }
  EXPECT_LT(angle / clean.points.size() * 180.0 / 3.14159265358979, 2.0);

  o.points = 10000;
  o.noise = 0.5;
  o.outlier_fraction = 0.05;
  const SynthCloud noisy = generate(*torus, o);
  for (const SynthPoint& p : noisy.points) {
    EXPECT_NEAR(p.normal.norm(), 1.0, 1e-6);
    if (!p.outlier) {
      ASSERT_GT(p.normal.dot(p.truth.normal), 0.0);
    }
  }
}

TEST(Generator, RejectsBadOptions)
{
  const Shape::Ptr sphere = makeShape("sphere", {});
  GeneratorOptions o;
  o.points = 100;
  o.pca_k = 2;
  EXPECT_THROW(generate(*sphere, o), std::invalid_argument);
  o = GeneratorOptions{};
  o.noise = -1.0;
  EXPECT_THROW(generate(*sphere, o), std::invalid_argument);
  o = GeneratorOptions{};
  o.blob_offset_min = 0.1;
  o.blob_offset_max = 0.05;
  EXPECT_THROW(generate(*sphere, o), std::invalid_argument);
  o = GeneratorOptions{};
  o.points = 0;
  EXPECT_TRUE(generate(*sphere, o).points.empty());
}

// noise_seed: the same clean samples, in the same order, under independent
// noise; 0 keeps the single stream of `seed`.
TEST(Generator, NoiseSeedKeepsTheSamples)
{
  const auto shape = locus::synth::makeShape("sphere", {});
  locus::synth::GeneratorOptions o;
  o.points = 500;
  o.noise = 0.5;
  o.normals = locus::synth::NormalMode::Exact;
  const auto single = locus::synth::generate(*shape, o);
  o.noise_seed = 11;
  const auto a = locus::synth::generate(*shape, o);
  o.noise_seed = 12;
  const auto b = locus::synth::generate(*shape, o);
  ASSERT_EQ(a.points.size(), b.points.size());
  std::size_t moved_apart = 0;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].truth.position, b.points[i].truth.position) << i;
    moved_apart += (a.points[i].position - b.points[i].position).norm() > 1e-9;
  }
  EXPECT_GT(moved_apart, 490u);
  // The separate noise stream changes the noise, not which samples are drawn
  // (their order differs from the single stream's: the shuffle follows it).
  std::vector<double> xs, ys;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    xs.push_back(single.points[i].truth.position.x());
    ys.push_back(a.points[i].truth.position.x());
  }
  std::sort(xs.begin(), xs.end());
  std::sort(ys.begin(), ys.end());
  EXPECT_EQ(xs, ys);
}
