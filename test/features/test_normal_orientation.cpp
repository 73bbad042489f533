/// \file test_normal_orientation.cpp
/// \brief NormalOrientation and estimateOrientedNormals: agreement with exact
/// normals on analytic shapes and the Stanford bunny, seed rules, viewpoint
/// mode, components, bad input, thread count and point-order invariance.
///
/// "Agreement" is the fraction of valid points (finite xyz, finite non-zero
/// oriented normal, finite non-zero reference) whose oriented normal has a
/// positive dot product with the reference normal.
#include "locus_test_support.h"

#include <locus/common/point_types.h>
#include <locus/features/normal_orientation.h>
#include <locus/io/cloud_io.h>
#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

#include <gtest/gtest.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

using namespace locus_test;
using locus::estimateOrientedNormals;
using locus::NormalOrientation;
using locus::NormalOrientationMode;
using locus::OrientedNormalsOptions;
using locus::synth::generate;
using locus::synth::GeneratorOptions;
using locus::synth::LengthUnit;
using locus::synth::makeShape;
using locus::synth::NormalMode;
using locus::synth::Shape;
using locus::synth::SynthCloud;

using References = std::vector<Eigen::Vector3d>;

namespace {

SynthCloud
sample(const std::string& shape,
       std::size_t points,
       double noise_h = 0.0,
       std::uint64_t seed = 7,
       const std::map<std::string, double>& parameters = {})
{
  const Shape::Ptr s = makeShape(shape, parameters);
  EXPECT_TRUE(s != nullptr);
  GeneratorOptions o;
  o.points = points;
  o.noise = noise_h;
  o.noise_unit = LengthUnit::Spacing;
  o.normals = NormalMode::Exact;
  o.seed = seed;
  return generate(*s, o);
}

/// The cloud's positions with the exact normals, each negated at random when
/// `random_signs` (std::mt19937(seed), one bit per point).
Cloud
toCloud(const SynthCloud& s, bool random_signs, std::uint32_t seed = 42)
{
  std::mt19937 mt(seed);
  Cloud cloud;
  for (const auto& p : s.points) {
    pcl::PointNormal q;
    q.x = static_cast<float>(p.position.x());
    q.y = static_cast<float>(p.position.y());
    q.z = static_cast<float>(p.position.z());
    const float sign = random_signs && (mt() & 1u) ? -1.f : 1.f;
    q.normal_x = sign * static_cast<float>(p.truth.normal.x());
    q.normal_y = sign * static_cast<float>(p.truth.normal.y());
    q.normal_z = sign * static_cast<float>(p.truth.normal.z());
    q.curvature = 0.f;
    cloud.push_back(q);
  }
  return cloud;
}

References
truthNormals(const SynthCloud& s)
{
  References r;
  for (const auto& p : s.points)
    r.push_back(p.truth.normal);
  return r;
}

pcl::PointCloud<pcl::PointXYZ>
xyzOf(const Cloud& c)
{
  pcl::PointCloud<pcl::PointXYZ> xyz;
  for (const auto& p : c)
    xyz.push_back(pcl::PointXYZ(p.x, p.y, p.z));
  return xyz;
}

Eigen::Vector3d
normalOf(const pcl::PointNormal& p)
{
  return Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z);
}

/// Fraction of the valid points whose normal agrees with the reference;
/// `valid` (optional) receives how many were valid.
double
agreement(const Cloud& c, const References& ref, std::size_t* valid = nullptr)
{
  EXPECT_EQ(c.size(), ref.size());
  std::size_t n = 0, good = 0;
  for (std::size_t i = 0; i < c.size() && i < ref.size(); ++i) {
    const Eigen::Vector3d x(c[i].x, c[i].y, c[i].z);
    const Eigen::Vector3d v = normalOf(c[i]);
    if (!x.allFinite() || !v.allFinite() || v.squaredNorm() == 0.0 ||
        !ref[i].allFinite() || ref[i].squaredNorm() == 0.0)
      continue;
    ++n;
    good += v.dot(ref[i]) > 0.0 ? 1 : 0;
  }
  if (valid)
    *valid = n;
  return n ? static_cast<double>(good) / static_cast<double>(n) : 0.0;
}

/// Normal of `after` equals that of `before` or its exact negation.
bool
sameOrNegated(const pcl::PointNormal& before, const pcl::PointNormal& after)
{
  const bool same = sameBits(before.normal_x, after.normal_x) &&
                    sameBits(before.normal_y, after.normal_y) &&
                    sameBits(before.normal_z, after.normal_z);
  const bool negated = sameBits(-before.normal_x, after.normal_x) &&
                       sameBits(-before.normal_y, after.normal_y) &&
                       sameBits(-before.normal_z, after.normal_z);
  return same || negated;
}

/// Restores OpenMP's thread count at the end of a test.
class ThreadCountGuard
{
public:
#ifdef _OPENMP
  ThreadCountGuard() : saved_(omp_get_max_threads()) {}
  ~ThreadCountGuard()
  {
    omp_set_num_threads(saved_);
  }

private:
  int saved_;
#endif
};

void
setThreads(int n)
{
#ifdef _OPENMP
  omp_set_num_threads(n);
#else
  (void)n;
#endif
}

} // namespace

// ---------------------------------------------------------------------------
// Agreement with the truth.

TEST(NormalOrientation, SphereWithRandomSigns)
{
  const SynthCloud s = sample("sphere", 20000);
  Cloud cloud = toCloud(s, true);
  const References truth = truthNormals(s);
  ASSERT_LT(agreement(cloud, truth), 0.6); // the signs really are scrambled
  NormalOrientation<pcl::PointNormal> orientation;
  ASSERT_TRUE(orientation.orient(cloud));
  const double a = agreement(cloud, truth);
  std::printf("[ sphere, exact normals, random signs ] agreement %.5f\n", a);
  EXPECT_GE(a, 0.999);
  EXPECT_EQ(orientation.getComponentCount(), 1u);
  EXPECT_EQ(orientation.getSkippedCount(), 0u);
  EXPECT_GT(orientation.getFlippedCount(), 5000u);
}

TEST(EstimateOrientedNormals, CleanSphereFromPositions)
{
  const SynthCloud s = sample("sphere", 20000);
  const Cloud exact = toCloud(s, false);
  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(xyzOf(exact), out));
  ASSERT_EQ(out.size(), exact.size());
  const double a = agreement(out, truthNormals(s));
  std::printf("[ sphere r=1, 20k, PCA k=16 ] agreement %.5f\n", a);
  EXPECT_GE(a, 0.999);
  EXPECT_TRUE(out.is_dense);
  for (std::size_t i = 0; i < out.size(); ++i) { // order and positions kept
    ASSERT_TRUE(sameBits(out[i].x, exact[i].x));
    ASSERT_TRUE(sameBits(out[i].z, exact[i].z));
  }
}

TEST(EstimateOrientedNormals, CleanTorus)
{
  const SynthCloud s = sample("torus", 20000);
  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(xyzOf(toCloud(s, false)), out));
  const double a = agreement(out, truthNormals(s));
  std::printf("[ torus clean, PCA k=16 ] agreement %.5f\n", a);
  EXPECT_GE(a, 0.999);
}

TEST(EstimateOrientedNormals, NoisyTorus)
{
  const SynthCloud s = sample("torus", 20000, 0.5);
  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(xyzOf(toCloud(s, false)), out));
  const double a = agreement(out, truthNormals(s));
  std::printf("[ torus noise 0.5 h, PCA k=16 ] agreement %.5f\n", a);
  EXPECT_GE(a, 0.99);
}

TEST(EstimateOrientedNormals, TorusWithRadiusInSpacings)
{
  const SynthCloud s = sample("torus", 20000);
  OrientedNormalsOptions opt;
  opt.radius_h = 3.0;
  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(xyzOf(toCloud(s, false)), out, opt));
  const double a = agreement(out, truthNormals(s));
  std::printf("[ torus clean, PCA radius 3 h ] agreement %.5f\n", a);
  EXPECT_GE(a, 0.999);
}

TEST(EstimateOrientedNormals, TorusFarFromOrigin)
{
  const SynthCloud s = sample("torus", 20000);
  Cloud moved = toCloud(s, false);
  for (auto& p : moved) {
    p.x += 1000.f;
    p.y -= 1000.f;
    p.z += 500.f;
  }
  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(moved, out)); // PointNormal input
  EXPECT_GE(agreement(out, truthNormals(s)), 0.999);
}

/// Area-weighted vertex normals of a mesh (polygons split into fans).
References
vertexNormals(const Cloud& vertices, const std::vector<pcl::Vertices>& faces)
{
  References n(vertices.size(), Eigen::Vector3d::Zero());
  auto at = [&](std::uint32_t i) {
    return Eigen::Vector3d(vertices[i].x, vertices[i].y, vertices[i].z);
  };
  for (const pcl::Vertices& f : faces) {
    const auto& v = f.vertices;
    for (std::size_t j = 1; j + 1 < v.size(); ++j) {
      const Eigen::Vector3d w = (at(v[j]) - at(v[0])).cross(at(v[j + 1]) - at(v[0]));
      n[v[0]] += w; // |w| = twice the area: area weighting
      n[v[j]] += w;
      n[v[j + 1]] += w;
    }
  }
  return n;
}

/// Signed volume of a mesh: positive when its faces wind outward.
double
signedVolume(const Cloud& vertices, const std::vector<pcl::Vertices>& faces)
{
  double volume = 0.0;
  auto at = [&](std::uint32_t i) {
    return Eigen::Vector3d(vertices[i].x, vertices[i].y, vertices[i].z);
  };
  for (const pcl::Vertices& f : faces)
    for (std::size_t j = 1; j + 1 < f.vertices.size(); ++j)
      volume += at(f.vertices[0]).dot(at(f.vertices[j]).cross(at(f.vertices[j + 1])));
  return volume / 6.0;
}

TEST(EstimateOrientedNormals, StanfordBunny)
{
  locus::io::CloudData data;
  std::string error;
  ASSERT_TRUE(
      locus::io::readCloud(LOCUS_SOURCE_DIR "/data/stanford-bunny.obj", data, &error))
      << error;
  ASSERT_FALSE(data.faces.empty());
  const Cloud& vertices = *data.cloud;
  // 1113 of the 35947 vertices belong to no face (zero reference normal) and
  // are not scored. The file's faces wind outward (positive volume), so the
  // area-weighted normals point out, which is also what the highest-point seed implies
  // on a closed surface: no global sign change is needed.
  ASSERT_GT(signedVolume(vertices, data.faces), 0.0);
  const References reference = vertexNormals(vertices, data.faces);

  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(xyzOf(vertices), out));
  std::size_t valid = 0;
  const double a = agreement(out, reference, &valid);
  std::printf("[ bunny, %zu vertices, PCA k=16 ] agreement %.5f over %zu\n",
              vertices.size(),
              a,
              valid);
  EXPECT_GT(valid, vertices.size() * 9 / 10);
  EXPECT_GE(a, 0.98);
}

// ---------------------------------------------------------------------------
// Seed rules, viewpoint mode and components.

TEST(NormalOrientation, SeedDirectionOnAPlane)
{
  // On an open plane the seed direction decides the side.
  const SynthCloud s = sample("plane", 4000);
  for (const float up : {1.f, -1.f}) {
    Cloud cloud = toCloud(s, true);
    NormalOrientation<pcl::PointNormal> orientation;
    orientation.setSeedDirection(Eigen::Vector3f(0.2f, 0.1f, up));
    ASSERT_TRUE(orientation.orient(cloud));
    for (const auto& p : cloud)
      ASSERT_GT(p.normal_z * up, 0.f);
  }
}

TEST(NormalOrientation, AnySeedDirectionGivesOutwardSphere)
{
  // The extremal point of a closed surface along any direction has its outward
  // normal along that direction: the seed rule always gives outward normals.
  const SynthCloud s = sample("sphere", 5000);
  for (const Eigen::Vector3f& up :
       {Eigen::Vector3f(0.f, 0.f, -1.f), Eigen::Vector3f(1.f, 2.f, 0.5f)}) {
    Cloud cloud = toCloud(s, true);
    NormalOrientation<pcl::PointNormal> orientation;
    orientation.setSeedDirection(up);
    ASSERT_TRUE(orientation.orient(cloud));
    EXPECT_GE(agreement(cloud, truthNormals(s)), 0.999);
  }
}

TEST(NormalOrientation, SeedFromViewpointInsideSphereGivesInward)
{
  const SynthCloud s = sample("sphere", 5000);
  Cloud cloud = toCloud(s, true);
  NormalOrientation<pcl::PointNormal> orientation;
  orientation.setViewpoint(Eigen::Vector3f(0.1f, 0.f, 0.f)); // inside
  EXPECT_TRUE(orientation.getSeedFromViewpoint());
  ASSERT_TRUE(orientation.orient(cloud));
  EXPECT_LE(agreement(cloud, truthNormals(s)), 0.001);

  // Outside, above the sphere: outward again.
  Cloud again = toCloud(s, true);
  orientation.setViewpoint(Eigen::Vector3f(0.f, 0.f, 3.f));
  ASSERT_TRUE(orientation.orient(again));
  EXPECT_GE(agreement(again, truthNormals(s)), 0.999);

  // A viewpoint inside but seeding from the highest point: outward.
  Cloud third = toCloud(s, true);
  orientation.setViewpoint(Eigen::Vector3f::Zero());
  orientation.setSeedFromViewpoint(false);
  ASSERT_TRUE(orientation.orient(third));
  EXPECT_GE(agreement(third, truthNormals(s)), 0.999);
}

TEST(NormalOrientation, ViewpointModeOnAPlaneSeenFromAbove)
{
  const SynthCloud s = sample("plane", 4000);
  const Eigen::Vector3f eye(0.3f, -0.2f, 2.f);
  Cloud cloud = toCloud(s, true);
  NormalOrientation<pcl::PointNormal> orientation;
  orientation.setMode(NormalOrientationMode::Viewpoint);
  orientation.setViewpoint(eye);
  ASSERT_TRUE(orientation.orient(cloud));
  EXPECT_EQ(orientation.getComponentCount(), 0u);
  for (const auto& p : cloud)
    ASSERT_GT((eye - p.getVector3fMap()).dot(p.getNormalVector3fMap()), 0.f);

  // Without an explicit viewpoint the cloud's sensor origin is used: below.
  Cloud below = toCloud(s, true);
  below.sensor_origin_ = Eigen::Vector4f(0.f, 0.f, -5.f, 0.f);
  NormalOrientation<pcl::PointNormal> from_sensor;
  from_sensor.setMode(NormalOrientationMode::Viewpoint);
  ASSERT_TRUE(from_sensor.orient(below));
  for (const auto& p : below)
    ASSERT_LT(p.normal_z, 0.f);
}

TEST(NormalOrientation, TwoSeparateSpheresEachOutward)
{
  // The second sphere is far away and lower, so a single global seed could
  // not orient it: each component must have its own.
  const SynthCloud a = sample("sphere", 4000, 0.0, 7);
  const SynthCloud b = sample("sphere", 4000, 0.0, 8, {{"r", 0.5}});
  Cloud cloud = toCloud(a, true, 1);
  References truth = truthNormals(a);
  Cloud second = toCloud(b, true, 2);
  for (auto& p : second) {
    p.x += 10.f;
    p.z -= 5.f;
  }
  cloud += second;
  const References tb = truthNormals(b);
  truth.insert(truth.end(), tb.begin(), tb.end());

  NormalOrientation<pcl::PointNormal> orientation;
  ASSERT_TRUE(orientation.orient(cloud));
  EXPECT_EQ(orientation.getComponentCount(), 2u);
  EXPECT_GE(agreement(cloud, truth), 0.999);
  Cloud only_b;
  only_b.insert(only_b.end(), cloud.begin() + 4000, cloud.end());
  EXPECT_GE(agreement(only_b, tb), 0.999);
}

// ---------------------------------------------------------------------------
// Bad input and invariances.

TEST(NormalOrientation, EmptyCloudFails)
{
  Cloud empty;
  NormalOrientation<pcl::PointNormal> orientation;
  EXPECT_FALSE(orientation.orient(empty));
  pcl::PointCloud<pcl::PointXYZ> no_points;
  Cloud out;
  EXPECT_FALSE(estimateOrientedNormals(no_points, out));
  EXPECT_TRUE(out.empty());
}

TEST(NormalOrientation, InvalidOptionsFail)
{
  Cloud cloud = toCloud(sample("sphere", 500), true);
  const Cloud before = cloud;
  NormalOrientation<pcl::PointNormal> orientation;
  orientation.setKSearch(0);
  EXPECT_FALSE(orientation.orient(cloud));
  orientation.setKSearch(16);
  orientation.setSeedDirection(Eigen::Vector3f::Zero());
  EXPECT_FALSE(orientation.orient(cloud));
  for (std::size_t i = 0; i < cloud.size(); ++i)
    ASSERT_TRUE(samePoint(cloud[i], before[i]));
}

TEST(NormalOrientation, InvalidPointsAreSkippedAndLeftUnchanged)
{
  const SynthCloud s = sample("sphere", 5000);
  Cloud cloud = toCloud(s, true);
  References truth = truthNormals(s);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<std::size_t> bad;
  for (std::size_t i = 0; i < cloud.size(); i += 50) {
    bad.push_back(i);
    switch ((i / 50) % 4) {
    case 0:
      cloud[i].x = nan;
      break;
    case 1:
      cloud[i].normal_x = cloud[i].normal_y = cloud[i].normal_z = 0.f;
      break;
    case 2:
      cloud[i].normal_y = nan;
      break;
    default:
      cloud[i].z = inf;
      break;
    }
  }
  const Cloud before = cloud;
  NormalOrientation<pcl::PointNormal> orientation;
  ASSERT_TRUE(orientation.orient(cloud));
  EXPECT_EQ(orientation.getSkippedCount(), bad.size());
  for (const std::size_t i : bad)
    ASSERT_TRUE(samePoint(cloud[i], before[i])) << i;
  EXPECT_GE(agreement(cloud, truth), 0.999);

  // Nothing valid at all: nothing to do, no crash.
  Cloud all_bad(3, 1);
  for (auto& p : all_bad) {
    p.x = nan;
    p.normal_x = 1.f;
  }
  EXPECT_TRUE(orientation.orient(all_bad));
  EXPECT_EQ(orientation.getSkippedCount(), 3u);
  EXPECT_EQ(orientation.getComponentCount(), 0u);

  // estimateOrientedNormals keeps NaN points in place, with NaN normals.
  Cloud out;
  ASSERT_TRUE(estimateOrientedNormals(before, out));
  ASSERT_EQ(out.size(), before.size());
  EXPECT_FALSE(out.is_dense);
  EXPECT_TRUE(std::isnan(out[0].x));
  EXPECT_TRUE(std::isnan(out[0].normal_x));
  EXPECT_TRUE(std::isnan(out[0].curvature));
  EXPECT_TRUE(std::isfinite(out[1].normal_x));
  EXPECT_GE(agreement(out, truth), 0.999);
}

TEST(NormalOrientation, OnlySignsChange)
{
  const SynthCloud s = sample("torus", 5000);
  Cloud cloud = toCloud(s, true);
  std::mt19937 mt(3);
  for (auto& p : cloud) { // arbitrary lengths
    const float scale = 0.01f + static_cast<float>(mt() % 1000) * 0.01f;
    p.normal_x *= scale;
    p.normal_y *= scale;
    p.normal_z *= scale;
  }
  const Cloud before = cloud;
  NormalOrientation<pcl::PointNormal> orientation;
  ASSERT_TRUE(orientation.orient(cloud));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_TRUE(sameOrNegated(before[i], cloud[i])) << i;
    ASSERT_TRUE(sameBits(before[i].x, cloud[i].x));
  }
  EXPECT_GE(agreement(cloud, truthNormals(s)), 0.999);
}

TEST(NormalOrientation, DuplicatePoints)
{
  const SynthCloud s = sample("sphere", 3000);
  const Cloud base = toCloud(s, false);
  const References t = truthNormals(s);
  Cloud cloud;
  References truth;
  std::mt19937 mt(5);
  for (int copy = 0; copy < 3; ++copy)
    for (std::size_t i = 0; i < base.size(); ++i) {
      pcl::PointNormal p = base[i];
      if (mt() & 1u) {
        p.normal_x = -p.normal_x;
        p.normal_y = -p.normal_y;
        p.normal_z = -p.normal_z;
      }
      cloud.push_back(p);
      truth.push_back(t[i]);
    }
  NormalOrientation<pcl::PointNormal> orientation;
  ASSERT_TRUE(orientation.orient(cloud));
  EXPECT_GE(agreement(cloud, truth), 0.999);

  // A single point, and one point repeated: seeded along +z, no crash.
  Cloud one(1, 1);
  one[0].normal_z = -1.f;
  ASSERT_TRUE(orientation.orient(one));
  EXPECT_EQ(one[0].normal_z, 1.f);
  Cloud same(20, 1);
  for (std::size_t i = 0; i < same.size(); ++i)
    same[i].normal_z = (i % 2) ? 1.f : -1.f;
  ASSERT_TRUE(orientation.orient(same));
  for (const auto& p : same)
    EXPECT_EQ(p.normal_z, 1.f);
  // Two points: PCA needs three neighbours, so no normal at all.
  Cloud pair(2, 1), out;
  pair[1].x = 1.f;
  EXPECT_FALSE(estimateOrientedNormals(pair, out));
  ASSERT_EQ(out.size(), pair.size());
  EXPECT_TRUE(std::isnan(out[0].normal_x));
  EXPECT_FALSE(out.is_dense);
}

TEST(NormalOrientation, OtherPointTypes)
{
  const SynthCloud s = sample("sphere", 3000);
  const Cloud base = toCloud(s, true);
  pcl::PointCloud<locus::PointCurvature> curv;
  pcl::PointCloud<pcl::PointXYZRGBNormal> rgb;
  for (const auto& p : base) {
    locus::PointCurvature c;
    c.getVector3fMap() = p.getVector3fMap();
    c.getNormalVector3fMap() = p.getNormalVector3fMap();
    curv.push_back(c);
    pcl::PointXYZRGBNormal r;
    r.getVector3fMap() = p.getVector3fMap();
    r.getNormalVector3fMap() = p.getNormalVector3fMap();
    rgb.push_back(r);
  }
  Cloud expected = base;
  ASSERT_TRUE(NormalOrientation<pcl::PointNormal>().orient(expected));
  ASSERT_TRUE(NormalOrientation<locus::PointCurvature>().orient(curv));
  ASSERT_TRUE(NormalOrientation<pcl::PointXYZRGBNormal>().orient(rgb));
  for (std::size_t i = 0; i < base.size(); ++i) {
    ASSERT_TRUE(sameBits(curv[i].normal_x, expected[i].normal_x));
    ASSERT_TRUE(sameBits(rgb[i].normal_z, expected[i].normal_z));
  }
}

TEST(NormalOrientation, OneAndTwoThreadsIdentical)
{
  ThreadCountGuard guard;
  const SynthCloud s = sample("torus", 20000, 0.5);
  const pcl::PointCloud<pcl::PointXYZ> xyz = xyzOf(toCloud(s, false));
  Cloud one, two;
  setThreads(1);
  ASSERT_TRUE(estimateOrientedNormals(xyz, one));
  setThreads(2);
  ASSERT_TRUE(estimateOrientedNormals(xyz, two));
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i)
    ASSERT_TRUE(samePoint(one[i], two[i])) << i;

  // The orientation alone, with explicit thread counts.
  Cloud a = toCloud(s, true), b = a;
  ASSERT_TRUE(NormalOrientation<pcl::PointNormal>(1).orient(a));
  ASSERT_TRUE(NormalOrientation<pcl::PointNormal>(2).orient(b));
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_TRUE(samePoint(a[i], b[i])) << i;
}

TEST(NormalOrientation, ShuffledInputSamePerPointResult)
{
  const SynthCloud s = sample("torus", 10000, 0.5);
  const Cloud cloud = toCloud(s, true);
  const std::vector<std::size_t> perm = permutation(cloud.size(), 11);
  Cloud shuffled;
  for (const std::size_t i : perm)
    shuffled.push_back(cloud[i]);

  Cloud original = cloud;
  NormalOrientation<pcl::PointNormal> orientation;
  ASSERT_TRUE(orientation.orient(original));
  ASSERT_TRUE(orientation.orient(shuffled));
  for (std::size_t j = 0; j < perm.size(); ++j)
    ASSERT_TRUE(samePoint(shuffled[j], original[perm[j]])) << j;

  // From positions: the PCA normals may differ in the last bits (summation
  // order), the orientation must not.
  Cloud a, b;
  ASSERT_TRUE(estimateOrientedNormals(cloud, a));
  Cloud shuffled_positions;
  for (const std::size_t i : perm)
    shuffled_positions.push_back(cloud[i]);
  ASSERT_TRUE(estimateOrientedNormals(shuffled_positions, b));
  std::size_t disagree = 0;
  for (std::size_t j = 0; j < perm.size(); ++j)
    disagree += normalOf(b[j]).dot(normalOf(a[perm[j]])) > 0.0 ? 0 : 1;
  EXPECT_EQ(disagree, 0u);
}
