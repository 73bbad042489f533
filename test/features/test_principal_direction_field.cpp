// Tests of PrincipalDirectionField: the smoothing gradient, umbilic regions and
// their directions on analytic shapes, singularity counts, smoothing on clean
// and noisy clouds, inward normals, threads, bad input.
#include "locus_test_support.h"

#include <locus/features/principal_direction_field.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>

using namespace locus_test;

namespace {

using Field = locus::PrincipalDirectionField<pcl::PointNormal>;
constexpr double kPi = 3.14159265358979323846;

/// Runs the field; fails the test when compute() fails.
locus::CurvatureModel
runField(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
         const locus::CurvatureModel::ConstPtr& model,
         double alpha,
         Field* used = nullptr,
         unsigned int threads = 2)
{
  Field local(threads);
  Field& f = used ? *used : local;
  f.setNumberOfThreads(threads);
  f.setInputCloud(cloud);
  EXPECT_TRUE(f.setCurvatureModel(model));
  f.setSmoothing(alpha);
  locus::CurvatureModel out;
  EXPECT_TRUE(f.compute(out));
  return out;
}

/// The field of `f` on the synthetic cloud `s` and its estimated model.
locus::CurvatureModel
runField(const locus::synth::SynthCloud& s, Field& f, double alpha = 0.0)
{
  const auto cloud = toPcl(s);
  return runField(cloud, modelOf(cloud), alpha, &f);
}

double
meanD1Error(const locus::synth::SynthCloud& s, const locus::CurvatureModel& m)
{
  return score(s, m).d1_error_deg;
}

/// The noisy torus of the energy tests (500 points at 0.5 h, seed 11).
Cloud::Ptr
noisyTorus()
{
  return toPcl(makeSynth("torus", 500, 0.5, false, 0.0, 11));
}

/// The smoothing energy of `cloud` and its `model` at smoothing `alpha`, on
/// one thread.
locus::detail::DirectionSmoothingEnergy
energyOf(const Cloud::Ptr& cloud, const locus::CurvatureModel& model, double alpha)
{
  locus::DirectionFieldOptions opt;
  opt.smoothing = alpha;
  return {positionsOf(*cloud), model, opt, 1};
}

/// Angle in [0, 45] degrees between two cross fields' lines (directions modulo
/// 90 degrees).
double
crossAngleDegrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b)
{
  const double line = locus::synth::lineAngleDegrees(a, b);
  return std::min(line, 90.0 - line);
}

/// The analytic umbilics of the default ellipsoid (a, b, c) = (1, 0.8, 0.6).
std::vector<Eigen::Vector3d>
ellipsoidUmbilics()
{
  const double a = 1.0, b = 0.8, c = 0.6;
  const double x = std::sqrt(a * a * (a * a - b * b) / (a * a - c * c));
  const double z = std::sqrt(c * c * (b * b - c * c) / (a * a - c * c));
  return {{x, 0, z}, {x, 0, -z}, {-x, 0, z}, {-x, 0, -z}};
}

} // namespace

TEST(PrincipalDirectionField, GradientMatchesCentralDifferences)
{
  const auto cloud = noisyTorus();
  const auto energy = energyOf(cloud, *modelOf(cloud, 1), 0.4);
  ASSERT_GT(energy.numParameters(), 400);
  ASSERT_GT(energy.numPairs(), 5000u);
  std::mt19937 mt(42);
  std::normal_distribution<double> g(0.0, 0.7);
  std::vector<double> x = energy.initialAngles();
  for (auto& v : x)
    v += g(mt);
  const GradientCheck check = checkGradient(energy, x, 7);
  ASSERT_TRUE(check.evaluated);
  EXPECT_GT(check.max_gradient, 0.1);
  EXPECT_LT(check.max_error, 1e-5 * std::max(1.0, check.max_gradient));
}

TEST(PrincipalDirectionField, EnergyIsALineFieldEnergy)
{
  // Invariant to n pi in any theta_i, not to pi / 2; zero data term at theta_0.
  const auto cloud = noisyTorus();
  const auto model = modelOf(cloud, 1);
  const auto energy = energyOf(cloud, *model, 0.3);
  std::vector<double> x = energy.initialAngles();
  const double e0 = energyAt(energy, x);
  std::vector<double> y = x;
  for (std::size_t k = 0; k < y.size(); k += 3)
    y[k] += (k % 2 ? 1.0 : -2.0) * kPi;
  EXPECT_NEAR(energyAt(energy, y), e0, 1e-8 * std::max(1.0, e0));
  std::vector<double> z = x;
  z[5] += 0.5 * kPi;
  EXPECT_GT(energyAt(energy, z), e0 + 1e-3);
  // Alpha 0: the data term alone, zero at the start angles.
  const auto data_only = energyOf(cloud, *model, 0.0);
  EXPECT_NEAR(energyAt(data_only, data_only.initialAngles()), 0.0, 1e-9);
}

TEST(PrincipalDirectionField, SphereIsOneRegionWithTheReferenceField)
{
  const auto s = makeSynth("sphere", 4000, 0.0, true);
  Field f;
  const locus::CurvatureModel out = runField(s, f);
  ASSERT_EQ(out.umbilicRegionCount(), 1u);
  ASSERT_EQ(f.getUmbilicRegions().size(), 1u);
  EXPECT_EQ(f.getUmbilicRegions()[0].source, locus::UmbilicDirectionSource::Reference);
  std::size_t in_region = 0, consistent = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out.umbilicRegion(i) != 0)
      continue;
    ++in_region;
    // The documented reference: +z projected on the tangent plane.
    const Eigen::Vector3d w = out[i].w.cast<double>();
    const Eigen::Vector3d ref = Eigen::Vector3d::UnitZ() - w.z() * w;
    if (ref.norm() > 1e-3 &&
        locus::synth::lineAngleDegrees(out[i].d1.cast<double>(), ref) < 0.01)
      ++consistent;
    EXPECT_NEAR(out[i].d2.cast<double>().dot(out[i].d1.cast<double>()), 0.0, 1e-5);
  }
  EXPECT_GE(in_region, 0.99 * out.size());
  EXPECT_GE(consistent, in_region - 2);
  // Its two singularities, index +1 each, at the poles of the reference.
  const auto& sing = f.getSingularities();
  ASSERT_EQ(sing.size(), 2u);
  for (const auto& sg : sing) {
    EXPECT_DOUBLE_EQ(sg.index, 1.0);
    EXPECT_GT(std::abs(sg.position.z()), 0.95);
  }
  EXPECT_LT(sing[0].position.z() * sing[1].position.z(), 0.0);
  EXPECT_DOUBLE_EQ(f.getReport().index_sum, 2.0);
}

TEST(PrincipalDirectionField, CubeFacesAreSixRegionsAlignedWithTheirEdges)
{
  const auto s = makeSynth("cube", 6000, 0.0, false);
  Field f;
  const locus::CurvatureModel out = runField(s, f);
  // The six largest regions: one face each, all faces.
  std::vector<locus::UmbilicRegion> regions = f.getUmbilicRegions();
  std::sort(regions.begin(), regions.end(), [](const auto& a, const auto& b) {
    return a.size > b.size;
  });
  ASSERT_GE(regions.size(), 6u);
  // Anything else is a rounded corner or a piece of edge (measured: regions
  // of 91-99 points at the corners, where the quadric does not fit a crease
  // and no anisotropy is significant; with the paper's ratio rule a few stray
  // points).
  for (std::size_t r = 6; r < regions.size(); ++r) {
    EXPECT_LT(regions[r].size, 150u);
  }
  std::vector<int> face_of_label(out.umbilicRegionCount(), -1);
  std::vector<bool> face_seen(6, false);
  for (std::size_t r = 0; r < 6; ++r) {
    EXPECT_GT(regions[r].size, 400u);
    std::map<int, std::size_t> patches;
    for (std::size_t i = 0; i < out.size(); ++i)
      if (out.umbilicRegion(i) == regions[r].label)
        ++patches[s.points[i].truth.patch];
    auto best = std::max_element(patches.begin(), patches.end(), [](auto& a, auto& b) {
      return a.second < b.second;
    });
    EXPECT_EQ(best->second, regions[r].size) << "region " << r << " spans faces";
    EXPECT_FALSE(face_seen[static_cast<std::size_t>(best->first)]);
    face_seen[static_cast<std::size_t>(best->first)] = true;
    face_of_label[static_cast<std::size_t>(regions[r].label)] = best->first;
    EXPECT_NE(regions[r].source, locus::UmbilicDirectionSource::Reference);
    EXPECT_NE(regions[r].source, locus::UmbilicDirectionSource::Estimate);
  }
  // Edges are not umbilic; face directions follow the face's edges.
  std::size_t edge = 0, edge_in_face = 0, face_points = 0, aligned = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::int32_t label = out.umbilicRegion(i);
    const bool in_face =
        label >= 0 && face_of_label[static_cast<std::size_t>(label)] >= 0;
    if (s.points[i].truth.near_edge) {
      ++edge;
      edge_in_face += in_face;
    }
    if (!in_face)
      continue;
    ++face_points;
    if (crossAngleDegrees(out[i].d1.cast<double>(), s.points[i].truth.d1) < 3.0)
      ++aligned;
  }
  EXPECT_GT(edge, 200u);
  EXPECT_LT(edge_in_face, 0.05 * edge);
  EXPECT_GT(face_points, 3000u);
  EXPECT_GE(aligned, 0.98 * face_points);
}

TEST(PrincipalDirectionField, EllipsoidHasFourUmbilicsOfIndexOneHalf)
{
  const auto s = makeSynth("ellipsoid", 6000, 0.0, true);
  Field f;
  const locus::CurvatureModel out = runField(s, f);
  const auto umbilics = ellipsoidUmbilics();
  // Every region lies near an analytic umbilic, and each one has a region.
  std::vector<bool> has_region(4, false);
  ASSERT_GE(out.umbilicRegionCount(), 4u);
  for (const auto& r : f.getUmbilicRegions()) {
    double best = 1e9;
    std::size_t which = 0;
    for (std::size_t k = 0; k < 4; ++k)
      if ((r.centroid - umbilics[k]).norm() < best) {
        best = (r.centroid - umbilics[k]).norm();
        which = k;
      }
    EXPECT_LT(best, 0.1) << "region " << r.label;
    has_region[which] = true;
  }
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_TRUE(has_region[k]) << "umbilic " << k;
  // Four singularities of index +1/2, one at each umbilic: sum 2 = chi(sphere).
  const auto& sing = f.getSingularities();
  ASSERT_EQ(sing.size(), 4u);
  std::vector<bool> hit(4, false);
  for (const auto& sg : sing) {
    EXPECT_DOUBLE_EQ(sg.index, 0.5);
    for (std::size_t k = 0; k < 4; ++k)
      if ((sg.position - umbilics[k]).norm() < 0.1)
        hit[k] = true;
  }
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_TRUE(hit[k]) << "umbilic " << k;
  EXPECT_DOUBLE_EQ(f.getReport().index_sum, 2.0);
  // The model says what CurvatureLineTracer needs to cross regions: the field
  // was smoothed, and the regions holding an umbilic are singular ones.
  EXPECT_FALSE(out.directionsSmoothed()); // smoothing 0 here
  std::size_t singular = 0;
  for (std::size_t r = 0; r < out.umbilicRegionCount(); ++r)
    singular += out.singularRegion(static_cast<std::int32_t>(r)) ? 1 : 0;
  std::printf(
      "ellipsoid: %zu of %zu regions singular\n", singular, out.umbilicRegionCount());
  EXPECT_EQ(singular, 4u); // one per analytic umbilic
  EXPECT_FALSE(out.singularRegion(-1));
  EXPECT_FALSE(out.singularRegion(static_cast<std::int32_t>(out.umbilicRegionCount())));
  Field smoothed;
  EXPECT_TRUE(runField(s, smoothed, 0.5).directionsSmoothed());
  EXPECT_TRUE(smoothed.getReport().smoothed);
}

TEST(PrincipalDirectionField, CleanTorusHasNoUmbilicsAndSmoothingKeepsItsField)
{
  const auto s = makeSynth("torus", 5000, 0.0, true);
  const auto cloud = toPcl(s);
  const auto model = modelOf(cloud);
  Field plain, smooth;
  const locus::CurvatureModel a = runField(cloud, model, 0.0, &plain);
  const locus::CurvatureModel b = runField(cloud, model, 0.3, &smooth);
  EXPECT_EQ(a.umbilicRegionCount(), 0u);
  EXPECT_EQ(a.countFlag(locus::FLAG_UMBILIC), 0u);
  EXPECT_TRUE(plain.getSingularities().empty());
  EXPECT_TRUE(smooth.getSingularities().empty());
  EXPECT_GT(smooth.getReport().iterations, 0);
  EXPECT_LE(smooth.getReport().final_energy, smooth.getReport().initial_energy);
  double change = 0.0;
  std::size_t counted = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].estimated())
      continue;
    change +=
        locus::synth::lineAngleDegrees(a[i].d1.cast<double>(), b[i].d1.cast<double>());
    ++counted;
  }
  ASSERT_GT(counted, 4900u);
  EXPECT_LT(change / counted, 1.0);
  EXPECT_GT(change / counted, 0.0); // the solve did move the field
}

TEST(PrincipalDirectionField, SmoothingANoisyTorusLowersErrorAndSingularities)
{
  // Stage 1 at one pass (the paper's): a field noisy enough to have
  // singularities for the smoothing to remove.
  const auto s = makeSynth("torus", 5000, 1.5, false);
  const auto cloud = toPcl(s);
  const auto model = modelOf(cloud, 2, 1);
  Field plain, smooth;
  const locus::CurvatureModel a = runField(cloud, model, 0.0, &plain);
  const locus::CurvatureModel b = runField(cloud, model, 0.3, &smooth);
  const double before = meanD1Error(s, a), after = meanD1Error(s, b);
  EXPECT_LT(after, 0.85 * before);
  EXPECT_GT(plain.getSingularities().size(), 0u);
  EXPECT_EQ(smooth.getSingularitiesBeforeSmoothing().size(),
            plain.getSingularities().size());
  EXPECT_LT(smooth.getSingularities().size(), plain.getSingularities().size());
  // Smoothing touches directions only.
  for (std::size_t i = 0; i < a.size(); i += 37) {
    EXPECT_EQ(a[i].k1, b[i].k1);
    EXPECT_EQ(a[i].flags, b[i].flags);
  }
}

TEST(PrincipalDirectionField, InwardNormalsGiveTheSameField)
{
  // Flipping the normals negates S: k1, k2 swap roles and d1, d2 swap; the
  // line field's cross, the regions and the singularities are the same.
  const auto s = makeSynth("ellipsoid", 5000, 0.25, false);
  const auto out_cloud = toPcl(s);
  auto in_cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*out_cloud);
  for (auto& p : in_cloud->points)
    p.getNormalVector3fMap() *= -1.f;
  const auto out_model = modelOf(out_cloud);
  const auto in_model = modelOf(in_cloud);
  for (double alpha : {0.0, 0.3}) {
    Field fo, fi;
    const locus::CurvatureModel a = runField(out_cloud, out_model, alpha, &fo);
    const locus::CurvatureModel b = runField(in_cloud, in_model, alpha, &fi);
    ASSERT_EQ(a.umbilicRegionCount(), b.umbilicRegionCount());
    EXPECT_EQ(a.umbilicRegions(), b.umbilicRegions());
    std::size_t counted = 0, same = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!a[i].estimated())
        continue;
      ++counted;
      // Exact up to rounding without smoothing; the smoothing solve from
      // mirrored start angles ends within a small fraction of a degree.
      if (crossAngleDegrees(a[i].d1.cast<double>(), b[i].d1.cast<double>()) <
          (alpha > 0 ? 2.0 : 0.5))
        ++same;
    }
    EXPECT_GE(same, (alpha > 0 ? 0.99 : 0.995) * counted) << "alpha " << alpha;
    EXPECT_EQ(fo.getSingularities().size(), fi.getSingularities().size());
    EXPECT_DOUBLE_EQ(fo.getReport().index_sum, fi.getReport().index_sum);
    if (alpha > 0) {
      // Smoothed, the noisy ellipsoid keeps exactly its four +1/2 umbilics.
      const auto umbilics = ellipsoidUmbilics();
      ASSERT_EQ(fo.getSingularities().size(), 4u);
      std::vector<bool> hit(4, false);
      for (const auto& sg : fo.getSingularities()) {
        EXPECT_DOUBLE_EQ(sg.index, 0.5);
        // Within its umbilic region (radius about 0.2 at this noise: the
        // significance rule's regions; measured 0.13-0.28 from the umbilic).
        for (std::size_t k = 0; k < 4; ++k) {
          if ((sg.position - umbilics[k]).norm() < 0.3)
            hit[k] = true;
        }
      }
      for (std::size_t k = 0; k < 4; ++k)
        EXPECT_TRUE(hit[k]) << "umbilic " << k;
    }
  }
}

TEST(PrincipalDirectionField, SameResultForOneAndTwoThreads)
{
  const auto s = makeSynth("ellipsoid", 3000, 0.5, false);
  const auto cloud = toPcl(s);
  const auto model = modelOf(cloud);
  Field f1, f2;
  const locus::CurvatureModel a = runField(cloud, model, 0.3, &f1, 1);
  const locus::CurvatureModel b = runField(cloud, model, 0.3, &f2, 2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(f1.getReport().iterations, f2.getReport().iterations);
  EXPECT_EQ(f1.getReport().final_energy, f2.getReport().final_energy);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].d1, b[i].d1) << i;
    EXPECT_EQ(a.umbilicRegion(i), b.umbilicRegion(i));
  }
  EXPECT_EQ(f1.getSingularities().size(), f2.getSingularities().size());
}

TEST(PrincipalDirectionField, EstimatesTheModelWhenNoneIsGiven)
{
  const auto s = makeSynth("ellipsoid", 3000, 0.0, true);
  const auto cloud = toPcl(s);
  Field given, own;
  const locus::CurvatureModel a = runField(cloud, modelOf(cloud), 0.0, &given);
  own.setInputCloud(cloud);
  own.setSmoothing(0.0); // as `given` (the default is 0.5)
  locus::CurvatureModel b;
  ASSERT_TRUE(own.compute(b));
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(b.matches(*cloud));
  EXPECT_EQ(a.umbilicRegions(), b.umbilicRegions());
  EXPECT_EQ(given.getSingularities().size(), own.getSingularities().size());
}

TEST(PrincipalDirectionField, BadInput)
{
  locus::CurvatureModel untouched;
  Field f(1);
  // No cloud, empty cloud.
  EXPECT_FALSE(f.compute(untouched));
  f.setInputCloud(std::make_shared<pcl::PointCloud<pcl::PointNormal>>());
  EXPECT_FALSE(f.compute(untouched));
  EXPECT_EQ(untouched.size(), 0u);

  // A model of another cloud.
  const auto s = makeSynth("sphere", 1500, 0.0, true);
  const auto cloud = toPcl(s);
  const auto other = toPcl(makeSynth("sphere", 1500, 0.0, true, 0.0, 99));
  const auto model_other = modelOf(other);
  f.setInputCloud(cloud);
  EXPECT_FALSE(f.setCurvatureModel(model_other));
  f.resetCurvatureModel();
  f.setInputCloud(other);
  EXPECT_TRUE(f.setCurvatureModel(model_other));
  f.setInputCloud(cloud); // the model no longer matches
  EXPECT_FALSE(f.compute(untouched));
  EXPECT_EQ(untouched.size(), 0u);
  EXPECT_FALSE(f.getModel());

  // Alpha outside [0, 1), anisotropy clamp below 1.
  f.resetCurvatureModel();
  f.setSmoothing(1.0);
  EXPECT_FALSE(f.compute(untouched));
  f.setSmoothing(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(f.compute(untouched));
  f.setSmoothing(0.3);
  f.setAnisotropyClamp(0.5);
  EXPECT_FALSE(f.compute(untouched));
  f.setAnisotropyClamp(10.0);

  // Missing normals: nothing can be estimated.
  auto no_normals = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*cloud);
  for (auto& p : no_normals->points)
    p.getNormalVector3fMap().setZero();
  f.setInputCloud(no_normals);
  EXPECT_FALSE(f.compute(untouched));
  EXPECT_EQ(untouched.size(), 0u);

  // NaN points: skipped, the rest is computed; their records stay unestimated.
  auto holes = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*cloud);
  for (std::size_t i = 0; i < holes->size(); i += 50)
    (*holes)[i].x = std::numeric_limits<float>::quiet_NaN();
  holes->is_dense = false;
  f.setInputCloud(holes);
  locus::CurvatureModel out;
  ASSERT_TRUE(f.compute(out));
  ASSERT_EQ(out.size(), holes->size());
  for (std::size_t i = 0; i < holes->size(); i += 50) {
    EXPECT_FALSE(out[i].estimated());
    EXPECT_EQ(out.umbilicRegion(i), -1);
  }
  EXPECT_GE(out.umbilicRegionCount(), 1u);
}

TEST(PrincipalDirectionField, ModelLabels)
{
  const auto s = makeSynth("sphere", 800, 0.0, true);
  const auto cloud = toPcl(s);
  locus::CurvatureModel m = *modelOf(cloud);
  EXPECT_EQ(m.umbilicRegion(0), -1);
  EXPECT_EQ(m.umbilicRegionCount(), 0u);
  const std::size_t before = m.memoryBytes();
  EXPECT_THROW(m.setUmbilicRegions(std::vector<std::int32_t>(3, 0), 1),
               std::invalid_argument);
  m.setUmbilicRegions(std::vector<std::int32_t>(m.size(), 0), 1);
  EXPECT_EQ(m.umbilicRegion(5), 0);
  EXPECT_EQ(m.umbilicRegionCount(), 1u);
  EXPECT_GT(m.memoryBytes(), before);
  m.setUmbilicRegions({}, 3);
  EXPECT_EQ(m.umbilicRegionCount(), 0u);
  EXPECT_EQ(m.umbilicRegion(5), -1);
}

// A negative index: the monkey saddle z = a (x^3 - 3 x y^2) has one umbilic
// (a flat one) at the origin, where the principal directions turn by -pi
// around it (the Hessian's eigenvectors lie at -phi / 2): index -1/2, found
// once, near the origin, with and without smoothing (a = 3: a flat region of
// 11 points; measured: one -1/2 within 0.07 of the origin either way).
// The default a = 1 (a flat region of 365 points at 4k) is only right after
// smoothing: unsmoothed, the region's reference directions (the tangent
// projection of +z, which follows the graph's gradient there) wind around the
// origin, and the field shows -1 and +1/2 (sum -1/2) instead of one -1/2.
TEST(PrincipalDirectionField, MonkeySaddleUmbilicHasIndexMinusOneHalf)
{
  struct Case
  {
    double a, alpha;
  };
  for (const Case c : {Case{3.0, 0.0}, Case{3.0, 0.3}, Case{1.0, 0.3}}) {
    const auto s = makeSynth("monkey_saddle", 4000, 0.0, true, 0.0, 7, {{"a", c.a}});
    const auto cloud = toPcl(s);
    Field f;
    runField(cloud, modelOf(cloud), c.alpha, &f);
    const auto& sing = f.getSingularities();
    ASSERT_EQ(sing.size(), 1u) << "a " << c.a << ", alpha " << c.alpha;
    EXPECT_DOUBLE_EQ(sing[0].index, -0.5) << "a " << c.a << ", alpha " << c.alpha;
    EXPECT_LT(sing[0].position.head<2>().norm(), 0.15)
        << "a " << c.a << ", alpha " << c.alpha;
    EXPECT_DOUBLE_EQ(f.getReport().index_sum, -0.5);
    ASSERT_EQ(f.getUmbilicRegions().size(), 1u);
    EXPECT_LT(f.getUmbilicRegions()[0].centroid.norm(), 0.05);
  }
}

// ---- Options -------------------------------------------------------------------

namespace {

using FieldOptions = locus::DirectionFieldOptions;
#define LOCUS_BAD(field, ...) LOCUS_BAD_OPTION(FieldOptions, field, __VA_ARGS__)

/// Every rule of checkOptions(DirectionFieldOptions), and the estimator's
/// options it holds.
std::vector<BadOption<FieldOptions>>
badFieldOptions()
{
  return joinBad<FieldOptions>({LOCUS_BAD(min_region_size, 0),
                                LOCUS_BAD(region_normal_angle, -1.0, 181.0, kNaN),
                                LOCUS_BAD(degenerate_ratio, -0.1, 1.1, kNaN),
                                LOCUS_BAD(boundary_agreement, -0.1, 1.5, kNaN),
                                LOCUS_BAD(smoothing, 1.0, -0.1, kNaN),
                                LOCUS_BAD(anisotropy_clamp, 0.5, kNaN),
                                LOCUS_BAD(curvature_options.candidates, 2),
                                LOCUS_BAD(curvature_options.region_factor, -1.0),
                                LOCUS_BAD(curvature_options.umbilic_ratio, kNaN),
                                LOCUS_BAD(curvature_options.passes, 0),
                                badSolverOptions<FieldOptions>()});
}

#undef LOCUS_BAD

} // namespace

TEST(PrincipalDirectionField, DefaultOptionsValidate)
{
  const auto cloud = toPcl(makeSynth("sphere", 800, 0.0, true));
  Field f(1);
  expectDefaultsValidate(f, [&](Field& g) { g.setInputCloud(cloud); });
  locus::CurvatureModel out;
  EXPECT_TRUE(f.compute(out));
  expectAccepted(f.getReport());
}

// Each bad option is refused by validate() with its name; compute() returns
// false, leaves its output as it was and says which option in the report.
TEST(PrincipalDirectionField, RejectsEachBadOption)
{
  const auto cloud = toPcl(makeSynth("sphere", 500, 0.0, true));
  expectRejectsEachBadOption<Field>(
      badFieldOptions(),
      1,
      [&](Field& f) { f.setInputCloud(cloud); },
      [](Field& f, const std::string& name) {
        locus::CurvatureModel untouched;
        EXPECT_FALSE(f.compute(untouched)) << name;
        EXPECT_EQ(untouched.size(), 0u) << name;
        EXPECT_FALSE(f.getModel()) << name;
        expectRefused(f.getReport(), name);
      });
}

// ---- Setters -------------------------------------------------------------------

namespace {

/// Regions of at least `min_size` points by the source of their directions.
std::map<locus::UmbilicDirectionSource, std::size_t>
sourcesOf(const Field& f, std::uint32_t min_size = 200)
{
  std::map<locus::UmbilicDirectionSource, std::size_t> n;
  for (const auto& r : f.getUmbilicRegions())
    if (r.size >= min_size)
      ++n[r.source];
  return n;
}

} // namespace

// The region setters on the faces of a clean cube: each reaches getOptions()
// and changes the regions or their directions' source as its option says.
TEST(PrincipalDirectionField, RegionSettersTakeEffect)
{
  const auto cloud = toPcl(makeSynth("cube", 3000, 0.0, false));
  const auto model = modelOf(cloud);
  const auto run = [&](auto edit) {
    auto f = std::make_unique<Field>(2);
    edit(*f);
    runField(cloud, model, 0.0, f.get());
    return f;
  };
  using Source = locus::UmbilicDirectionSource;
  // Measured (3k points): 26 regions, the 6 faces (234-283 points, all six
  // by the boundary field, which agrees better than their near-square PCA
  // spectra), 8 rounded corners (76-103 points) and 12 specks of 1-3 points.
  // (With the paper's ratio rule: 7 regions, 3 faces by PCA, 3 by the
  // boundary field.) sourcesOf() counts the faces (200 points or more).
  const auto base = run([](Field&) {});
  auto sources = sourcesOf(*base);
  ASSERT_GE(base->getUmbilicRegions().size(), 6u);
  EXPECT_EQ(sources[Source::Pca] + sources[Source::Boundary], 6u);

  // Regions too small for PCA keep their estimates.
  const auto min_size = run([](Field& f) { f.setMinRegionSize(100000); });
  EXPECT_EQ(min_size->getOptions().min_region_size, 100000u);
  sources = sourcesOf(*min_size);
  EXPECT_EQ(sources[Source::Estimate], 6u);
  // A stricter normal test splits the faces (measured 48 regions).
  const auto angle = run([](Field& f) { f.setRegionNormalAngle(1.0); });
  EXPECT_EQ(angle->getOptions().region_normal_angle, 1.0);
  EXPECT_GT(angle->getUmbilicRegions().size(), 2 * base->getUmbilicRegions().size());
  // Every spectrum degenerate: no PCA; none: PCA only.
  const auto all_degenerate = run([](Field& f) { f.setDegenerateRatio(0.0); });
  EXPECT_EQ(all_degenerate->getOptions().degenerate_ratio, 0.0);
  sources = sourcesOf(*all_degenerate);
  EXPECT_EQ(sources[Source::Pca], 0u);
  EXPECT_EQ(sources[Source::Boundary], 6u);
  // (The ring overrules PCA only when it agrees at least boundary_agreement.)
  const auto none_degenerate = run([](Field& f) {
    f.setDegenerateRatio(1.0);
    f.setBoundaryAgreement(1.0);
  });
  EXPECT_EQ(none_degenerate->getOptions().degenerate_ratio, 1.0);
  EXPECT_EQ(sourcesOf(*none_degenerate)[Source::Pca], 6u);
  // A boundary field that must agree perfectly is never used: the reference.
  const auto agreement = run([](Field& f) { f.setBoundaryAgreement(1.0); });
  EXPECT_EQ(agreement->getOptions().boundary_agreement, 1.0);
  sources = sourcesOf(*agreement);
  EXPECT_EQ(sources[Source::Boundary], 0u);
  EXPECT_GT(sources[Source::Reference], 0u);
  EXPECT_EQ(sources[Source::Reference] + sources[Source::Pca], 6u);
}

// The solver setters on a noisy torus (one pass: a field worth smoothing):
// each reaches getOptions() and stops the solve earlier, or changes it.
// Measured: 60 iterations at the defaults, energy 2040 -> 1322.6.
TEST(PrincipalDirectionField, SmoothingSettersTakeEffect)
{
  const auto s = makeSynth("torus", 2000, 1.0, false);
  const auto cloud = toPcl(s);
  const auto model = modelOf(cloud, 2, 1);
  const auto run = [&](auto edit) {
    auto f = std::make_unique<Field>(2);
    edit(*f);
    runField(cloud, model, 0.3, f.get());
    EXPECT_TRUE(f->getReport().smoothed);
    return f;
  };
  const auto base = run([](Field&) {});
  const int iterations = base->getReport().iterations;
  ASSERT_GT(iterations, 20);

  const auto capped = run([](Field& f) { f.setMaxIterations(2); });
  EXPECT_EQ(capped->getOptions().max_iterations, 2);
  EXPECT_LE(capped->getReport().iterations, 2);
  EXPECT_GT(capped->getReport().final_energy, base->getReport().final_energy);
  const auto function = run([](Field& f) { f.setFunctionTolerance(1e-2); });
  EXPECT_EQ(function->getOptions().function_tolerance, 1e-2);
  EXPECT_LT(function->getReport().iterations, iterations / 2);
  const auto gradient = run([](Field& f) { f.setGradientTolerance(1.0); });
  EXPECT_EQ(gradient->getOptions().gradient_tolerance, 1.0);
  EXPECT_LT(gradient->getReport().iterations, iterations);
  const auto parameter = run([](Field& f) { f.setParameterTolerance(1e-2); });
  EXPECT_EQ(parameter->getOptions().parameter_tolerance, 1e-2);
  EXPECT_LT(parameter->getReport().iterations, iterations / 2);
  const auto rank = run([](Field& f) { f.setLbfgsRank(1); });
  EXPECT_EQ(rank->getOptions().lbfgs_rank, 1);
  EXPECT_NE(rank->getReport().iterations, iterations);
  // Clamp 1: every data weight 1 instead of up to 10: a weaker data term, a
  // lower minimum (measured 1247 against 1323).
  const auto clamp = run([](Field& f) { f.setAnisotropyClamp(1.0); });
  EXPECT_EQ(clamp->getOptions().anisotropy_clamp, 1.0);
  EXPECT_LT(clamp->getReport().final_energy, 0.97 * base->getReport().final_energy);
}

// Without a model the field estimates one with its curvature options.
TEST(PrincipalDirectionField, CurvatureOptionsReachItsEstimate)
{
  const auto cloud = toPcl(makeSynth("ellipsoid", 2000, 0.25, false));
  locus::RobustCurvatureOptions small;
  small.region_factor = 2.0;
  Field a(2), b(2);
  b.setCurvatureOptions(small);
  EXPECT_EQ(b.getOptions().curvature_options.region_factor, 2.0);
  locus::CurvatureModel ma, mb;
  a.setInputCloud(cloud);
  b.setInputCloud(cloud);
  ASSERT_TRUE(a.compute(ma));
  ASSERT_TRUE(b.compute(mb));
  double ra = 0.0, rb = 0.0;
  for (std::size_t i = 0; i < ma.size(); ++i) {
    ra += static_cast<double>(ma.regionIndices(i).size());
    rb += static_cast<double>(mb.regionIndices(i).size());
  }
  EXPECT_LT(rb, 0.7 * ra);
}
