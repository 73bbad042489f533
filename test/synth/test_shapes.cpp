/// \file test_shapes.cpp
/// \brief Random, the analytic shapes and the implicit machinery: frames,
/// finite-difference checks of normals and shape operators, area-uniformity
/// (chi-square), closest points and the factory.
#include <locus/synth/metrics.h>
#include <locus/synth/shapes.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

using locus::synth::ImplicitFunctions;
using locus::synth::lineAngleDegrees;
using locus::synth::makeImplicitShape;
using locus::synth::makeShape;
using locus::synth::Random;
using locus::synth::Shape;
using locus::synth::shapeNames;
using locus::synth::SurfacePoint;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Implicit torus (|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2), negative inside.
ImplicitFunctions
torusFunctions(double R, double r)
{
  ImplicitFunctions f;
  f.value = [R, r](const Eigen::Vector3d& p) {
    const double q = p.squaredNorm() + R * R - r * r;
    return q * q - 4.0 * R * R * (p.x() * p.x() + p.y() * p.y());
  };
  f.gradient = [R, r](const Eigen::Vector3d& p) {
    const double q = p.squaredNorm() + R * R - r * r;
    return Eigen::Vector3d(4.0 * q * p -
                           8.0 * R * R * Eigen::Vector3d(p.x(), p.y(), 0.0));
  };
  f.hessian = [R, r](const Eigen::Vector3d& p) {
    const double q = p.squaredNorm() + R * R - r * r;
    Eigen::Matrix3d h = 8.0 * p * p.transpose() + 4.0 * q * Eigen::Matrix3d::Identity();
    h(0, 0) -= 8.0 * R * R;
    h(1, 1) -= 8.0 * R * R;
    return h;
  };
  return f;
}

/// Implicit sphere |p|^2 - r^2.
ImplicitFunctions
sphereFunctions(double r)
{
  ImplicitFunctions f;
  f.value = [r](const Eigen::Vector3d& p) { return p.squaredNorm() - r * r; };
  f.gradient = [](const Eigen::Vector3d& p) { return Eigen::Vector3d(2.0 * p); };
  f.hessian = [](const Eigen::Vector3d&) {
    return Eigen::Matrix3d(2.0 * Eigen::Matrix3d::Identity());
  };
  return f;
}

Shape::Ptr
buildShape(const std::string& name)
{
  if (name == "implicit_torus")
    return makeImplicitShape(name,
                             torusFunctions(1.0, 0.4),
                             Eigen::AlignedBox3d(Eigen::Vector3d(-1.5, -1.5, -0.5),
                                                 Eigen::Vector3d(1.5, 1.5, 0.5)));
  return makeShape(name, {});
}

std::vector<std::string>
allShapes()
{
  std::vector<std::string> names = shapeNames();
  names.push_back("implicit_torus");
  return names;
}

/// A vector that points outward (or to the documented side) at p.
Eigen::Vector3d
orientationReference(const std::string& name, const Eigen::Vector3d& p)
{
  if (name == "plane" || name == "saddle" || name == "monkey_saddle")
    return Eigen::Vector3d::UnitZ();
  if (name == "cylinder")
    return Eigen::Vector3d(p.x(), p.y(), 0.0);
  if (name == "torus" || name == "implicit_torus") {
    const Eigen::Vector3d radial = Eigen::Vector3d(p.x(), p.y(), 0.0).normalized();
    return p - 1.0 * radial;
  }
  if (name == "helicoid") {
    const double c = 0.2;
    const double v = p.z() / c;
    const double u = p.x() * std::cos(v) + p.y() * std::sin(v);
    return Eigen::Vector3d(std::sin(v), -std::cos(v), u / c); // x_u x x_v / c
  }
  return p; // sphere, ellipsoid, cube: star-shaped about the origin
}

/// The length over which the shape's curvature changes (finite-difference
/// steps scale with it): the bumps' width on the bumpy sphere, else the
/// shape's own scale (infinite here: the diagonal then decides).
double
featureSize(const std::string& name)
{
  return name == "bumpy_sphere" ? 0.1 : std::numeric_limits<double>::infinity();
}

double
diagonalOf(const Shape& shape)
{
  return shape.boundingBox().diagonal().norm();
}

/// Upper 0.001 quantile of chi-square (Wilson-Hilferty).
double
chiSquareCritical(int dof)
{
  const double k = dof;
  const double z = 3.090232;
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}

class ShapeTest : public ::testing::TestWithParam<std::string>
{
protected:
  void SetUp() override
  {
    shape_ = buildShape(GetParam());
    ASSERT_NE(shape_, nullptr);
    diag_ = diagonalOf(*shape_);
  }
  /// Samples away from rims and edges (finite differences stay on the patch).
  std::vector<SurfacePoint> interiorSamples(int n, std::uint64_t seed) const
  {
    Random rng(seed);
    std::vector<SurfacePoint> out;
    while (static_cast<int>(out.size()) < n) {
      SurfacePoint sp = shape_->sample(rng);
      if (!sp.boundary && !sp.near_edge)
        out.push_back(sp);
    }
    return out;
  }
  Shape::Ptr shape_;
  double diag_{1.0};
};

} // namespace

// ---------------------------------------------------------------------------
// Random
// ---------------------------------------------------------------------------

TEST(Random, MatchesTheDocumentedFormulas)
{
  std::mt19937_64 engine(7);
  Random rng(7);
  for (int i = 0; i < 100; ++i)
    EXPECT_EQ(rng.uniform(), static_cast<double>(engine() >> 11) * 0x1.0p-53);
}

TEST(Random, DeterministicPerSeed)
{
  Random a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const double x = a.gaussian();
    EXPECT_EQ(x, b.gaussian());
    differs = differs || (x != c.gaussian());
  }
  EXPECT_TRUE(differs);
}

TEST(Random, UniformAndGaussianMoments)
{
  Random rng(1);
  const int n = 200000;
  double s1 = 0.0, s2 = 0.0, g1 = 0.0, g2 = 0.0, g4 = 0.0;
  int within_one = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    s1 += u;
    s2 += u * u;
    const double g = rng.gaussian();
    g1 += g;
    g2 += g * g;
    g4 += g * g * g * g;
    within_one += std::abs(g) < 1.0;
  }
  EXPECT_NEAR(s1 / n, 0.5, 0.003);
  EXPECT_NEAR(s2 / n - (s1 / n) * (s1 / n), 1.0 / 12.0, 0.001);
  EXPECT_NEAR(g1 / n, 0.0, 0.01);
  EXPECT_NEAR(g2 / n, 1.0, 0.01);
  EXPECT_NEAR(g4 / n, 3.0, 0.06);
  EXPECT_NEAR(static_cast<double>(within_one) / n, 0.682689, 0.004);
  for (int i = 0; i < 1000; ++i) {
    const double x = rng.uniform(-2.0, 3.0);
    EXPECT_GE(x, -2.0);
    EXPECT_LT(x, 3.0);
  }
}

TEST(Random, IndexIsUnbiased)
{
  Random rng(3);
  EXPECT_EQ(rng.index(0), 0u);
  EXPECT_EQ(rng.index(1), 0u);
  const int n = 7, draws = 70000;
  std::vector<int> counts(n, 0);
  for (int i = 0; i < draws; ++i) {
    const auto k = rng.index(n);
    ASSERT_LT(k, static_cast<std::uint64_t>(n));
    ++counts[k];
  }
  double chi2 = 0.0;
  for (const int c : counts)
    chi2 += (c - draws / n) * (c - draws / n) / static_cast<double>(draws / n);
  EXPECT_LT(chi2, chiSquareCritical(n - 1));
  // A large n near 2^63 (where a plain modulo would be biased) stays in range.
  const std::uint64_t big = (std::uint64_t{1} << 63) + 12345;
  int upper = 0;
  for (int i = 0; i < 2000; ++i) {
    const auto k = rng.index(big);
    ASSERT_LT(k, big);
    upper += k >= big / 2;
  }
  EXPECT_NEAR(upper / 2000.0, 0.5, 0.05);
}

TEST(Random, UnitVectorsAreUniform)
{
  Random rng(5);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  const int n = 50000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d v = rng.unitVector();
    ASSERT_NEAR(v.norm(), 1.0, 1e-14);
    mean += v;
    second += v * v.transpose();
  }
  EXPECT_LT((mean / n).norm(), 0.02);
  EXPECT_LT((second / n - Eigen::Matrix3d::Identity() / 3.0).norm(), 0.02);
}

// ---------------------------------------------------------------------------
// Geometry of every shape
// ---------------------------------------------------------------------------

TEST_P(ShapeTest, FrameIsOrthonormalOrderedAndOriented)
{
  Random rng(11);
  const Eigen::AlignedBox3d box = shape_->boundingBox();
  for (int i = 0; i < 400; ++i) {
    const SurfacePoint sp = shape_->sample(rng);
    ASSERT_TRUE(sp.position.allFinite());
    EXPECT_NEAR(sp.normal.norm(), 1.0, 1e-12);
    EXPECT_NEAR(sp.d1.norm(), 1.0, 1e-12);
    EXPECT_NEAR(sp.d1.dot(sp.normal), 0.0, 1e-12);
    EXPECT_LT((sp.d2 - sp.normal.cross(sp.d1)).norm(), 1e-12);
    EXPECT_GE(sp.k1, sp.k2);
    EXPECT_GT(sp.normal.dot(orientationReference(GetParam(), sp.position)), 0.0)
        << "normal not outward at " << sp.position.transpose();
    EXPECT_LT(box.exteriorDistance(sp.position), 1e-9 * diag_);
  }
}

TEST_P(ShapeTest, SamplesLieOnTheSurface)
{
  Random rng(12);
  for (int i = 0; i < 300; ++i) {
    const SurfacePoint sp = shape_->sample(rng);
    const SurfacePoint q = shape_->closestPoint(sp.position);
    EXPECT_LT((q.position - sp.position).norm(), 1e-9 * diag_);
    if (sp.near_edge)
      continue; // an edge point may be given either face
    EXPECT_LT((q.normal - sp.normal).norm(), 1e-7);
    EXPECT_NEAR(q.k1, sp.k1, 1e-7 * (1.0 + std::abs(sp.k1)));
    EXPECT_NEAR(q.k2, sp.k2, 1e-7 * (1.0 + std::abs(sp.k2)));
  }
}

TEST_P(ShapeTest, NormalMatchesFiniteDifferences)
{
  const double e = 1e-4 * std::min(diag_, featureSize(GetParam()));
  for (const SurfacePoint& sp : interiorSamples(200, 13)) {
    const Eigen::Vector3d a = shape_->closestPoint(sp.position + e * sp.d1).position -
                              shape_->closestPoint(sp.position - e * sp.d1).position;
    const Eigen::Vector3d b = shape_->closestPoint(sp.position + e * sp.d2).position -
                              shape_->closestPoint(sp.position - e * sp.d2).position;
    const Eigen::Vector3d n = a.cross(b).normalized();
    EXPECT_LT((n - sp.normal).norm(), 1e-6) << "at " << sp.position.transpose();
    // Moving along the normal keeps the same closest point.
    const double delta = 1e-3 * diag_;
    EXPECT_LT(
        (shape_->closestPoint(sp.position + delta * sp.normal).position - sp.position)
            .norm(),
        1e-9 * diag_);
    EXPECT_LT(
        (shape_->closestPoint(sp.position - delta * sp.normal).position - sp.position)
            .norm(),
        1e-9 * diag_);
  }
}

TEST_P(ShapeTest, ShapeOperatorMatchesFiniteDifferences)
{
  // dN = S dp with S = k1 d1 d1^T + k2 d2 d2^T, by central differences of the
  // normal field along d1 and d2 (points moved onto the surface).
  const double e = 1e-4 * std::min(diag_, featureSize(GetParam()));
  for (const SurfacePoint& sp : interiorSamples(200, 14)) {
    const Eigen::Matrix3d s =
        sp.k1 * sp.d1 * sp.d1.transpose() + sp.k2 * sp.d2 * sp.d2.transpose();
    const double kmax = std::max(std::abs(sp.k1), std::abs(sp.k2));
    for (const Eigen::Vector3d& d : {sp.d1, sp.d2}) {
      const SurfacePoint plus = shape_->closestPoint(sp.position + e * d);
      const SurfacePoint minus = shape_->closestPoint(sp.position - e * d);
      const Eigen::Vector3d dp = plus.position - minus.position;
      const Eigen::Vector3d dn = plus.normal - minus.normal;
      EXPECT_LT((dn - s * dp).norm(), 1e-5 * (1.0 + kmax) * dp.norm())
          << "at " << sp.position.transpose() << " k1 " << sp.k1 << " k2 " << sp.k2;
    }
  }
}

TEST_P(ShapeTest, ClosestPointIsAStationaryGlobalMinimum)
{
  Random rng(15);
  std::vector<Eigen::Vector3d> pool;
  for (int i = 0; i < 4000; ++i)
    pool.push_back(shape_->sample(rng).position);
  const Eigen::AlignedBox3d box = shape_->boundingBox();
  for (int i = 0; i < 150; ++i) {
    Eigen::Vector3d p;
    if (i % 5 == 4) {
      // Far points: anywhere in a box twice the size.
      for (int k = 0; k < 3; ++k)
        p[k] =
            box.center()[k] + rng.uniform(-1.0, 1.0) * (0.5 * box.sizes()[k] + diag_);
    } else
      p = shape_->sample(rng).position +
          rng.uniform(0.0, 0.3) * diag_ * rng.unitVector();
    const SurfacePoint q = shape_->closestPoint(p);
    ASSERT_TRUE(q.position.allFinite());
    // On the surface.
    EXPECT_LT((shape_->closestPoint(q.position).position - q.position).norm(),
              1e-9 * diag_);
    // Stationary: p - q along the normal (not at a rim or an edge).
    if (!q.boundary && !q.near_edge) {
      const Eigen::Vector3d r = p - q.position;
      EXPECT_LT((r - r.dot(q.normal) * q.normal).norm(), 1e-8 * diag_)
          << "query " << p.transpose();
    }
    // No sample is closer.
    double nearest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& s : pool)
      nearest = std::min(nearest, (s - p).norm());
    EXPECT_GE(nearest, (q.position - p).norm() - 1e-12) << "query " << p.transpose();
  }
}

TEST_P(ShapeTest, FarAndDegenerateQueriesTerminate)
{
  const Eigen::Vector3d centre = shape_->boundingBox().center();
  const std::vector<Eigen::Vector3d> queries = {centre,
                                                Eigen::Vector3d::Zero(),
                                                Eigen::Vector3d(0.0, 0.0, 5.0),
                                                Eigen::Vector3d(1e3, -2e3, 3e3),
                                                Eigen::Vector3d(1e6, 1e6, -1e6)};
  for (const Eigen::Vector3d& p : queries) {
    const SurfacePoint q = shape_->closestPoint(p);
    ASSERT_TRUE(q.position.allFinite()) << p.transpose();
    EXPECT_TRUE(q.normal.allFinite());
    EXPECT_LT((shape_->closestPoint(q.position).position - q.position).norm(),
              1e-9 * diag_);
    EXPECT_LT(shape_->boundingBox().exteriorDistance(q.position), 1e-6 * diag_);
    EXPECT_GE(shape_->distance(p), 0.0);
  }
}

TEST_P(ShapeTest, RebuildsFromItsParameters)
{
  if (GetParam() == "implicit_torus")
    GTEST_SKIP() << "implicit shapes are not built by name";
  std::string error;
  const Shape::Ptr copy = makeShape(shape_->name(), shape_->parameters(), &error);
  ASSERT_NE(copy, nullptr) << error;
  EXPECT_EQ(copy->parameters(), shape_->parameters());
  EXPECT_DOUBLE_EQ(copy->area(), shape_->area());
  Random a(21), b(21);
  for (int i = 0; i < 50; ++i)
    EXPECT_EQ(shape_->sample(a).position, copy->sample(b).position);
}

INSTANTIATE_TEST_SUITE_P(AllShapes,
                         ShapeTest,
                         ::testing::ValuesIn(allShapes()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

// ---------------------------------------------------------------------------
// Known values
// ---------------------------------------------------------------------------

TEST(ShapeValues, SphereCylinderTorus)
{
  Random rng(31);
  const Shape::Ptr sphere = makeShape("sphere", {{"r", 2.0}});
  for (int i = 0; i < 100; ++i) {
    const SurfacePoint sp = sphere->sample(rng);
    EXPECT_DOUBLE_EQ(sp.k1, 0.5);
    EXPECT_DOUBLE_EQ(sp.k2, 0.5);
    EXPECT_LT((sp.normal - sp.position / 2.0).norm(), 1e-14);
    // Umbilic convention: d1 is the projection of +z.
    const Eigen::Vector3d z =
        (Eigen::Vector3d::UnitZ() - sp.normal.z() * sp.normal).normalized();
    EXPECT_LT((sp.d1 - z).norm(), 1e-9);
  }
  const Shape::Ptr cylinder = makeShape("cylinder", {});
  for (int i = 0; i < 100; ++i) {
    const SurfacePoint sp = cylinder->sample(rng);
    EXPECT_DOUBLE_EQ(sp.k1, 2.0);
    EXPECT_DOUBLE_EQ(sp.k2, 0.0);
    EXPECT_LT((sp.d2 - Eigen::Vector3d::UnitZ()).norm(), 1e-14);
    EXPECT_EQ(sp.boundary, std::abs(sp.position.z()) > 1.0 - 0.02);
  }
  const Shape::Ptr torus = makeShape("torus", {});
  for (int i = 0; i < 100; ++i) {
    const SurfacePoint sp = torus->sample(rng);
    const Eigen::Vector3d p = sp.position;
    const double rho = std::hypot(p.x(), p.y());
    const double cv = (rho - 1.0) / 0.4;
    EXPECT_NEAR(sp.k1, 2.5, 1e-12);
    EXPECT_NEAR(sp.k2, cv / (1.0 + 0.4 * cv), 1e-12);
    // d1 along the meridian: no component along the parallel.
    EXPECT_NEAR(sp.d1.dot(Eigen::Vector3d(-p.y(), p.x(), 0.0) / rho), 0.0, 1e-12);
    EXPECT_NEAR(std::hypot(rho - 1.0, p.z()), 0.4, 1e-12);
  }
}

TEST(ShapeValues, SaddleEllipsoidHelicoidCube)
{
  const Shape::Ptr saddle = makeShape("saddle", {{"a", 2.0}});
  SurfacePoint sp = saddle->closestPoint(Eigen::Vector3d(0.0, 0.0, 0.1));
  EXPECT_NEAR(sp.position.norm(), 0.0, 1e-12);
  EXPECT_NEAR(sp.k1, 2.0, 1e-12); // z = (x^2 - y^2): bends away from n along y
  EXPECT_NEAR(sp.k2, -2.0, 1e-12);
  EXPECT_NEAR(std::abs(sp.d1.y()), 1.0, 1e-12);

  const Shape::Ptr monkey = makeShape("monkey_saddle", {});
  sp = monkey->closestPoint(Eigen::Vector3d(0.0, 0.0, -0.05));
  EXPECT_NEAR(sp.k1, 0.0, 1e-12);
  EXPECT_NEAR(sp.k2, 0.0, 1e-12);

  const Shape::Ptr ellipsoid = makeShape("ellipsoid", {});
  sp = ellipsoid->closestPoint(Eigen::Vector3d(3.0, 0.0, 0.0));
  EXPECT_LT((sp.position - Eigen::Vector3d(1.0, 0.0, 0.0)).norm(), 1e-12);
  EXPECT_NEAR(sp.k1, 1.0 / 0.36, 1e-12);
  EXPECT_NEAR(sp.k2, 1.0 / 0.64, 1e-12);
  EXPECT_NEAR(std::abs(sp.d1.z()), 1.0, 1e-12);
  // Inside the ellipsoid near its centre, the closest point is near the end
  // of the shortest axis.
  sp = ellipsoid->closestPoint(Eigen::Vector3d(0.01, 0.01, 0.0));
  EXPECT_NEAR(std::abs(sp.position.z()), 0.6, 1e-3);
  EXPECT_LT((sp.position - Eigen::Vector3d(0.01, 0.01, 0.0)).norm(), 0.6);
  sp = ellipsoid->closestPoint(Eigen::Vector3d::Zero());
  EXPECT_NEAR(std::abs(sp.position.z()), 0.6, 1e-15);

  const Shape::Ptr helicoid = makeShape("helicoid", {});
  Random rng(32);
  for (int i = 0; i < 100; ++i) {
    sp = helicoid->sample(rng);
    const double v = sp.position.z() / 0.2;
    const double u = sp.position.x() * std::cos(v) + sp.position.y() * std::sin(v);
    EXPECT_NEAR(sp.k1, 0.2 / (0.04 + u * u), 1e-10);
    EXPECT_NEAR(sp.k2, -sp.k1, 1e-10);
  }

  const Shape::Ptr cube = makeShape("cube", {});
  std::vector<int> faces(6, 0);
  for (int i = 0; i < 600; ++i) {
    sp = cube->sample(rng);
    ASSERT_GE(sp.patch, 0);
    ASSERT_LT(sp.patch, 6);
    ++faces[sp.patch];
    const int axis = sp.patch / 2;
    EXPECT_DOUBLE_EQ(sp.normal[axis], sp.patch % 2 == 0 ? 1.0 : -1.0);
    EXPECT_DOUBLE_EQ(sp.position[axis], sp.patch % 2 == 0 ? 0.5 : -0.5);
    EXPECT_DOUBLE_EQ(std::abs(sp.d1[(axis + 1) % 3]), 1.0);
    EXPECT_EQ(sp.k1, 0.0);
    const double a = std::abs(sp.position[(axis + 1) % 3]);
    const double b = std::abs(sp.position[(axis + 2) % 3]);
    EXPECT_EQ(sp.near_edge, std::max(a, b) > 0.5 - 0.02);
  }
  for (const int count : faces)
    EXPECT_GT(count, 60);
}

TEST(ShapeValues, ImplicitGeometryMatchesAnalyticShapes)
{
  const Shape::Ptr torus = makeShape("torus", {});
  const ImplicitFunctions tf = torusFunctions(1.0, 0.4);
  Random rng(33);
  for (int i = 0; i < 200; ++i) {
    const SurfacePoint a = torus->sample(rng);
    const SurfacePoint b = locus::synth::implicitGeometry(tf, a.position);
    EXPECT_LT((a.normal - b.normal).norm(), 1e-12);
    EXPECT_NEAR(a.k1, b.k1, 1e-10);
    EXPECT_NEAR(a.k2, b.k2, 1e-10);
    EXPECT_LT(lineAngleDegrees(a.d1, b.d1), 1e-6);
    EXPECT_LT((b.d2 - b.normal.cross(b.d1)).norm(), 1e-12);
  }
  // Umbilics: the implicit sphere uses the same reference tangent.
  const Shape::Ptr sphere = makeShape("sphere", {});
  const ImplicitFunctions sf = sphereFunctions(1.0);
  for (int i = 0; i < 200; ++i) {
    const SurfacePoint a = sphere->sample(rng);
    const SurfacePoint b = locus::synth::implicitGeometry(sf, a.position);
    EXPECT_NEAR(b.k1, 1.0, 1e-12);
    EXPECT_NEAR(b.k2, 1.0, 1e-12);
    EXPECT_LT((a.d1 - b.d1).norm(), 1e-9);
  }
  // The implicit torus shape agrees with the analytic one on closest points.
  const Shape::Ptr implicit = buildShape("implicit_torus");
  ASSERT_NE(implicit, nullptr);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p =
        torus->sample(rng).position + rng.uniform(0.0, 0.3) * rng.unitVector();
    EXPECT_LT(
        (torus->closestPoint(p).position - implicit->closestPoint(p).position).norm(),
        1e-10);
  }
  EXPECT_NEAR(implicit->area() / torus->area(), 1.0, 0.01);
  EXPECT_LT((implicit->boundingBox().min() - torus->boundingBox().min()).norm(), 0.02);
  EXPECT_LT((implicit->boundingBox().max() - torus->boundingBox().max()).norm(), 0.02);
  // No surface in the box, or missing functions: nullptr.
  EXPECT_EQ(makeImplicitShape("none",
                              sphereFunctions(0.1),
                              Eigen::AlignedBox3d(Eigen::Vector3d::Constant(1.0),
                                                  Eigen::Vector3d::Constant(2.0))),
            nullptr);
  EXPECT_EQ(makeImplicitShape("empty",
                              ImplicitFunctions{},
                              Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-1.0),
                                                  Eigen::Vector3d::Constant(1.0))),
            nullptr);
}

TEST(ShapeValues, Areas)
{
  EXPECT_NEAR(makeShape("plane", {{"size", 2.0}})->area(), 4.0, 1e-12);
  EXPECT_NEAR(makeShape("sphere", {})->area(), 4.0 * kPi, 1e-12);
  EXPECT_NEAR(makeShape("cylinder", {})->area(), 2.0 * kPi, 1e-12);
  EXPECT_NEAR(makeShape("torus", {})->area(), 4.0 * kPi * kPi * 0.4, 1e-12);
  EXPECT_NEAR(makeShape("cube", {})->area(), 6.0, 1e-12);
  EXPECT_NEAR(makeShape("ellipsoid", {{"a", 1.0}, {"b", 1.0}, {"c", 1.0}})->area(),
              4.0 * kPi,
              1e-9);
  // Thomsen's approximation (relative error below 1.1%).
  const double a = 1.0, b = 0.8, c = 0.6, q = 1.6075;
  const double thomsen =
      4.0 * kPi *
      std::pow((std::pow(a * b, q) + std::pow(a * c, q) + std::pow(b * c, q)) / 3.0,
               1.0 / q);
  EXPECT_NEAR(makeShape("ellipsoid", {})->area() / thomsen, 1.0, 0.011);
  EXPECT_NEAR(makeShape("saddle", {{"a", 0.0}})->area(), 1.0, 1e-12);
  // Saddle a = 1: midpoint rule on a fine grid.
  double sum = 0.0;
  const int n = 400;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = -0.5 + (i + 0.5) / n, y = -0.5 + (j + 0.5) / n;
      sum += std::sqrt(1.0 + x * x + y * y) / (n * n);
    }
  EXPECT_NEAR(makeShape("saddle", {})->area(), sum, 1e-6);
  // Helicoid: v_max * integral of sqrt(c^2 + u^2) over [-1, 1].
  sum = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double u = -1.0 + (i + 0.5) * 2.0 / 100000;
    sum += std::sqrt(0.04 + u * u) * 2.0 / 100000;
  }
  EXPECT_NEAR(makeShape("helicoid", {})->area(), 2.0 * kPi * sum, 1e-6);
}

// ---------------------------------------------------------------------------
// Area uniformity (chi-square, p = 0.001)
// ---------------------------------------------------------------------------

namespace {

struct UniformityModel
{
  int cells{0};
  std::function<int(const Eigen::Vector3d&)> cell;
  std::vector<double> expected; ///< unnormalised cell areas
};

int
bin(double value, double lo, double hi, int n)
{
  const int b = static_cast<int>(std::floor((value - lo) / (hi - lo) * n));
  return std::clamp(b, 0, n - 1);
}

/// Midpoint rule of f over a rectangle.
double
cellIntegral(const std::function<double(double, double)>& f,
             double x0,
             double x1,
             double y0,
             double y1)
{
  const int n = 16;
  double sum = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      sum += f(x0 + (i + 0.5) * (x1 - x0) / n, y0 + (j + 0.5) * (y1 - y0) / n);
  return sum * (x1 - x0) * (y1 - y0) / (n * n);
}

UniformityModel
gridModel(int nx,
          int ny,
          double x0,
          double x1,
          double y0,
          double y1,
          const std::function<Eigen::Vector2d(const Eigen::Vector3d&)>& coords,
          const std::function<double(double, double)>& density)
{
  UniformityModel m;
  m.cells = nx * ny;
  m.cell = [=](const Eigen::Vector3d& p) {
    const Eigen::Vector2d c = coords(p);
    return bin(c[0], x0, x1, nx) * ny + bin(c[1], y0, y1, ny);
  };
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      m.expected.push_back(cellIntegral(density,
                                        x0 + (x1 - x0) * i / nx,
                                        x0 + (x1 - x0) * (i + 1) / nx,
                                        y0 + (y1 - y0) * j / ny,
                                        y0 + (y1 - y0) * (j + 1) / ny));
  return m;
}

UniformityModel
uniformityModel(const std::string& name)
{
  const auto one = [](double, double) { return 1.0; };
  if (name == "plane")
    return gridModel(
        8,
        8,
        -0.5,
        0.5,
        -0.5,
        0.5,
        [](const Eigen::Vector3d& p) { return Eigen::Vector2d(p.x(), p.y()); },
        one);
  if (name == "sphere")
    return gridModel(
        8,
        8,
        -kPi,
        kPi,
        -1.0,
        1.0,
        [](const Eigen::Vector3d& p) {
          return Eigen::Vector2d(std::atan2(p.y(), p.x()), p.z());
        },
        one);
  if (name == "bumpy_sphere") {
    // Star-shaped: cells in (longitude, z) of the direction d = p / |p|, area
    // density rho^2 / (n . d) per solid angle, rho solving F(rho d) = 0
    // (an independent implementation of the documented F).
    const double A = 0.03, w = 25.0;
    const auto F = [=](const Eigen::Vector3d& p) {
      const double e = 0.25 * (1.0 + p.z()) * (1.0 + p.z());
      return p.norm() - 1.0 -
             A * e * std::sin(w * p.x()) * std::sin(w * p.y()) * std::sin(w * p.z());
    };
    const auto direction = [](double u, double z) {
      const double c = std::sqrt(std::max(0.0, 1.0 - z * z));
      return Eigen::Vector3d(c * std::cos(u), c * std::sin(u), z);
    };
    return gridModel(
        8,
        8,
        -kPi,
        kPi,
        -1.0,
        1.0,
        [](const Eigen::Vector3d& p) {
          const Eigen::Vector3d d = p.normalized();
          return Eigen::Vector2d(std::atan2(d.y(), d.x()), d.z());
        },
        [=](double u, double z) {
          const Eigen::Vector3d d = direction(u, z);
          double lo = 0.9, hi = 1.1; // F < 0 inside, > 0 outside, monotone
          for (int it = 0; it < 60; ++it) {
            const double mid = 0.5 * (lo + hi);
            (F(mid * d) < 0.0 ? lo : hi) = mid;
          }
          const double rho = 0.5 * (lo + hi);
          const Eigen::Vector3d p = rho * d;
          const double h = 1e-6;
          Eigen::Vector3d g;
          for (int k = 0; k < 3; ++k) {
            Eigen::Vector3d dk = Eigen::Vector3d::Zero();
            dk[k] = h;
            g[k] = (F(p + dk) - F(p - dk)) / (2.0 * h);
          }
          return rho * rho / g.normalized().dot(d);
        });
  }
  if (name == "cylinder")
    return gridModel(
        8,
        8,
        -kPi,
        kPi,
        -1.0,
        1.0,
        [](const Eigen::Vector3d& p) {
          return Eigen::Vector2d(std::atan2(p.y(), p.x()), p.z());
        },
        one);
  if (name == "torus" || name == "implicit_torus")
    return gridModel(
        12,
        12,
        -kPi,
        kPi,
        -kPi,
        kPi,
        [](const Eigen::Vector3d& p) {
          const double rho = std::hypot(p.x(), p.y());
          return Eigen::Vector2d(std::atan2(p.y(), p.x()),
                                 std::atan2(p.z(), rho - 1.0));
        },
        [](double, double v) { return 1.0 + 0.4 * std::cos(v); });
  if (name == "saddle" || name == "monkey_saddle") {
    const bool saddle = name == "saddle";
    return gridModel(
        8,
        8,
        -0.5,
        0.5,
        -0.5,
        0.5,
        [](const Eigen::Vector3d& p) { return Eigen::Vector2d(p.x(), p.y()); },
        [saddle](double x, double y) {
          const double fx = saddle ? x : 3.0 * (x * x - y * y);
          const double fy = saddle ? -y : -6.0 * x * y;
          return std::sqrt(1.0 + fx * fx + fy * fy);
        });
  }
  if (name == "helicoid")
    return gridModel(
        10,
        6,
        -1.0,
        1.0,
        0.0,
        2.0 * kPi,
        [](const Eigen::Vector3d& p) {
          const double v = p.z() / 0.2;
          return Eigen::Vector2d(p.x() * std::cos(v) + p.y() * std::sin(v), v);
        },
        [](double u, double) { return std::sqrt(0.04 + u * u); });
  if (name == "ellipsoid")
    return gridModel(
        8,
        8,
        -kPi,
        kPi,
        -1.0,
        1.0,
        [](const Eigen::Vector3d& p) {
          const Eigen::Vector3d d = Eigen::Vector3d(p.x(), p.y() / 0.8, p.z() / 0.6);
          return Eigen::Vector2d(std::atan2(d.y(), d.x()), d.z());
        },
        [](double phi, double t) {
          const double s = std::sqrt(1.0 - t * t);
          const Eigen::Vector3d d(s * std::cos(phi), s * std::sin(phi), t);
          return Eigen::Vector3d(d.x(), d.y() / 0.8, d.z() / 0.6).norm();
        });
  // cube: face x 3 x 3 cells
  UniformityModel m;
  m.cells = 54;
  m.cell = [](const Eigen::Vector3d& p) {
    int axis = 0;
    p.cwiseAbs().maxCoeff(&axis);
    const int face = 2 * axis + (p[axis] > 0.0 ? 0 : 1);
    return face * 9 + bin(p[(axis + 1) % 3], -0.5, 0.5, 3) * 3 +
           bin(p[(axis + 2) % 3], -0.5, 0.5, 3);
  };
  m.expected.assign(54, 1.0);
  return m;
}

} // namespace

TEST_P(ShapeTest, SamplingIsAreaUniform)
{
  const UniformityModel model = uniformityModel(GetParam());
  ASSERT_EQ(static_cast<int>(model.expected.size()), model.cells);
  const int n = GetParam() == "implicit_torus" ? 10000 : 20000;
  std::vector<int> counts(model.cells, 0);
  Random rng(41);
  for (int i = 0; i < n; ++i)
    ++counts[model.cell(shape_->sample(rng).position)];
  double total = 0.0;
  for (const double e : model.expected)
    total += e;
  double chi2 = 0.0;
  for (int c = 0; c < model.cells; ++c) {
    const double expected = n * model.expected[c] / total;
    chi2 += (counts[c] - expected) * (counts[c] - expected) / expected;
  }
  EXPECT_LT(chi2, chiSquareCritical(model.cells - 1))
      << "chi-square " << chi2 << " over " << model.cells << " cells";
}

TEST(ShapeUniformity, ChiSquareDetectsParameterUniformSampling)
{
  // The test above has power: sampling the torus uniformly in (u, v) instead
  // of in area fails it.
  const UniformityModel model = uniformityModel("torus");
  std::vector<int> counts(model.cells, 0);
  Random rng(42);
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform(-kPi, kPi), v = rng.uniform(-kPi, kPi);
    const double rho = 1.0 + 0.4 * std::cos(v);
    ++counts[model.cell(
        Eigen::Vector3d(rho * std::cos(u), rho * std::sin(u), 0.4 * std::sin(v)))];
  }
  double total = 0.0, chi2 = 0.0;
  for (const double e : model.expected)
    total += e;
  for (int c = 0; c < model.cells; ++c) {
    const double expected = n * model.expected[c] / total;
    chi2 += (counts[c] - expected) * (counts[c] - expected) / expected;
  }
  EXPECT_GT(chi2, chiSquareCritical(model.cells - 1));
}

// ---------------------------------------------------------------------------
// Factory
// ---------------------------------------------------------------------------

TEST(MakeShape, EveryNameBuildsWithDefaults)
{
  const std::vector<std::string> names = shapeNames();
  for (const char* required : {"plane",
                               "sphere",
                               "cylinder",
                               "torus",
                               "saddle",
                               "ellipsoid",
                               "helicoid",
                               "cube"})
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  for (const std::string& name : names) {
    std::string error = "stale";
    const Shape::Ptr shape = makeShape(name, {}, &error);
    ASSERT_NE(shape, nullptr) << name << ": " << error;
    EXPECT_TRUE(error.empty());
    EXPECT_EQ(shape->name(), name);
    EXPECT_GT(shape->area(), 0.0);
  }
  const auto torus = makeShape("torus", {});
  EXPECT_EQ(torus->parameters(),
            (std::map<std::string, double>{{"R", 1.0}, {"r", 0.4}}));
  EXPECT_NEAR(torus->boundingBox().diagonal().norm(), 4.04, 0.001);
  const auto cube = makeShape("cube", {});
  EXPECT_EQ(cube->parameters(),
            (std::map<std::string, double>{{"side", 1.0}, {"band", 0.02}}));
  const auto cylinder = makeShape("cylinder", {});
  EXPECT_EQ(cylinder->parameters().at("r"), 0.5);
  EXPECT_EQ(cylinder->parameters().at("height"), 2.0);
}

TEST(MakeShape, RejectsBadInput)
{
  std::string error;
  EXPECT_EQ(makeShape("klein_bottle", {}, &error), nullptr);
  EXPECT_NE(error.find("klein_bottle"), std::string::npos) << error;
  EXPECT_EQ(makeShape("sphere", {{"r", -1.0}}, &error), nullptr);
  EXPECT_NE(error.find("'r'"), std::string::npos) << error;
  EXPECT_EQ(makeShape("sphere", {{"r", 0.0}}, &error), nullptr);
  EXPECT_EQ(makeShape("torus", {{"R", 0.3}, {"r", 0.4}}, &error), nullptr);
  EXPECT_NE(error.find("R > r"), std::string::npos) << error;
  EXPECT_EQ(makeShape("torus", {{"R", 0.4}}, &error), nullptr);
  EXPECT_EQ(makeShape("torus", {{"radius", 1.0}}, &error), nullptr);
  EXPECT_NE(error.find("radius"), std::string::npos) << error;
  EXPECT_EQ(makeShape("sphere", {{"r", std::nan("")}}, &error), nullptr);
  EXPECT_EQ(makeShape("cube", {{"side", 0.0}}, &error), nullptr);
  EXPECT_EQ(makeShape("cube", {{"band", -0.1}}, &error), nullptr);
  EXPECT_EQ(makeShape("cylinder", {{"height", -2.0}}, &error), nullptr);
  EXPECT_EQ(makeShape("ellipsoid", {{"b", 0.0}}, &error), nullptr);
  EXPECT_EQ(makeShape("helicoid", {{"c", 0.0}}, &error), nullptr);
  // Bumps so steep the surface would fold (not star-shaped), or no bumps'
  // frequency: refused with the rule.
  EXPECT_EQ(makeShape("bumpy_sphere", {{"amplitude", 0.05}}, &error), nullptr);
  EXPECT_NE(error.find("star-shaped"), std::string::npos) << error;
  EXPECT_EQ(makeShape("bumpy_sphere", {{"frequency", 0.0}}, &error), nullptr);
  EXPECT_EQ(makeShape("bumpy_sphere", {{"r", -1.0}}, &error), nullptr);
  EXPECT_NE(makeShape("bumpy_sphere", {{"amplitude", 0.0}}, &error),
            nullptr);                                       // a sphere
  EXPECT_EQ(makeShape("plane", {{"size", -1.0}}), nullptr); // no error string
}

TEST(MakeShape, NonDefaultParametersRoundTrip)
{
  const std::vector<std::pair<std::string, std::map<std::string, double>>> cases = {
      {"torus", {{"R", 2.0}, {"r", 0.5}}},
      {"ellipsoid", {{"a", 0.5}, {"b", 1.5}, {"c", 1.0}}},
      {"helicoid", {{"c", 0.3}, {"umax", 0.5}, {"vmax", 1.0}, {"band", 0.01}}},
      {"saddle", {{"a", -0.5}, {"size", 2.0}}}};
  for (const auto& [name, parameters] : cases) {
    const Shape::Ptr shape = makeShape(name, parameters);
    ASSERT_NE(shape, nullptr) << name;
    const Shape::Ptr copy = makeShape(shape->name(), shape->parameters());
    ASSERT_NE(copy, nullptr);
    EXPECT_EQ(copy->parameters(), shape->parameters());
    for (const auto& [key, value] : parameters)
      EXPECT_EQ(shape->parameters().at(key), value) << name << " " << key;
    Random a(5), b(5);
    for (int i = 0; i < 20; ++i)
      EXPECT_EQ(shape->sample(a).position, copy->sample(b).position);
  }
  // Ellipsoid with a non-sorted axis order: closest points stay exact.
  const Shape::Ptr e = makeShape("ellipsoid", {{"a", 0.5}, {"b", 1.5}, {"c", 1.0}});
  const SurfacePoint sp = e->closestPoint(Eigen::Vector3d(0.0, 4.0, 0.0));
  EXPECT_LT((sp.position - Eigen::Vector3d(0.0, 1.5, 0.0)).norm(), 1e-12);
}

// The patches of makePatch: exact curvature of each surface at every sample,
// samples inside the square, and nullptr for an unknown surface or bad sizes.
TEST(Patch, ExactCurvatureInsideTheSquare)
{
  struct Case
  {
    const char* surface;
    double r, k1_at_origin, k2_at_origin;
  };
  for (const Case& c : {Case{"plane", 1.0, 0.0, 0.0},
                        Case{"sphere", 2.0, 0.5, 0.5},
                        Case{"cylinder", 2.0, 0.5, 0.0},
                        Case{"paraboloid", 1.0, 1.0, 0.0}}) {
    const double L = 0.3;
    const auto shape = locus::synth::makePatch(c.surface, c.r, L);
    ASSERT_TRUE(shape) << c.surface;
    locus::synth::Random rng(3);
    for (int s = 0; s < 200; ++s) {
      const auto p = shape->sample(rng);
      EXPECT_LE(std::abs(p.position.x()), L + 1e-9) << c.surface;
      EXPECT_LE(std::abs(p.position.y()), L + 1e-9) << c.surface;
      EXPECT_GE(p.k1, p.k2 - 1e-12);
      if (std::string(c.surface) == "paraboloid") {
        // z = -x^2 / 2: k = 1 / (1 + x^2)^(3/2) along x.
        EXPECT_NEAR(
            p.k1, 1.0 / std::pow(1.0 + p.position.x() * p.position.x(), 1.5), 1e-6);
      } else {
        EXPECT_NEAR(p.k1, c.k1_at_origin, 1e-6) << c.surface;
        EXPECT_NEAR(p.k2, c.k2_at_origin, 1e-6) << c.surface;
      }
    }
    const auto top = shape->closestPoint(Eigen::Vector3d(0, 0, 0.01));
    EXPECT_NEAR(top.normal.z(), 1.0, 1e-9) << c.surface; // +z at the origin
  }
  EXPECT_FALSE(locus::synth::makePatch("torus", 1.0, 0.3));
  EXPECT_FALSE(locus::synth::makePatch("sphere", 1.0, 0.8)); // past 45 degrees
  EXPECT_FALSE(locus::synth::makePatch("cylinder", 1.0, 1.0));
  EXPECT_FALSE(locus::synth::makePatch("plane", 1.0, 0.0));
  EXPECT_FALSE(locus::synth::makePatch("plane", -1.0, 0.3));
  EXPECT_FALSE(locus::synth::makePatch("paraboloid", 1.0, std::nan("")));
}
