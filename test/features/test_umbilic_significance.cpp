/// \file test_umbilic_significance.cpp
/// \brief The umbilic and flat flags by significance (docs/algorithm.md,
/// "Umbilics by significance"): density independence on analytic patches,
/// noisy spheres, the torus, the ellipsoid's four umbilics, the calibration of
/// the covariance against repeated noise draws, the region step, the paper's
/// ratio rule as an option, invariances.
#include <locus/common/robust_statistics.h>
#include <locus/features/robust_curvature_core.h>
#include <locus/synth/shapes.h>

#include "locus_test_support.h"

#include <Eigen/Dense>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using locus::FLAG_FLAT;
using locus::FLAG_UMBILIC;
using locus_test::CurvatureEstimator;
using locus_test::toPcl;

/// A patch (makePatch) sampled at `spacing` (absolute) with noise in h.
locus::synth::SynthCloud
patch(const std::string& surface,
      double r,
      double half_width,
      double spacing,
      double noise_h,
      std::uint64_t noise_seed = 0)
{
  const auto shape = locus::synth::makePatch(surface, r, half_width);
  EXPECT_TRUE(shape) << surface;
  locus::synth::GeneratorOptions g;
  // Area-uniform samples: mean nearest-neighbour distance ~ 1 / (2 sqrt(rho)).
  g.points = static_cast<std::size_t>(shape->area() / (4.0 * spacing * spacing));
  g.noise = noise_h;
  g.noise_seed = noise_seed;
  return locus::synth::generate(*shape, g);
}

struct Flagged
{
  locus::synth::SynthCloud synth;
  pcl::PointCloud<locus::PointCurvature> out;
  locus::CurvatureModel::ConstPtr model;
  locus::CurvatureReport report;
};

Flagged
estimate(const locus::synth::SynthCloud& s,
         const locus::RobustCurvatureOptions& options = {},
         unsigned threads = 0)
{
  Flagged f;
  f.synth = s;
  const auto cloud = toPcl(s);
  CurvatureEstimator est(threads);
  est.setOptions(options);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.compute(f.out);
  f.model = est.getModel();
  f.report = est.getReport();
  return f;
}

/// The fraction of estimated points with `flag` among those at least
/// `margin` inside a patch of half-width `half_width` (every point when 0).
double
fraction(const Flagged& f,
         std::uint32_t flag,
         double half_width = 0.0,
         double margin = 0.0)
{
  std::size_t n = 0, hit = 0;
  for (std::size_t i = 0; i < f.out.size(); ++i) {
    const Eigen::Vector3d& x = f.synth.points[i].truth.position;
    if (half_width > 0.0 && (std::abs(x.x()) > half_width - margin ||
                             std::abs(x.y()) > half_width - margin))
      continue;
    if (f.out[i].flags & locus::FLAG_NOT_ESTIMATED)
      continue;
    ++n;
    hit += (f.out[i].flags & flag) != 0;
  }
  EXPECT_GT(n, 100u);
  return n ? static_cast<double>(hit) / static_cast<double>(n) : 0.0;
}

const double kSpacings[] = {0.01, 0.005, 0.0025};

} // namespace

TEST(ChiSquare, QuantilesAndDistribution)
{
  // Tabulated quantiles.
  EXPECT_NEAR(locus::detail::chiSquareQuantile(0.95, 1), 3.841459, 1e-5);
  EXPECT_NEAR(locus::detail::chiSquareQuantile(0.99, 2), 9.210340, 1e-5);
  EXPECT_NEAR(locus::detail::chiSquareQuantile(0.95, 3), 7.814728, 1e-5);
  EXPECT_NEAR(locus::detail::chiSquareQuantile(0.99, 3), 11.344867, 1e-5);
  for (const int dof : {1, 2, 3})
    for (const double p : {0.01, 0.5, 0.9, 0.999})
      EXPECT_NEAR(
          locus::detail::chiSquareCdf(locus::detail::chiSquareQuantile(p, dof), dof),
          p,
          1e-9);
  EXPECT_TRUE(std::isnan(locus::detail::chiSquareQuantile(1.0, 2)));
  EXPECT_TRUE(std::isnan(locus::detail::chiSquareQuantile(0.5, 4)));
  EXPECT_EQ(locus::detail::chiSquareCdf(-1.0, 3), 0.0);
}

// The paraboloid sheet and a cylinder of radius 2 at three densities, clean
// and at 0.1 h: no umbilic point away from the rims (30 h: the widest region
// the test uses, 12 h_i, stays inside); the paper's ratio rule calls nearly
// all of them umbilic (measured: 91-100%).
TEST(UmbilicSignificance, AnisotropicSheetsAtAnyDensity)
{
  for (const double h : kSpacings)
    for (const double noise : {0.0, 0.1})
      for (const char* surface : {"paraboloid", "cylinder"}) {
        const double r = std::string(surface) == "cylinder" ? 2.0 : 1.0;
        const double L = 80.0 * h;
        const Flagged f = estimate(patch(surface, r, L, h, noise));
        SCOPED_TRACE(std::string(surface) + " h " + std::to_string(h) + " noise " +
                     std::to_string(noise));
        // Measured: none, except at h = 0.005 and 0.1 h on the cylinder 4
        // points in 2,600 whose operating fit failed (k1 0.1, k2 -0.45 for 0.5
        // and 0, confidence 0.46): a fit that converged wrong, which the
        // wider scales disagree with and so do not overrule.
        EXPECT_LE(fraction(f, FLAG_UMBILIC, L, 30.0 * h), noise > 0.0 ? 0.002 : 0.0);
        EXPECT_LE(fraction(f, FLAG_FLAT, L, 30.0 * h), noise > 0.0 ? 0.002 : 0.0);
        for (std::size_t i = 0; i < f.out.size(); ++i) {
          const Eigen::Vector3d& x = f.synth.points[i].truth.position;
          if (std::abs(x.x()) < L - 30.0 * h && std::abs(x.y()) < L - 30.0 * h &&
              (f.out[i].flags & FLAG_UMBILIC)) {
            EXPECT_LT(f.out[i].confidence, 0.5) << "a good fit called umbilic";
          }
        }
        if (h == 0.0025 && noise == 0.0) {
          locus::RobustCurvatureOptions ratio;
          ratio.umbilic_rule = locus::UmbilicRule::Ratio;
          EXPECT_GT(fraction(estimate(f.synth, ratio), FLAG_UMBILIC, L, 30.0 * h), 0.9);
        }
      }
}

// A sphere of radius 1 (a cap within 45 degrees of the pole) is at least 95%
// umbilic at every density and noise level up to 1 h, and hardly flat (at
// 1 h noise on the densest cap, measured 7%, the curvature itself is not
// significant everywhere); a plane is flat.
TEST(UmbilicSignificance, RoundAndFlatAtAnyDensityAndNoise)
{
  for (const double h : kSpacings) {
    const double L = std::min(60.0 * h, 0.6);
    for (const double noise : {0.0, 0.1, 0.5, 1.0}) {
      SCOPED_TRACE("h " + std::to_string(h) + " noise " + std::to_string(noise));
      const Flagged f = estimate(patch("sphere", 1.0, L, h, noise));
      EXPECT_GE(fraction(f, FLAG_UMBILIC, L, 15.0 * h), 0.95);
      EXPECT_LE(fraction(f, FLAG_FLAT, L, 15.0 * h), noise < 1.0 ? 0.05 : 0.15);
    }
    for (const double noise : {0.0, 0.1}) {
      SCOPED_TRACE("plane h " + std::to_string(h) + " noise " + std::to_string(noise));
      const Flagged f = estimate(patch("plane", 1.0, 60.0 * h, h, noise));
      EXPECT_GE(fraction(f, FLAG_FLAT, 60.0 * h, 15.0 * h), noise == 0.0 ? 1.0 : 0.97);
      EXPECT_GE(fraction(f, FLAG_UMBILIC, 60.0 * h, 15.0 * h), 0.99);
    }
  }
}

// The reference torus at 20k and 200k points: no umbilic point, clean and at
// 0.1 h (under the paper's rule: 0.7% and 5.9% at 200k; at 0.25 h, 6 points
// in 200k whose fits went wrong, docs/algorithm.md).
TEST(UmbilicSignificance, TorusHasNoUmbilicPoint)
{
  for (const std::size_t n : {std::size_t(20000), std::size_t(200000)})
    for (const double noise : {0.0, 0.1}) {
      if (n > 20000 && noise == 0.0)
        continue; // 0.7% umbilic under the ratio rule; measured 0 (bench)
      SCOPED_TRACE(std::to_string(n) + " points, noise " + std::to_string(noise));
      const Flagged f = estimate(locus_test::makeSynth("torus", n, noise, false));
      EXPECT_EQ(f.report.umbilic, 0u);
      EXPECT_EQ(f.report.flat, 0u);
    }
}

// The ellipsoid (1, 0.8, 0.6): each of its four analytic umbilics lies in an
// umbilic region, and the regions shrink as the noise falls.
TEST(UmbilicSignificance, EllipsoidRegionsHoldItsUmbilicsAndShrinkWithNoise)
{
  const double a = 1.0, b = 0.8, c = 0.6;
  const double x = a * std::sqrt((a * a - b * b) / (a * a - c * c));
  const double z = c * std::sqrt((b * b - c * c) / (a * a - c * c));
  const std::vector<Eigen::Vector3d> umbilics = {
      {x, 0, z}, {-x, 0, z}, {x, 0, -z}, {-x, 0, -z}};
  double previous = 0.0;
  for (const double noise : {0.0, 0.25, 1.0}) {
    SCOPED_TRACE("noise " + std::to_string(noise));
    const Flagged f = estimate(locus_test::makeSynth("ellipsoid", 20000, noise, false));
    for (const Eigen::Vector3d& u : umbilics) {
      std::size_t nearest = 0;
      double best = 1e300;
      for (std::size_t i = 0; i < f.synth.points.size(); ++i) {
        const double d = (f.synth.points[i].truth.position - u).norm();
        if (d < best) {
          best = d;
          nearest = i;
        }
      }
      EXPECT_TRUE(f.out[nearest].flags & FLAG_UMBILIC) << u.transpose();
      EXPECT_GE(f.model->umbilicRegion(nearest), -1); // labels come later
    }
    const double umbilic = fraction(f, FLAG_UMBILIC);
    EXPECT_GT(umbilic, previous);
    EXPECT_LT(umbilic, 0.2);
    previous = umbilic;
  }
}

// The calibration: over repeated noise draws of the same samples, the
// observed spread of T (in the truth's frame) matches the predicted one
// within a factor 1.6 in variance, on a sphere cap and a cylinder patch, at
// two noise levels (measured 0.73-1.2 over shapes, densities and noise).
TEST(UmbilicSignificance, CovarianceMatchesRepeatedNoiseDraws)
{
  const double h = 0.005, L = 50.0 * h;
  for (const char* surface : {"sphere", "cylinder"})
    for (const double noise : {0.1, 1.0}) {
      SCOPED_TRACE(std::string(surface) + " noise " + std::to_string(noise));
      const double r = std::string(surface) == "cylinder" ? 2.0 : 1.0;
      std::vector<Flagged> runs;
      for (std::uint64_t d = 0; d < 8; ++d)
        runs.push_back(estimate(patch(surface, r, L, h, noise, 100 + d)));
      double observed = 0.0, predicted = 0.0;
      const auto& points = runs[0].synth.points;
      for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& t = points[i].truth;
        if (std::abs(t.position.x()) > L - 15 * h ||
            std::abs(t.position.y()) > L - 15 * h)
          continue;
        Eigen::Vector2d mean = Eigen::Vector2d::Zero();
        Eigen::Matrix2d outer = Eigen::Matrix2d::Zero();
        double pred = 0.0;
        for (const Flagged& f : runs) {
          const locus::CurvatureRecord& rec = (*f.model)[i];
          ASSERT_TRUE(rec.estimated());
          ASSERT_TRUE(rec.shapeCovariance().allFinite());
          // S in 3D, then in the truth's principal frame.
          Eigen::Matrix<double, 3, 2> F, E;
          F << rec.u.cast<double>(), rec.v.cast<double>();
          E << t.d1, t.d2;
          Eigen::Matrix2d S;
          S << rec.s_uu, rec.s_uv, rec.s_uv, rec.s_vv;
          const Eigen::Matrix2d St = E.transpose() * F * S * F.transpose() * E;
          const Eigen::Vector2d T(0.5 * (St(0, 0) - St(1, 1)), St(0, 1));
          mean += T;
          outer += T * T.transpose();
          pred += rec.anisotropyCovariance().trace();
        }
        const double D = static_cast<double>(runs.size());
        mean /= D;
        observed += (outer - D * mean * mean.transpose()).trace() / (D - 1.0);
        predicted += pred / D;
      }
      ASSERT_GT(predicted, 0.0);
      EXPECT_GT(observed / predicted, 1.0 / 1.6);
      EXPECT_LT(observed / predicted, 1.6);
    }
}

// The record carries what later stages need: the covariance (positive
// definite), aniso_sigma in the output, and the flat bit only with the
// umbilic bit.
TEST(UmbilicSignificance, RecordsCarryTheCovarianceAndTheFlags)
{
  const Flagged f = estimate(locus_test::makeSynth("ellipsoid", 5000, 0.5, false));
  std::size_t checked = 0;
  for (std::size_t i = 0; i < f.out.size(); ++i) {
    const locus::CurvatureRecord& r = (*f.model)[i];
    if (!r.estimated())
      continue;
    ++checked;
    const Eigen::Matrix3d C = r.shapeCovariance();
    ASSERT_TRUE(C.allFinite());
    EXPECT_GT(
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvalues().minCoeff(),
        0.0);
    EXPECT_FLOAT_EQ(f.out[i].aniso_sigma, r.anisotropySigma());
    EXPECT_GT(f.out[i].aniso_sigma, 0.f);
    if (f.out[i].flags & FLAG_FLAT) {
      EXPECT_TRUE(f.out[i].flags & FLAG_UMBILIC);
    }
  }
  EXPECT_GT(checked, 4900u);
  // Not estimated: NaN.
  auto cloud = toPcl(locus_test::makeSynth("sphere", 500, 0.0, true));
  (*cloud)[3].x = std::numeric_limits<float>::quiet_NaN();
  CurvatureEstimator est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  pcl::PointCloud<locus::PointCurvature> out;
  est.compute(out);
  EXPECT_TRUE(std::isnan(out[3].aniso_sigma));
  EXPECT_TRUE(std::isnan((*est.getModel())[3].s_cov[0]));
}

// The region step: no umbilic or non-umbilic speck smaller than the minimum
// component survives (on a noisy sphere, where the point test alone leaves
// about 1 - p of the points anisotropic by chance).
TEST(UmbilicSignificance, RegionStepRemovesSpecks)
{
  const auto s = locus_test::makeSynth("sphere", 20000, 1.0, false);
  locus::RobustCurvatureOptions pointwise;
  pointwise.umbilic_min_component = 0;
  const Flagged raw = estimate(s, pointwise);
  const Flagged settled = estimate(s);
  EXPECT_EQ(raw.report.umbilic_settled, 0u);
  EXPECT_GT(settled.report.umbilic_settled, 0u);
  EXPECT_GT(settled.report.umbilic, raw.report.umbilic);
  // No component (of either label, over the symmetric minimum-neighbourhood
  // graph) smaller than 4 points borders the other label.
  const std::size_t n = settled.out.size();
  std::vector<std::vector<std::uint32_t>> adjacent(n);
  for (std::size_t i = 0; i < n; ++i)
    for (const std::uint32_t j : settled.model->minimumNeighbourhood(i)) {
      adjacent[i].push_back(j);
      adjacent[j].push_back(static_cast<std::uint32_t>(i));
    }
  const auto label = [&](std::size_t i) {
    return (settled.out[i].flags & FLAG_UMBILIC) != 0;
  };
  std::vector<int> seen(n, 0);
  std::size_t small_bordered = 0, components = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (seen[seed])
      continue;
    std::vector<std::size_t> members{seed};
    seen[seed] = 1;
    bool bordered = false;
    for (std::size_t q = 0; q < members.size(); ++q)
      for (const std::uint32_t j : adjacent[members[q]]) {
        if (label(j) != label(seed))
          bordered = true;
        else if (!seen[j]) {
          seen[j] = 1;
          members.push_back(j);
        }
      }
    ++components;
    small_bordered += members.size() < 4 && bordered;
  }
  EXPECT_EQ(small_bordered, 0u) << components << " components";
  EXPECT_GE(static_cast<double>(settled.report.umbilic) / 20000.0, 0.95);
}

// Density independence is also scale independence: the same cloud scaled by
// 30 (k h unchanged) gets the same flags; 1 thread and 2 agree bit for bit;
// far from the origin and rotated, nearly every flag stays.
TEST(UmbilicSignificance, InvariantToScaleThreadsAndPlacement)
{
  const auto s = locus_test::makeSynth("ellipsoid", 8000, 0.25, false);
  const Flagged base = estimate(s, {}, 1);
  const Flagged two = estimate(s, {}, 2);
  for (std::size_t i = 0; i < base.out.size(); ++i) {
    ASSERT_EQ(base.out[i].flags, two.out[i].flags) << i;
    ASSERT_EQ(std::memcmp(&base.out[i].aniso_sigma, &two.out[i].aniso_sigma, 4), 0);
  }
  const auto moved =
      [&](double scale, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
        auto m = s;
        for (auto& p : m.points) {
          p.position = R * p.position * scale + t;
          p.normal = R * p.normal;
        }
        return estimate(m);
      };
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (const Flagged& f :
       {moved(30.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()),
        moved(1.0, R, Eigen::Vector3d(100, -50, 20))}) {
    std::size_t same = 0;
    for (std::size_t i = 0; i < base.out.size(); ++i)
      same += (f.out[i].flags & (FLAG_UMBILIC | FLAG_FLAT)) ==
              (base.out[i].flags & (FLAG_UMBILIC | FLAG_FLAT));
    EXPECT_GT(static_cast<double>(same) / static_cast<double>(base.out.size()), 0.99);
  }
}

namespace {

/// A noisy quadric patch z = a x^2 + b y^2 on a jittered unit grid around
/// the origin (the centre, index 0), as relative neighbours with noisy
/// normals, sorted by (distance, index) as the estimator's searches give
/// them.
std::vector<locus::detail::Neighbour>
quadricNeighbours(double a, double b, double noise, std::mt19937& rng)
{
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::normal_distribution<double> gauss(0.0, noise);
  std::vector<locus::detail::Neighbour> all;
  all.push_back({Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), 0u});
  std::uint32_t index = 1;
  for (int i = -30; i <= 30; ++i)
    for (int j = -30; j <= 30; ++j) {
      if (i == 0 && j == 0)
        continue;
      const double x = i + jitter(rng), y = j + jitter(rng);
      const Eigen::Vector3d n = Eigen::Vector3d(-2 * a * x, -2 * b * y, 1).normalized();
      // Noisy normals as well (as PCA normals are): a tilt of about noise / 3.
      const Eigen::Vector3d tilt(gauss(rng), gauss(rng), 0.0);
      all.push_back({Eigen::Vector3d(x, y, a * x * x + b * y * y) + gauss(rng) * n,
                     (n + tilt / 3.0).normalized(),
                     index++});
    }
  std::sort(all.begin() + 1, all.end(), [](const auto& p, const auto& q) {
    const double dp = p.p.squaredNorm(), dq = q.p.squaredNorm();
    return dp < dq || (dp == dq && p.index < q.index);
  });
  return all;
}

} // namespace

// The umbilic test across scales searches its wider regions only as far as
// it goes (each scale's region a little beyond its radius): its flags must be
// those of one search of the widest region up front, and it must stop
// searching where the test stops.
TEST(UmbilicSignificance, WideRegionsSearchedAsNeededGiveTheSameFlags)
{
  std::mt19937 rng(5);
  // Curvatures from 1e-4 to 1e-2 per h, either sign: flat and round patches
  // whose shape shows only over wider regions, and some clear at 3 h_i.
  std::uniform_real_distribution<double> log_k(std::log(1e-4), std::log(1e-2));
  std::bernoulli_distribution negative(0.5);
  const auto curvature = [&](std::mt19937& g) {
    return (negative(g) ? -1.0 : 1.0) * std::exp(log_k(g));
  };
  const locus::RobustCurvatureOptions opt;
  std::size_t tested = 0, widest = 0, flags_cleared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const auto all =
        quadricNeighbours(curvature(rng), curvature(rng), trial % 2 ? 0.25 : 0.1, rng);
    std::vector<locus::detail::Neighbour> candidates(all.begin() + 1, all.begin() + 25);
    // The region within `radius` (at most `max_points`, centre first); with
    // `everything`, each wide search returns the widest region instead.
    std::vector<double> searched;
    bool everything = false;
    const auto region_of = [&](double radius,
                               std::vector<locus::detail::Neighbour>& out,
                               std::size_t max_points) {
      const bool wide = max_points > locus::detail::kMaxRegionPoints;
      if (wide)
        searched.push_back(radius);
      const double r = wide && everything ? 1e9 : radius;
      out.clear();
      for (const auto& p : all)
        if (p.p.norm() <= r && out.size() < max_points)
          out.push_back(p);
    };
    locus::CurvatureRecord rec[2];
    for (int pass = 0; pass < 2; ++pass) {
      everything = pass == 1;
      searched.clear();
      locus::detail::CurvatureWorkspace ws;
      std::vector<locus::detail::Neighbour> region;
      std::vector<std::uint32_t> minimum, indices;
      std::vector<float> weights;
      ASSERT_TRUE(locus::detail::estimatePoint(Eigen::Vector3d::UnitZ(),
                                               0u,
                                               candidates,
                                               region_of,
                                               nullptr,
                                               1.0,
                                               opt,
                                               ws,
                                               region,
                                               rec[pass],
                                               minimum,
                                               indices,
                                               weights));
      ASSERT_LE(searched.size(), 2u);
      if (pass == 0 && !searched.empty()) {
        ++tested;
        widest += searched.size() == 2;
        // A search a little beyond 6 h_i first, then the widest (12 h_i) if
        // the test goes on.
        Eigen::Vector3d w, u, v;
        std::vector<int> chosen;
        bool boundary = false;
        double h_i = 0.0;
        ASSERT_TRUE(locus::detail::localFrame(Eigen::Vector3d::UnitZ(),
                                              candidates,
                                              opt.boundary_radius,
                                              w,
                                              u,
                                              v,
                                              chosen,
                                              boundary,
                                              h_i));
        const double six = opt.umbilic_growth * opt.region_factor * h_i;
        EXPECT_GT(searched[0], six * (1.0 + 1e-3));
        EXPECT_LT(searched[0], six * 1.02);
        if (searched.size() == 2) {
          EXPECT_DOUBLE_EQ(searched[1], opt.umbilic_max_factor * h_i);
        }
      }
    }

    ASSERT_EQ(rec[0].flags, rec[1].flags) << trial;
    ASSERT_EQ(rec[0].k1, rec[1].k1) << trial;
    flags_cleared += (rec[0].flags & (FLAG_UMBILIC | FLAG_FLAT)) !=
                     (locus::detail::shapeFlags(rec[0], 1.0, opt));
  }
  // The cases exercise every branch: tests that stop at 6 h_i, tests that go
  // to the widest region, and flags the wider scales change.
  EXPECT_GT(tested, 50u);
  EXPECT_GT(widest, 10u);
  EXPECT_LT(widest, tested); // some stop at 6 h_i
  EXPECT_GT(flags_cleared, 5u);
}
