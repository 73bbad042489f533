// CurvatureLineTracer: single lines on analytic shapes against their exact
// lines of curvature (torus meridians and parallels, cylinder circles and
// rulings, helicoid, paraboloid sheet), umbilic regions and creases (sphere,
// cube), the noisy torus after denoising, the stopping rules, bad input.
#include <locus/filters/normal_driven_denoising.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/synth/generator.h>

#include <pcl/common/io.h>
#include <pcl/conversions.h>

#include <gtest/gtest.h>
#include <omp.h>

#include "locus_test_support.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>

using namespace locus_test;

namespace {

using Tracer = locus::CurvatureLineTracer<pcl::PointNormal>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;

/// A line's errors against the shape: mean tangent angle (degrees, as lines)
/// to the true direction of its family, RMS distance to the surface.
struct LineErrors
{
  double tangent{0.0};
  double distance{0.0};
  std::size_t samples{0};
};

LineErrors
errorsOf(const locus::CurvatureLine& line, const locus::synth::Shape& shape)
{
  LineErrors e;
  double sum_angle = 0.0, sum_d2 = 0.0;
  for (const auto& s : line.samples) {
    const Eigen::Vector3d p = s.position.cast<double>();
    const auto truth = shape.closestPoint(p);
    const Eigen::Vector3d d = line.family == 0 ? truth.d1 : truth.d2;
    const double c = std::min(1.0, std::abs(d.dot(s.direction.cast<double>())));
    sum_angle += std::acos(c) * kDeg;
    sum_d2 += (truth.position - p).squaredNorm();
    ++e.samples;
  }
  if (e.samples > 0) {
    e.tangent = sum_angle / e.samples;
    e.distance = std::sqrt(sum_d2 / e.samples);
  }
  return e;
}

/// A clean synthetic cloud with exact normals and its tracer.
struct Traced
{
  locus::synth::SynthCloud synth;
  Cloud::Ptr cloud;
  locus::synth::Shape::Ptr shape;
  std::unique_ptr<Tracer> tracer;
};

/// The tracer of the synthetic cloud `t.synth` of shape `t.shape`; `smoothing`
/// < 0 keeps the field's default.
void
makeTracer(Traced& t, double smoothing)
{
  t.cloud = toPcl(t.synth);
  t.tracer = std::make_unique<Tracer>(2);
  t.tracer->setInputCloud(t.cloud);
  if (smoothing >= 0.0) {
    auto o = t.tracer->getOptions().direction_options;
    o.smoothing = smoothing;
    t.tracer->setDirectionOptions(o);
  }
}

Traced
tracerOf(const std::string& name,
         std::size_t n,
         double smoothing = -1.0,
         const std::map<std::string, double>& params = {})
{
  Traced t;
  t.synth = makeSynth(name, n, 0.0, true, 0.0, 7, params);
  t.shape = locus::synth::makeShape(name, params);
  makeTracer(t, smoothing);
  return t;
}

/// A clean patch (makePatch) at `spacing`, exact normals.
Traced
patchOf(const std::string& surface, double r, double half_width, double spacing)
{
  Traced t;
  t.shape = locus::synth::makePatch(surface, r, half_width);
  locus::synth::GeneratorOptions g;
  g.points = static_cast<std::size_t>(t.shape->area() / (4.0 * spacing * spacing));
  g.normals = locus::synth::NormalMode::Exact;
  t.synth = locus::synth::generate(*t.shape, g);
  makeTracer(t, -1.0);
  return t;
}

/// RMS over the samples of `f(position) - f(seed's position)` (wrapped to
/// (-pi, pi] when `periodic`).
template <typename F>
double
rmsDrift(const locus::CurvatureLine& line, F f, bool periodic)
{
  const double f0 = f(line.samples[line.seed_sample].position.template cast<double>());
  double sum2 = 0.0;
  for (const auto& s : line.samples) {
    double d = f(s.position.template cast<double>()) - f0;
    if (periodic)
      d = std::remainder(d, 2.0 * kPi);
    sum2 += d * d;
  }
  return std::sqrt(sum2 / std::max<std::size_t>(1, line.samples.size()));
}

/// The index of the data point nearest to `x` (brute force).
std::uint32_t
nearestPoint(const Cloud& cloud, const Eigen::Vector3d& x)
{
  std::uint32_t best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double d = (cloud[i].getVector3fMap().cast<double>() - x).squaredNorm();
    if (d < bd) {
      bd = d;
      best = static_cast<std::uint32_t>(i);
    }
  }
  return best;
}

void
print(const char* what, const locus::CurvatureLine& line, const LineErrors& e, double h)
{
  std::printf(
      "%s: family %d, %zu samples, length %.3f, closed %d gap %.3f h, stops %s / "
      "%s, tangent %.3f deg, distance %.4f h, steps %zu (retries %zu, lop %zu, "
      "mean step %.3f h)\n",
      what,
      line.family,
      line.samples.size(),
      line.length(),
      line.closed,
      line.closure_gap / h,
      locus::toString(line.stop_start),
      locus::toString(line.stop_end),
      e.tangent,
      e.distance / h,
      line.stats.steps,
      line.stats.retries,
      line.stats.lop_iterations,
      line.stats.mean_step / h);
}

} // namespace

// Torus (R = 1, r = 0.4): family 0 (d1, k1 = 1/r) are the meridians u =
// const, family 1 the parallels v = const. From any seed a line closes on
// itself within 0.5 h and keeps its angle. With the exact field (no smoothing)
// the angle stays within 0.2 degrees RMS; the default field (smoothing 0.5)
// is biased on a clean cloud (measured 0.14-0.30 degrees on the parallels:
// docs/algorithm.md), so it gets 0.35.
TEST(CurvatureLineTracer, TorusMeridiansAndParallelsClose)
{
  for (const double smoothing : {0.0, -1.0}) {
    auto t = tracerOf("torus", 20000, smoothing);
    const double h = t.synth.spacing;
    for (std::uint32_t seed : {0u, 1234u, 9876u}) {
      for (int family = 0; family < 2; ++family) {
        SCOPED_TRACE("smoothing " + std::to_string(smoothing) + " seed " +
                     std::to_string(seed) + " family " + std::to_string(family));
        t.tracer->clearLines();
        const locus::CurvatureLine line = t.tracer->traceLine(seed, family);
        const LineErrors e = errorsOf(line, *t.shape);
        print(family == 0 ? "meridian" : "parallel", line, e, h);
        ASSERT_GT(line.samples.size(), 100u);
        EXPECT_TRUE(line.closed);
        EXPECT_EQ(line.stop_start, locus::LineStop::Closed);
        EXPECT_LT(line.closure_gap, 0.5 * h);
        EXPECT_LT(e.tangent, 0.5);
        EXPECT_LT(e.distance, 0.1 * h);
        auto angle = [&](const Eigen::Vector3d& p) {
          return family == 0 ? std::atan2(p.y(), p.x())
                             : std::atan2(p.z(), std::hypot(p.x(), p.y()) - 1.0);
        };
        const double drift = rmsDrift(line, angle, true) * kDeg;
        std::printf("  rms %s drift %.4f deg\n", family == 0 ? "u" : "v", drift);
        EXPECT_LT(drift, smoothing == 0.0 ? 0.2 : 0.35);
        // The length of a meridian is 2 pi r; of a parallel 2 pi (R + r cos v).
        const Eigen::Vector3d p = line.samples[0].position.cast<double>();
        const double v = std::atan2(p.z(), std::hypot(p.x(), p.y()) - 1.0);
        const double expected =
            2.0 * kPi * (family == 0 ? 0.4 : 1.0 + 0.4 * std::cos(v));
        EXPECT_NEAR(line.length(), expected, 0.005 * expected);
        // Steps of about half the spacing, every sample registered in its cell.
        EXPECT_GT(line.stats.mean_step, 0.25 * h);
        EXPECT_LT(line.stats.mean_step, 0.6 * h);
        EXPECT_FALSE(line.cells.empty());
        for (const auto& s : line.samples)
          EXPECT_TRUE(t.tracer->getCells().contains(s.site, s.position));
      }
    }
  }
}

// Cylinder (radius 0.5, height 2, open): family 0 (k1 = 2) are circles z =
// const, family 1 (k2 = 0) the rulings, which end at the rims.
TEST(CurvatureLineTracer, CylinderCirclesAndRulings)
{
  auto t = tracerOf("cylinder", 12000);
  const double h = t.synth.spacing;
  const std::uint32_t seed = nearestPoint(*t.cloud, Eigen::Vector3d(0.5, 0.0, 0.1));
  const auto circle = t.tracer->traceLine(seed, 0);
  const auto ruling = t.tracer->traceLine(seed, 1);
  const LineErrors ec = errorsOf(circle, *t.shape), er = errorsOf(ruling, *t.shape);
  print("circle", circle, ec, h);
  print("ruling", ruling, er, h);
  EXPECT_TRUE(circle.closed);
  EXPECT_LT(circle.closure_gap, 0.5 * h);
  EXPECT_LT(rmsDrift(
                circle, [](const Eigen::Vector3d& p) { return p.z(); }, false),
            0.2 * h);
  EXPECT_NEAR(circle.length(), kPi, 0.002 * kPi);
  EXPECT_FALSE(ruling.closed);
  // At the rims: an open cell, or past the last data points.
  for (const auto stop : {ruling.stop_start, ruling.stop_end})
    EXPECT_TRUE(stop == locus::LineStop::Boundary ||
                stop == locus::LineStop::OffSurface)
        << locus::toString(stop);
  EXPECT_LT(rmsDrift(
                ruling,
                [](const Eigen::Vector3d& p) { return std::atan2(p.y(), p.x()); },
                true) *
                0.5,
            0.2 * h);
  // It runs from rim to rim, stopping within a few spacings of each.
  const float z0 = ruling.samples.front().position.z();
  const float z1 = ruling.samples.back().position.z();
  EXPECT_GT(std::max(z0, z1), 1.0 - 8.0 * h);
  EXPECT_LT(std::min(z0, z1), -1.0 + 8.0 * h);
  EXPECT_LT(ec.tangent, 0.5);
  EXPECT_LT(er.tangent, 0.5);
}

// Helicoid (u cos v, u sin v, c v): its lines of curvature are asinh(u / c) -+
// v = const (they bisect the rulings and the helices, both asymptotic).
TEST(CurvatureLineTracer, HelicoidFollowsItsAnalyticLines)
{
  auto t = tracerOf("helicoid", 20000);
  const double h = t.synth.spacing, c = 0.2;
  const std::uint32_t seed = nearestPoint(
      *t.cloud, Eigen::Vector3d(0.3 * std::cos(2.0), 0.3 * std::sin(2.0), 0.4));
  for (int family = 0; family < 2; ++family) {
    const auto line = t.tracer->traceLine(seed, family);
    const LineErrors e = errorsOf(line, *t.shape);
    print("helicoid", line, e, h);
    ASSERT_GT(line.samples.size(), 100u);
    // Measured 1.56 and 0.68 degrees (the rims and the axis, where |k| = 1 /
    // c = 5, carry most of it).
    EXPECT_LT(e.tangent, 2.0);
    EXPECT_LT(e.distance, 0.1 * h);
    // The invariant of the family the line follows.
    double best = std::numeric_limits<double>::infinity();
    for (const double sign : {1.0, -1.0}) {
      auto q = [&](const Eigen::Vector3d& p) {
        const double v = p.z() / c;
        const double u = p.x() * std::cos(v) + p.y() * std::sin(v);
        return std::asinh(u / c) - sign * v;
      };
      best = std::min(best, rmsDrift(line, q, false));
    }
    std::printf("  invariant drift %.5f\n", best);
    EXPECT_LT(best, 0.06); // measured 0.038 and 0.025, most of it at the rims
  }
}

// The dense paraboloid sheet z = -x^2 / 2 of the umbilic issue (spacing
// 0.0025): family 0 follows x (y = const), family 1 follows y (x = const), both
// from rim to rim.
TEST(CurvatureLineTracer, ParaboloidSheetFollowsXAndY)
{
  auto t = patchOf("paraboloid", 1.0, 0.2, 0.0025);
  const double h = t.synth.spacing;
  const std::uint32_t seed = nearestPoint(*t.cloud, Eigen::Vector3d(0.03, -0.02, 0.0));
  for (int family = 0; family < 2; ++family) {
    const auto line = t.tracer->traceLine(seed, family);
    const LineErrors e = errorsOf(line, *t.shape);
    print("paraboloid", line, e, h);
    EXPECT_LT(e.tangent, 0.5);
    const double drift = rmsDrift(
        line,
        [&](const Eigen::Vector3d& p) { return family == 0 ? p.y() : p.x(); },
        false);
    EXPECT_LT(drift, 0.2 * h);
    // At the rims: a boundary point, or past the last data points.
    for (const auto stop : {line.stop_start, line.stop_end})
      EXPECT_TRUE(stop == locus::LineStop::Boundary ||
                  stop == locus::LineStop::OffSurface)
          << locus::toString(stop);
    EXPECT_GT(line.length(), 0.4 - 16.0 * h);
  }
}

// Sphere: one umbilic region; its field (the reference field, then smoothed)
// has its singularities at the poles: one family closes as circles about z,
// the other runs to the poles and stops there; the lines follow the field and
// never stop at a region boundary (there is none).
TEST(CurvatureLineTracer, SphereLinesFollowTheRegionField)
{
  auto t = tracerOf("sphere", 8000);
  const double h = t.synth.spacing;
  ASSERT_TRUE(t.tracer->prepare());
  const auto& model = *t.tracer->getModel();
  ASSERT_EQ(model.umbilicRegionCount(), 1u);
  const std::uint32_t seed = nearestPoint(*t.cloud, Eigen::Vector3d(0.8, 0.0, 0.6));
  int closed = 0;
  for (int family = 0; family < 2; ++family) {
    const auto line = t.tracer->traceLine(seed, family);
    print("sphere", line, errorsOf(line, *t.shape), h);
    ASSERT_GT(line.samples.size(), 50u);
    double sum = 0.0;
    for (const auto& s : line.samples) {
      const auto& r = model[s.site];
      const Eigen::Vector3f d = family == 0 ? r.d1 : r.d2;
      sum += std::acos(std::min(1.f, std::abs(d.dot(s.direction)))) * kDeg;
    }
    EXPECT_LT(sum / line.samples.size(), 2.5); // measured 0.3 and 1.9 (the poles)
    // The sphere is one curved region: its lines cross nothing; a meridian
    // stops at the poles, the singularities of the smoothed field (Umbilic:
    // its ends are checked below), never at the region's boundary.
    for (const auto stop : {line.stop_start, line.stop_end})
      EXPECT_NE(stop, locus::LineStop::LeftRegion);
    EXPECT_LT(errorsOf(line, *t.shape).distance, 0.1 * h);
    if (line.closed) {
      ++closed;
      // The smoothed field's circles are not exactly z = const (measured 1.35 h
      // RMS, length 4.997 for 5.027).
      EXPECT_LT(rmsDrift(
                    line, [](const Eigen::Vector3d& p) { return p.z(); }, false),
                2.0 * h);
      EXPECT_NEAR(line.length(), 2.0 * kPi * 0.8, 0.06);
    } else {
      EXPECT_GT(std::abs(line.samples.front().position.z()), 0.9f);
      EXPECT_GT(std::abs(line.samples.back().position.z()), 0.9f);
    }
  }
  EXPECT_EQ(closed, 1);
}

// Cube: each face is a flat umbilic region (PrincipalDirectionField's surface
// test keeps the edge bands out: their blended normals chain the faces
// otherwise); a line seeded on a face follows the face's field, never crosses
// an edge and stops where it leaves the face, within a few spacings of the
// edge (measured: 1-8 h).
TEST(CurvatureLineTracer, CubeFaceLinesStopAtTheEdges)
{
  auto t = tracerOf("cube", 12000);
  const double h = t.synth.spacing;
  for (const Eigen::Vector3d& centre :
       {Eigen::Vector3d(0.5, 0.1, -0.05), Eigen::Vector3d(0.05, -0.1, -0.5)}) {
    const std::uint32_t seed = nearestPoint(*t.cloud, centre);
    const int face = t.synth.points[seed].truth.patch;
    int axis = 0;
    centre.cwiseAbs().maxCoeff(&axis);
    for (int family = 0; family < 2; ++family) {
      const auto line = t.tracer->traceLine(seed, family);
      print("cube", line, errorsOf(line, *t.shape), h);
      ASSERT_GT(line.samples.size(), 20u);
      for (const auto& s : line.samples) {
        EXPECT_EQ(t.shape->closestPoint(s.position.cast<double>()).patch, face);
        // On the face's plane (measured within 0.56 h: the last samples before
        // the edge band, where the support starts to round the edge).
        EXPECT_NEAR(std::abs(s.position[axis]), 0.5, 0.75 * h);
      }
      for (const auto stop : {line.stop_start, line.stop_end})
        EXPECT_TRUE(stop == locus::LineStop::LeftRegion ||
                    stop == locus::LineStop::Crease ||
                    stop == locus::LineStop::Boundary)
            << locus::toString(stop);
      // It reaches the edges: both ends within a few spacings of them.
      for (const auto* s : {&line.samples.front(), &line.samples.back()}) {
        Eigen::Vector3f p = s->position.cwiseAbs();
        p[axis] = 0.f;
        EXPECT_GT(p.maxCoeff(), 0.5f - 10.f * static_cast<float>(h));
      }
    }
  }
}

// The noisy torus of QUALITY.md's line target: noise 0.5% of the diagonal
// (1.45 h), PCA normals, the default denoising, then the tracer at its
// defaults (its own estimate and the smoothed field). Per line: mean tangent
// error at most 2 degrees, RMS distance to the true surface below a third of
// the input noise.
TEST(CurvatureLineTracer, NoisyTorusAfterDenoising)
{
  const double diag = 2.0 * std::sqrt(2.0 * 1.4 * 1.4 + 0.4 * 0.4);
  const double h = makeSynth("torus", 20000, 0.0, true).spacing;
  Traced t;
  t.synth = makeSynth("torus", 20000, 0.005 * diag / h, false);
  t.shape = locus::synth::makeShape("torus", {});
  const auto noisy = toPcl(t.synth);
  locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
  denoise.setInputCloud(noisy);
  auto clean = std::make_shared<Cloud>();
  denoise.filter(*clean);
  ASSERT_TRUE(denoise.getReport().success) << denoise.getReport().message;
  ASSERT_EQ(clean->size(), noisy->size());
  Tracer tracer(2);
  tracer.setInputCloud(clean);
  const double sigma = t.synth.noise_sigma;
  for (std::uint32_t seed : {11u, 5003u, 14999u}) {
    for (int family = 0; family < 2; ++family) {
      tracer.clearLines();
      const auto line = tracer.traceLine(seed, family);
      const LineErrors e = errorsOf(line, *t.shape);
      print("noisy torus", line, e, h);
      std::printf("  distance / noise %.3f\n", e.distance / sigma);
      ASSERT_GT(line.samples.size(), 100u);
      EXPECT_LT(e.tangent, 2.0);
      EXPECT_LT(e.distance, sigma / 3.0);
    }
  }
}

// Two meridians seeded 5 h apart at the outer equator come within 2.1 h of
// each other near the inner equator ((R - r) / (R + r) = 0.43): with a constant
// spacing S = 8 h the second stops there (0.4 S = 3.2 h) on both halves; a seed
// within 0.4 S of the first line starts no line.
TEST(CurvatureLineTracer, ProximityStopAgainstARegisteredLine)
{
  auto t = tracerOf("torus", 20000);
  const double h = t.synth.spacing;
  t.tracer->setSpacing(8.0);
  const double du = 5.0 * h / 1.4;
  const std::uint32_t a = nearestPoint(*t.cloud, Eigen::Vector3d(1.4, 0.0, 0.0));
  const std::uint32_t b = nearestPoint(
      *t.cloud, Eigen::Vector3d(1.4 * std::cos(du), 1.4 * std::sin(du), 0.0));
  const auto first = t.tracer->traceLine(a, 0);
  EXPECT_TRUE(first.closed);
  const auto second = t.tracer->traceLine(b, 0);
  EXPECT_FALSE(second.closed);
  EXPECT_EQ(second.stop_start, locus::LineStop::Proximity);
  EXPECT_EQ(second.stop_end, locus::LineStop::Proximity);
  for (const auto* s : {&second.samples.front(), &second.samples.back()})
    EXPECT_LT(std::hypot(s->position.x(), s->position.y()), 1.2); // measured 1.04, 1.06
  // The other family is not stopped by them.
  const auto parallel = t.tracer->traceLine(b, 1);
  EXPECT_TRUE(parallel.closed);
  // A seed next to the first line.
  const std::uint32_t c = nearestPoint(
      *t.cloud,
      Eigen::Vector3d(1.4 * std::cos(0.3 * du), 1.4 * std::sin(0.3 * du), 0.0));
  const auto none = t.tracer->traceLine(c, 0);
  EXPECT_EQ(none.samples.size(), 1u);
  EXPECT_EQ(none.stop_start, locus::LineStop::Proximity);
  // clearLines() forgets them: the same seed traces a whole meridian.
  t.tracer->clearLines();
  EXPECT_TRUE(t.tracer->traceLine(c, 0).closed);
  EXPECT_EQ(t.tracer->getCells().segmentCount(0),
            t.tracer->getLines().front().cells.size() > 0
                ? t.tracer->getCells().segmentCount(0)
                : 0u);
}

// Bounded work and defined outcomes: a tiny cloud, a planar patch (one flat
// region: straight lines to the rims), a seed on a boundary point, the step
// bound, bad seeds and families.
TEST(CurvatureLineTracer, BoundedWorkOnSmallAndDegenerateInput)
{
  {
    auto t = tracerOf("plane", 3000);
    const std::uint32_t seed = nearestPoint(*t.cloud, Eigen::Vector3d(0.05, 0.02, 0.0));
    for (int family = 0; family < 2; ++family) {
      const auto line = t.tracer->traceLine(seed, family);
      ASSERT_GT(line.samples.size(), 20u);
      EXPECT_FALSE(line.closed);
      for (const auto stop : {line.stop_start, line.stop_end})
        EXPECT_TRUE(stop == locus::LineStop::Boundary ||
                    stop == locus::LineStop::OffSurface ||
                    stop == locus::LineStop::LeftRegion)
            << locus::toString(stop);
      for (const auto& s : line.samples)
        EXPECT_LT(std::abs(s.position.z()), 1e-4f);
    }
    // A seed on the rim: it stops at once on that side.
    const std::uint32_t rim = nearestPoint(*t.cloud, Eigen::Vector3d(0.5, 0.0, 0.0));
    const auto r0 = t.tracer->traceLine(rim, 0);
    const auto r1 = t.tracer->traceLine(rim, 1);
    EXPECT_LT(std::min(r0.samples.size(), r1.samples.size()), 30u);
    // The step bound.
    t.tracer->clearLines();
    t.tracer->setMaxSteps(7);
    const auto bounded = t.tracer->traceLine(seed, 0);
    EXPECT_LE(bounded.stats.steps, 7u);
    EXPECT_TRUE(bounded.stop_start == locus::LineStop::MaxSteps ||
                bounded.stop_end == locus::LineStop::MaxSteps);
    // Bad seeds and families: an empty line, no crash.
    for (const auto& bad : {std::make_pair(3000000u, 0), std::make_pair(seed, 2)}) {
      const auto line = t.tracer->traceLine(bad.first, bad.second);
      EXPECT_TRUE(line.samples.empty());
      EXPECT_EQ(line.stop_end, locus::LineStop::InvalidSeed);
    }
  }
  {
    // NaN coordinates and zero normals on some points: they get no cell, a
    // seed there gives an empty line, the others trace as usual.
    auto t = tracerOf("torus", 8000);
    auto cloud = std::make_shared<Cloud>(*t.cloud);
    for (std::size_t i = 0; i < cloud->size(); i += 97) {
      (*cloud)[i].x = std::numeric_limits<float>::quiet_NaN();
      (*cloud)[i + 1].getNormalVector3fMap().setZero();
    }
    Tracer tracer(2);
    tracer.setInputCloud(cloud);
    const auto bad = tracer.traceLine(0, 0);
    EXPECT_TRUE(bad.samples.empty());
    EXPECT_EQ(bad.stop_start, locus::LineStop::InvalidSeed);
    const auto line = tracer.traceLine(5, 0);
    EXPECT_TRUE(line.closed);
    for (const auto& s : line.samples)
      EXPECT_TRUE(s.position.allFinite());
  }
  {
    auto t = tracerOf("sphere", 12); // a dozen points: bounded, no crash
    for (int family = 0; family < 2; ++family)
      EXPECT_LT(t.tracer->traceLine(0, family).samples.size(), 200u);
  }
}

// reconstruct(): one polyline per line, a closed line repeats its first index;
// the cloud has the documented fields; 1 and 2 threads give the same lines.
TEST(CurvatureLineTracer, ReconstructWritesPolylines)
{
  auto t = tracerOf("torus", 8000);
  const std::uint32_t seed = 77;
  t.tracer->setSeeds({{seed, -1}});
  pcl::PolygonMesh mesh;
  t.tracer->reconstruct(mesh);
  ASSERT_TRUE(t.tracer->getReport().success) << t.tracer->getReport().message;
  const auto& lines = t.tracer->getLines();
  ASSERT_EQ(lines.size(), 2u);
  ASSERT_EQ(mesh.polygons.size(), 2u);
  std::size_t total = 0;
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& v = mesh.polygons[k].vertices;
    EXPECT_EQ(v.size(), lines[k].samples.size() + (lines[k].closed ? 1 : 0));
    if (lines[k].closed) {
      EXPECT_EQ(v.front(), v.back());
    }
    total += lines[k].samples.size();
  }
  EXPECT_EQ(mesh.cloud.width * mesh.cloud.height, total);
  for (const char* field :
       {"x", "normal_z", "k_along", "k_across", "confidence", "line_id", "family"})
    EXPECT_GE(pcl::getFieldIndex(mesh.cloud, std::string(field)), 0) << field;
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::fromPCLPointCloud2(mesh.cloud, xyz);
  EXPECT_EQ(xyz.size(), total);
  EXPECT_EQ(t.tracer->getReport().lines, 2u);
  EXPECT_GT(t.tracer->getReport().total_length, 0.0);

  Tracer one(1);
  one.setInputCloud(t.cloud);
  one.setSeeds({{seed, -1}});
  pcl::PolygonMesh mesh1;
  one.reconstruct(mesh1);
  ASSERT_EQ(one.getLines().size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    ASSERT_EQ(one.getLines()[k].samples.size(), lines[k].samples.size());
    for (std::size_t i = 0; i < lines[k].samples.size(); ++i)
      EXPECT_EQ(one.getLines()[k].samples[i].position, lines[k].samples[i].position);
  }
  // No seeds: the network.
  one.setSeeds({});
  one.setSpacing(12.0);
  one.reconstruct(mesh1);
  EXPECT_TRUE(one.getReport().success);
  EXPECT_GT(mesh1.polygons.size(), 10u);
  EXPECT_EQ(mesh1.polygons.size(), one.getLines().size());
}

// Far from the origin, rotated, shuffled: the same line up to rounding (its
// length, closure and sample count).
TEST(CurvatureLineTracer, InvariantToPlacementAndOrder)
{
  auto t = tracerOf("torus", 8000);
  const std::uint32_t seed = 321;
  const auto base = t.tracer->traceLine(seed, 1);
  ASSERT_TRUE(base.closed);
  const Eigen::Matrix3f rot =
      Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1.f, 2.f, 3.f).normalized())
          .toRotationMatrix();
  const auto order = permutation(t.cloud->size(), 5);
  for (int variant = 0; variant < 3; ++variant) {
    auto moved = std::make_shared<Cloud>();
    std::uint32_t moved_seed = seed;
    for (std::size_t k = 0; k < t.cloud->size(); ++k) {
      const std::size_t i = variant == 2 ? order[k] : k;
      pcl::PointNormal p = (*t.cloud)[i];
      if (variant == 0)
        p.getVector3fMap() += Eigen::Vector3f(300.f, -200.f, 100.f);
      if (variant == 1) {
        p.getVector3fMap() = rot * p.getVector3fMap();
        p.getNormalVector3fMap() = rot * p.getNormalVector3fMap();
      }
      if (i == seed)
        moved_seed = static_cast<std::uint32_t>(k);
      moved->push_back(p);
    }
    Tracer tracer(2);
    tracer.setInputCloud(moved);
    const auto line = tracer.traceLine(moved_seed, 1);
    SCOPED_TRACE(variant);
    EXPECT_TRUE(line.closed);
    EXPECT_NEAR(line.length(), base.length(), 1e-3 * base.length());
    EXPECT_NEAR(static_cast<double>(line.samples.size()),
                static_cast<double>(base.samples.size()),
                0.05 * base.samples.size());
  }
}

// Every option rule is enforced with the option's name; no input, an empty
// cloud and a model of another cloud are refused.
TEST(CurvatureLineTracer, RejectsBadOptionsAndInput)
{
  using Options = locus::CurvatureLineTracerOptions;
#define LOCUS_BAD(field, ...) LOCUS_BAD_OPTION(Options, field, __VA_ARGS__)
  const auto table = joinBad<Options>({LOCUS_BAD(step_fraction, 0.0, 5.0, kNaN),
                                       LOCUS_BAD(step_tolerance, 0.0, kNaN),
                                       LOCUS_BAD(step_retries, -1),
                                       LOCUS_BAD(min_step_fraction, -0.1, 1.0),
                                       LOCUS_BAD(lop_iterations, -1),
                                       LOCUS_BAD(kernel_width, 0.0, kInf),
                                       LOCUS_BAD(line_tolerance, 0.0, kNaN),
                                       LOCUS_BAD(min_separation, 0.0),
                                       LOCUS_BAD(max_separation, 1.0, kInf),
                                       LOCUS_BAD(spacing, -1.0),
                                       LOCUS_BAD(stop_fraction, 0.0, 1.5),
                                       LOCUS_BAD(max_turn, 0.0, 91.0),
                                       LOCUS_BAD(crease_angle, 0.0, 91.0),
                                       LOCUS_BAD(max_gap, 0.0),
                                       LOCUS_BAD(max_length, 0.0),
                                       LOCUS_BAD(max_steps, 0),
                                       LOCUS_BAD(seed_fraction, 0.0, 1.5),
                                       LOCUS_BAD(max_lines, 0),
                                       LOCUS_BAD(seed_region_radius, -1.0),
                                       LOCUS_BAD(singularity_radius, -1.0, kNaN),
                                       LOCUS_BAD(singular_region_reach, -1.0),
                                       LOCUS_BAD(spacing_turn, -0.1),
                                       LOCUS_BAD(min_spacing, 0.0),
                                       LOCUS_BAD(direction_options.smoothing, 1.0),
                                       LOCUS_BAD(cell_options.neighbours, 2)});
#undef LOCUS_BAD
  const auto cloud = toPcl(makeSynth("sphere", 500, 0.0, true));
  expectRejectsEachBadOption<Tracer>(
      table,
      1,
      [&](Tracer& t) { t.setInputCloud(cloud); },
      [](Tracer& t, const std::string& name) {
        EXPECT_FALSE(t.prepare()) << name;
        expectRefused(t.getReport(), name);
        EXPECT_TRUE(t.traceLine(0, 0).samples.empty()) << name;
      });
  Tracer t(1);
  expectDefaultsValidate(t, [&](Tracer& s) { s.setInputCloud(cloud); });
  Tracer none(1);
  EXPECT_FALSE(none.prepare());
  none.setInputCloud(std::make_shared<Cloud>());
  EXPECT_FALSE(none.prepare());
  const auto other = toPcl(makeSynth("sphere", 500, 0.0, true, 0.0, 99));
  Tracer wrong(1);
  wrong.setInputCloud(cloud);
  EXPECT_FALSE(wrong.setCurvatureModel(modelOf(other)));
}

// ---- The network -----------------------------------------------------------------

namespace {

/// Per sample of a line of `family`: the distance to the nearest other line of
/// that family (infinite when none within `cap`), from the registry.
std::vector<double>
neighbourGaps(const locus::CurvatureLines& net,
              int family,
              double cap,
              std::size_t skip_ends)
{
  std::vector<double> gaps;
  std::vector<locus::SegmentHit> hits;
  for (const auto& line : net.lines) {
    if (line.family != family || line.samples.size() <= 2 * skip_ends)
      continue;
    for (std::size_t k = skip_ends; k + skip_ends < line.samples.size(); ++k) {
      const auto& s = line.samples[k];
      net.cells->findNear(family, s.position, cap, s.site, hits);
      double best = std::numeric_limits<double>::infinity();
      for (const auto& hit : hits)
        if (net.cells->segment(family, hit.segment).line != line.id)
          best = std::min(best, hit.distance);
      gaps.push_back(best);
    }
  }
  return gaps;
}

double
quantile(std::vector<double> v, double q)
{
  if (v.empty())
    return std::numeric_limits<double>::quiet_NaN();
  const auto k = static_cast<std::size_t>(q * (v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

/// The fraction of the cloud's points within `d` of a line of `family`.
double
coveredWithin(const locus::CurvatureLines& net,
              const Cloud& cloud,
              int family,
              double d)
{
  std::size_t covered = 0, total = 0;
  std::vector<locus::SegmentHit> hits;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!net.cells->valid(i))
      continue;
    ++total;
    net.cells->findNear(
        family, cloud[i].getVector3fMap(), d, static_cast<std::uint32_t>(i), hits);
    covered += !hits.empty();
  }
  return total ? static_cast<double>(covered) / total : 0.0;
}

} // namespace

// Torus at a constant spacing S = 10 h: evenly spaced meridians and parallels
// (Jobard and Lefer), every one closed; neighbours at least 0.4 S apart;
// every point within 1.1 S of a line of each family; the median gap between
// neighbouring parallels within [0.8, 1.5] S.
TEST(CurvatureLineTracer, TorusNetworkAtConstantSpacing)
{
  auto t = tracerOf("torus", 20000);
  const double h = t.synth.spacing, S = 10.0 * h;
  t.tracer->setSpacing(10.0);
  locus::CurvatureLines net;
  ASSERT_TRUE(t.tracer->traceNetwork(net));
  const auto& report = t.tracer->getReport();
  std::printf("lines %zu (%zu / %zu), closed %zu, coverage %.3f %.3f, seeds %zu of "
              "%zu, %.2f s\n",
              report.lines,
              report.lines_per_family[0],
              report.lines_per_family[1],
              report.closed_lines,
              report.coverage[0],
              report.coverage[1],
              report.seeds_used,
              report.seeds_tried,
              report.trace_seconds);
  ASSERT_TRUE(net.cells);
  std::size_t open = 0;
  for (const auto& line : net.lines)
    if (!line.closed) {
      ++open;
      std::printf("open: family %d, %zu samples, %s / %s\n",
                  line.family,
                  line.samples.size(),
                  locus::toString(line.stop_start),
                  locus::toString(line.stop_end));
    }
  EXPECT_EQ(open, 0u);
  for (int family = 0; family < 2; ++family) {
    const auto gaps = neighbourGaps(net, family, 3.0 * S, 0);
    const double q0 = quantile(gaps, 0.0), q50 = quantile(gaps, 0.5);
    std::printf("family %d: gaps min %.2f S median %.2f S, covered at 1.1 S %.4f\n",
                family,
                q0 / S,
                q50 / S,
                coveredWithin(net, *t.cloud, family, 1.1 * S));
    EXPECT_GE(q0, 0.4 * S - 0.5 * h);
    EXPECT_GE(coveredWithin(net, *t.cloud, family, 1.1 * S), 0.999);
    if (family == 1) {
      EXPECT_GE(q50, 0.8 * S);
      EXPECT_LE(q50, 1.5 * S);
    }
    EXPECT_GT(report.coverage[family], 0.95);
  }
}

// The network is the same for 1 and 2 threads; a network at twice the
// spacing fails the parallel-spacing criterion above (so it discriminates).
TEST(CurvatureLineTracer, NetworkDeterministicAndSpacingDiscriminates)
{
  auto t = tracerOf("torus", 8000);
  const double h = t.synth.spacing;
  locus::CurvatureLines a, b, wide;
  t.tracer->setSpacing(10.0);
  ASSERT_TRUE(t.tracer->traceNetwork(a));
  Tracer one(1);
  one.setInputCloud(t.cloud);
  one.setSpacing(10.0);
  ASSERT_TRUE(one.traceNetwork(b));
  ASSERT_EQ(a.lines.size(), b.lines.size());
  for (std::size_t k = 0; k < a.lines.size(); ++k) {
    ASSERT_EQ(a.lines[k].samples.size(), b.lines[k].samples.size());
    for (std::size_t i = 0; i < a.lines[k].samples.size(); ++i)
      ASSERT_EQ(a.lines[k].samples[i].position, b.lines[k].samples[i].position);
  }
  t.tracer->setSpacing(20.0);
  ASSERT_TRUE(t.tracer->traceNetwork(wide));
  const double median = quantile(neighbourGaps(wide, 1, 60.0 * h, 0), 0.5);
  EXPECT_GT(median, 1.5 * 10.0 * h); // measured against S = 10 h
}

/// Every line, the registry and the seed counts of two networks, field by
/// field.
void
expectSameNetwork(const locus::CurvatureLines& a,
                  const locus::CurvatureLineTracerReport& ra,
                  const locus::CurvatureLines& b,
                  const locus::CurvatureLineTracerReport& rb)
{
  EXPECT_EQ(ra.seeds_tried, rb.seeds_tried);
  EXPECT_EQ(ra.seeds_used, rb.seeds_used);
  EXPECT_EQ(ra.coverage[0], rb.coverage[0]);
  EXPECT_EQ(ra.coverage[1], rb.coverage[1]);
  ASSERT_EQ(a.lines.size(), b.lines.size());
  for (std::size_t k = 0; k < a.lines.size(); ++k) {
    const locus::CurvatureLine &la = a.lines[k], &lb = b.lines[k];
    ASSERT_EQ(la.id, lb.id);
    ASSERT_EQ(la.family, lb.family);
    ASSERT_EQ(la.seed, lb.seed);
    ASSERT_EQ(la.closed, lb.closed);
    ASSERT_EQ(la.stop_start, lb.stop_start);
    ASSERT_EQ(la.stop_end, lb.stop_end);
    ASSERT_EQ(la.samples.size(), lb.samples.size());
    for (std::size_t i = 0; i < la.samples.size(); ++i) {
      ASSERT_EQ(la.samples[i].position, lb.samples[i].position);
      ASSERT_EQ(la.samples[i].direction, lb.samples[i].direction);
    }
  }
  ASSERT_TRUE(a.cells && b.cells);
  for (int family = 0; family < 2; ++family) {
    ASSERT_EQ(a.cells->segmentCount(family), b.cells->segmentCount(family));
    for (std::uint32_t s = 0; s < a.cells->segmentCount(family); ++s) {
      const locus::FlowSegment& sa = a.cells->segment(family, s);
      const locus::FlowSegment& sb = b.cells->segment(family, s);
      ASSERT_EQ(sa.line, sb.line);
      ASSERT_EQ(sa.cell, sb.cell);
      ASSERT_EQ(sa.next, sb.next);
      ASSERT_EQ(sa.a, sb.a);
      ASSERT_EQ(sa.b, sb.b);
    }
  }
}

// With 2 threads the network traces its two families at once (one thread
// each). Lines, ids, stops, seeds, the registry and the seed counts are those
// of one thread, at every line cap: where the cap stops family 1 (traced again
// after family 0), ends family 0 exactly, or leaves family 1 nothing.
// Inside a parallel region (a team of one) the same. Cancelling stops both
// families; the progress callback runs on the calling thread only.
TEST(CurvatureLineTracer, FamiliesAtOnceAreTheSerialNetwork)
{
  auto t = tracerOf("torus", 8000);
  Tracer one(1), two(2);
  for (Tracer* tracer : {&one, &two}) {
    tracer->setInputCloud(t.cloud);
    tracer->setSpacing(10.0);
    ASSERT_TRUE(tracer->prepare());
  }
  locus::CurvatureLines full;
  ASSERT_TRUE(one.traceNetwork(full));
  const int n0 = static_cast<int>(one.getReport().lines_per_family[0]);
  const int n = static_cast<int>(full.lines.size());
  std::printf("lines %d (%d / %d)\n", n, n0, n - n0);
  ASSERT_GT(n0, 2);
  ASSERT_GT(n - n0, 2);
  for (const int cap : {200000, n + 1, n, n - 1, n0 + 1, n0, n0 - 1, 1}) {
    SCOPED_TRACE("max_lines " + std::to_string(cap));
    locus::CurvatureLines a, b;
    one.setMaxLines(cap);
    two.setMaxLines(cap);
    ASSERT_TRUE(one.traceNetwork(a));
    ASSERT_TRUE(two.traceNetwork(b));
    EXPECT_EQ(a.lines.size(), static_cast<std::size_t>(std::min(cap, n)));
    expectSameNetwork(a, one.getReport(), b, two.getReport());
  }
  // Called from inside a parallel region, the tracer's team has one thread:
  // that thread traces both families, with the same network.
  two.setMaxLines(200000);
  one.setMaxLines(200000);
  {
    locus::CurvatureLines a, b;
    ASSERT_TRUE(one.traceNetwork(a));
    bool ok = false;
#pragma omp parallel num_threads(2)
    if (omp_get_thread_num() == 0)
      ok = two.traceNetwork(b);
    ASSERT_TRUE(ok);
    expectSameNetwork(a, one.getReport(), b, two.getReport());
  }
  const auto caller = std::this_thread::get_id();
  int calls = 0;
  bool foreign = false;
  two.setProgressCallback([&](double) {
    foreign = foreign || std::this_thread::get_id() != caller;
    return ++calls < 2;
  });
  locus::CurvatureLines cancelled;
  EXPECT_FALSE(two.traceNetwork(cancelled));
  EXPECT_TRUE(two.getReport().cancelled);
  EXPECT_EQ(calls, 2);
  EXPECT_FALSE(foreign);
}

// Adaptive density (the paper's rule): the gap between neighbouring lines over
// the local d(kappa_across) has a median within [0.7, 1.5]; a lower tolerance
// gives more line length.
TEST(CurvatureLineTracer, AdaptiveDensityFollowsTheTolerance)
{
  auto t = tracerOf("torus", 20000);
  const double h = t.synth.spacing;
  double previous = 0.0;
  for (const double eps : {4e-4, 1e-4, 2.5e-5}) {
    t.tracer->setLineTolerance(eps);
    locus::CurvatureLines net;
    ASSERT_TRUE(t.tracer->traceNetwork(net));
    const auto& report = t.tracer->getReport();
    // Per sample: its gap to the nearest other line of its family over the
    // separation at that sample.
    std::vector<double> ratios;
    std::vector<locus::SegmentHit> hits;
    const double diag = 4.04;
    for (const auto& line : net.lines)
      for (const auto& s : line.samples) {
        const double k = std::abs(s.k_across), e = eps * diag;
        double d = e >= 2.0 / k ? 2.0 * h : 2.0 * std::sqrt(e * (2.0 / k - e));
        d = std::clamp(d, 2.0 * h, 10.0 * h);
        net.cells->findNear(line.family, s.position, 4.0 * d, s.site, hits);
        double best = std::numeric_limits<double>::infinity();
        for (const auto& hit : hits)
          if (net.cells->segment(line.family, hit.segment).line != line.id)
            best = std::min(best, hit.distance);
        if (std::isfinite(best))
          ratios.push_back(best / d);
      }
    const double median = quantile(ratios, 0.5);
    std::printf(
        "eps %.1e: %zu lines, length %.1f, coverage %.3f %.3f, gap / d median %.2f\n",
        eps,
        report.lines,
        report.total_length,
        report.coverage[0],
        report.coverage[1],
        median);
    EXPECT_GE(median, 0.7);
    EXPECT_LE(median, 1.5);
    EXPECT_GT(report.total_length, previous);
    previous = report.total_length;
  }
}

// Ellipsoid: no line sample within 2 h of an analytic umbilic; the dense
// paraboloid sheet is covered by both families.
TEST(CurvatureLineTracer, NetworkAvoidsUmbilicsAndCoversASheet)
{
  {
    auto t = tracerOf("ellipsoid", 20000);
    const double h = t.synth.spacing;
    locus::CurvatureLines net;
    ASSERT_TRUE(t.tracer->traceNetwork(net));
    const double a = 1.0, b = 0.8, c = 0.6;
    const double x0 = a * std::sqrt((a * a - b * b) / (a * a - c * c));
    const double z0 = c * std::sqrt((b * b - c * c) / (a * a - c * c));
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& line : net.lines)
      for (const auto& s : line.samples)
        for (const double sx : {-1.0, 1.0})
          for (const double sz : {-1.0, 1.0})
            nearest = std::min(
                nearest,
                (s.position.cast<double>() - Eigen::Vector3d(sx * x0, 0.0, sz * z0))
                    .norm());
    std::printf("ellipsoid: %zu lines, nearest sample to an umbilic %.2f h, coverage "
                "%.3f %.3f\n",
                net.lines.size(),
                nearest / h,
                net.coverage[0],
                net.coverage[1]);
    EXPECT_GT(nearest, 2.0 * h);
    // The field was smoothed (the tracer's default): lines crossed regions,
    // stopping at the smoothed field's four +1/2 singularities.
    EXPECT_TRUE(t.tracer->getReport().regions_crossed);
    EXPECT_EQ(t.tracer->getReport().singularities, 4u);
    auto o = t.tracer->getOptions();
    o.cross_smoothed_regions = false;
    t.tracer->setOptions(o);
    locus::CurvatureLines plain;
    ASSERT_TRUE(t.tracer->traceNetwork(plain));
    EXPECT_FALSE(t.tracer->getReport().regions_crossed);
    EXPECT_EQ(t.tracer->getReport().singularities, 0u);
  }
  {
    auto t = patchOf("paraboloid", 1.0, 0.2, 0.0025);
    locus::CurvatureLines net;
    ASSERT_TRUE(t.tracer->traceNetwork(net));
    std::printf("paraboloid: %zu lines, coverage %.3f %.3f\n",
                net.lines.size(),
                net.coverage[0],
                net.coverage[1]);
    EXPECT_GT(net.coverage[0], 0.9);
    EXPECT_GT(net.coverage[1], 0.9);
  }
}

// The network on degenerate input: a planar patch (one flat region: straight
// lines), a tiny cloud, a sphere (every point umbilic, one region): defined
// outcomes, bounded work, no failure.
TEST(CurvatureLineTracer, NetworkOnDegenerateInput)
{
  {
    auto t = tracerOf("plane", 3000);
    locus::CurvatureLines net;
    ASSERT_TRUE(t.tracer->traceNetwork(net));
    EXPECT_GT(net.lines.size(), 5u);
    EXPECT_GT(net.coverage[0], 0.8);
    for (const auto& line : net.lines)
      for (const auto& s : line.samples)
        EXPECT_LT(std::abs(s.position.z()), 1e-4f);
  }
  {
    auto t = tracerOf("sphere", 12);
    locus::CurvatureLines net;
    t.tracer->traceNetwork(net); // success or a clear failure, bounded
    EXPECT_LT(net.lines.size(), 50u);
  }
  {
    auto t = tracerOf("sphere", 5000);
    locus::CurvatureLines net;
    ASSERT_TRUE(t.tracer->traceNetwork(net));
    EXPECT_GT(net.lines.size(), 5u);
    EXPECT_GT(net.coverage[0], 0.8);
  }
}
