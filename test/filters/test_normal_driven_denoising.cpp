// Tests of NormalDrivenDenoising: the analytic gradient, noise reduction on
// analytic shapes, sharp edges, bounded drift, clean clouds, threads, bad input.
#include "locus_test_support.h"

#include <locus/filters/normal_denoising_energy.h>
#include <locus/filters/normal_driven_denoising.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

using namespace locus_test;

namespace {

using Denoiser = locus::NormalDrivenDenoising<pcl::PointNormal>;

pcl::PointCloud<pcl::PointNormal>
denoise(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
        unsigned int threads = 2,
        Denoiser* used = nullptr)
{
  Denoiser local(threads);
  Denoiser& d = used ? *used : local;
  d.setNumberOfThreads(threads);
  d.setInputCloud(cloud);
  pcl::PointCloud<pcl::PointNormal> out;
  d.filter(out);
  return out;
}

/// The energy tests' setup: a synthetic cloud and its one-thread model.
struct Modelled
{
  locus::synth::SynthCloud synth;
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud;
  locus::CurvatureModel::ConstPtr model;
  std::size_t n{0};
};

Modelled
modelled(const char* shape, std::size_t points, double noise, std::uint64_t seed)
{
  Modelled m;
  m.synth = makeSynth(shape, points, noise, false, 0.0, seed);
  m.cloud = toPcl(m.synth);
  m.model = modelOf(m.cloud, 1);
  m.n = m.cloud->size();
  return m;
}

} // namespace

TEST(NormalDrivenDenoising, GradientMatchesCentralDifferences)
{
  // A small noisy patch of a sphere with random displacements on top, and a
  // large degenerate-area threshold so that many triangles sit on the ramp.
  const Modelled m = modelled("sphere", 400, 0.3, 11);
  const auto& cloud = m.cloud;
  const auto& model = m.model;
  const std::size_t n = m.n;
  std::vector<std::uint8_t> free(n, 1), ok(n, 1);
  free[3] = 0; // one fixed point
  locus::NormalDenoisingOptions opt;
  opt.degenerate_area = 0.6;
  opt.epsilon = 0.05;
  const double h = model->spacing();
  const locus::detail::NormalDenoisingEnergy energy(
      positionsOf(*cloud), free, *model, ok, h, opt, 1);
  ASSERT_GT(energy.numTriangles(), 1000u);
  std::mt19937 mt(42);
  std::normal_distribution<double> g(0.0, 0.1);
  std::vector<double> x(static_cast<std::size_t>(energy.numParameters()));
  for (auto& v : x)
    v = g(mt);
  EXPECT_LT(checkGradient(energy, x, 5).relative(), 1e-5);

  // The same with one variable per point (motion along the corrected normal).
  opt.motion = locus::DenoisingMotion::AlongNormal;
  const locus::detail::NormalDenoisingEnergy along(
      positionsOf(*cloud), free, *model, ok, h, opt, 1);
  std::vector<double> y(static_cast<std::size_t>(along.numParameters()));
  ASSERT_EQ(y.size() * 3, x.size());
  for (auto& v : y)
    v = g(mt);
  EXPECT_LT(checkGradient(along, y, 3).relative(), 1e-5);

  // Bounded motion in the frame of the crease-aware targets, with large
  // enough displacements that the tanh bounds bend.
  opt.motion = locus::DenoisingMotion::Bounded;
  opt.crease_targets = true;
  const locus::detail::NormalDenoisingEnergy bounded(
      positionsOf(*cloud), free, *model, ok, h, opt, 1);
  std::vector<double> z(static_cast<std::size_t>(bounded.numParameters()));
  ASSERT_EQ(z.size(), x.size());
  std::normal_distribution<double> wide(0.0, 0.6);
  for (auto& v : z)
    v = wide(mt);
  EXPECT_LT(checkGradient(bounded, z, 5).relative(), 1e-5);
  // The bounds hold for any variables.
  std::vector<double> huge(z.size(), 1e3);
  std::vector<Eigen::Vector3d> moved;
  bounded.positions(huge.data(), moved);
  const auto start = positionsOf(*cloud);
  // Per point: the tangential bound along two axes and the normal bound along
  // the third; an edge point (two faces) may move across its edge by up to
  // three tangential bounds.
  const double t = opt.tangent_bound;
  const double nb = bounded.normalBound();
  const double across = std::min(nb, 3.0 * t);
  const double limit = h * std::sqrt(t * t + across * across + nb * nb);
  for (std::size_t i = 0; i < moved.size(); ++i)
    EXPECT_LE((moved[i] - start[i]).norm(), limit * (1 + 1e-9)) << i;
}

TEST(NormalDrivenDenoising, NoisySphereAndTorusGetCloser)
{
  for (const std::string shape : {"sphere", "torus"}) {
    const auto s = makeSynth(shape, 5000, 0.5, false);
    const auto cloud = toPcl(s);
    Denoiser d;
    const auto out = denoise(cloud, 2, &d);
    ASSERT_EQ(out.size(), cloud->size());
    const double before = rmsToSurface(s, positionsOf(*cloud));
    const double after = rmsToSurface(s, positionsOf(out));
    std::printf("[ measured ] %s 5k at 0.5 h: RMS to the surface %.5f -> %.5f (%.3f)\n",
                shape.c_str(),
                before,
                after,
                after / before);
    // Measured after / before: sphere 0.236, torus 0.359 (a 76% and a 64% cut);
    // bounds about 20% above (was 0.8 for both).
    EXPECT_LT(after, (shape == "sphere" ? 0.28 : 0.43) * before) << shape;
    EXPECT_LT(d.getReport().final_energy, d.getReport().initial_energy) << shape;
    EXPECT_GT(d.getReport().iterations, 0) << shape;
    EXPECT_FALSE(d.getReport().solver_summary.empty());
  }
}

TEST(NormalDrivenDenoising, CubeFacesFlatten)
{
  const auto s = makeSynth("cube", 6000, 0.5, false);
  const auto cloud = toPcl(s);
  const auto out = denoise(cloud);
  const auto before = positionsOf(*cloud), after = positionsOf(out);
  std::printf("[ measured ] cube 6k at 0.5 h, away from edges: RMS %.5f -> %.5f "
              "(%.3f)\n",
              rmsToSurface(s, before, 0),
              rmsToSurface(s, after, 0),
              rmsToSurface(s, after, 0) / rmsToSurface(s, before, 0));
  // Faces flatten: measured 0.251 of the input RMS (bound was 0.6).
  EXPECT_LT(rmsToSurface(s, after, 0), 0.3 * rmsToSurface(s, before, 0));
  // The paper's reading (free motion, corrected normals, one solve) rounds
  // the edges: fans that straddle an edge pull their far-side neighbours into
  // the centre's plane, and the corrected normals there bisect the faces.
  Denoiser paper(2);
  paper.setCreaseTargets(false);
  paper.setMotion(locus::DenoisingMotion::Free);
  paper.setOuterIterations(1);
  const auto rounded = positionsOf(denoise(cloud, 2, &paper));
  EXPECT_GT(rmsToSurface(s, rounded, 1), rmsToSurface(s, after, 1));
}

// The requirement: points near the cube's edges end closer to the
// true surface than they started (the crease-aware targets and fans).
TEST(NormalDrivenDenoising, CubeEdgesEndCloser)
{
  const auto s = makeSynth("cube", 6000, 0.5, false);
  const auto cloud = toPcl(s);
  Denoiser d(2);
  const auto out = denoise(cloud, 2, &d);
  std::printf("[ measured ] cube 6k at 0.5 h, near edges: RMS %.5f -> %.5f (%.3f)\n",
              rmsToSurface(s, positionsOf(*cloud), 1),
              rmsToSurface(s, positionsOf(out), 1),
              rmsToSurface(s, positionsOf(out), 1) /
                  rmsToSurface(s, positionsOf(*cloud), 1));
  // Measured 0.407 of the input RMS (bound was 0.9, the "closer").
  EXPECT_LT(rmsToSurface(s, positionsOf(out), 1),
            0.49 * rmsToSurface(s, positionsOf(*cloud), 1));
  EXPECT_GT(d.getReport().retargeted, 0u);
}

// At 1 h of noise an edge point's planes need more neighbours: the crease
// fans grow as (s / 0.6 h)^2 (fan_grows). Measured on this 6k cube: near-edge
// RMS 0.428 of the input with it, 0.467 without.
TEST(NormalDrivenDenoising, CreaseFansGrowWithTheNoise)
{
  const auto s = makeSynth("cube", 6000, 1.0, false);
  const auto cloud = toPcl(s);
  const double before = rmsToSurface(s, positionsOf(*cloud), 1);
  Denoiser grows(2);
  const double with = rmsToSurface(s, positionsOf(denoise(cloud, 2, &grows)), 1);
  Denoiser fixed(2);
  locus::NormalDenoisingOptions o = fixed.getOptions();
  o.crease_options.fan_grows = false;
  fixed.setOptions(o);
  const double without = rmsToSurface(s, positionsOf(denoise(cloud, 2, &fixed)), 1);
  std::printf("[ measured ] cube 6k at 1 h, near edges: RMS %.5f -> %.5f growing fans "
              "(%.3f), %.5f fixed (%.3f)\n",
              before,
              with,
              with / before,
              without,
              without / before);
  EXPECT_LT(with, without);
  EXPECT_LT(with, 0.6 * before);
}

TEST(NormalDrivenDenoising, CreaseTargetsPickAFace)
{
  // Near the cube's edges the corrected normals bisect the two faces (the
  // robust fit keeps same-side pairs of both faces); the crease-aware
  // targets are mostly one face's normal, and they leave smooth shapes alone.
  const Modelled m = modelled("cube", 6000, 0.5, 7);
  const auto& s = m.synth;
  const auto& cloud = m.cloud;
  const auto& model = m.model;
  const std::size_t n = m.n;
  std::vector<std::uint8_t> all(n, 1);
  locus::NormalDenoisingOptions opt;
  opt.crease_targets = false;
  const locus::detail::NormalDenoisingEnergy plain(
      positionsOf(*cloud), all, *model, all, model->spacing(), opt, 2);
  opt.crease_targets = true;
  const locus::detail::NormalDenoisingEnergy crease(
      positionsOf(*cloud), all, *model, all, model->spacing(), opt, 2);
  EXPECT_GT(crease.noiseScale(), 0.3 * s.noise_sigma);
  EXPECT_LT(crease.noiseScale(), 2.0 * s.noise_sigma);
  auto faceAligned = [&](const std::vector<Eigen::Vector3d>& t) {
    std::size_t near = 0, aligned = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (s.points[i].truth.near_edge && t[i].allFinite()) {
        ++near;
        aligned += t[i].cwiseAbs().maxCoeff() > std::cos(15.0 * M_PI / 180.0);
      }
    return static_cast<double>(aligned) / static_cast<double>(near);
  };
  const double before = faceAligned(plain.targetNormals());
  const double after = faceAligned(crease.targetNormals());
  EXPECT_LT(before, 0.3);
  EXPECT_GT(after, before + 0.3);

  const auto sphere = makeSynth("sphere", 3000, 0.5, false);
  const auto sc = toPcl(sphere);
  CurvatureEstimator est2(2);
  estimate(sc, est2);
  std::vector<std::uint8_t> all2(sc->size(), 1);
  const locus::detail::NormalDenoisingEnergy smooth(positionsOf(*sc),
                                                    all2,
                                                    *est2.getModel(),
                                                    all2,
                                                    est2.getModel()->spacing(),
                                                    opt,
                                                    2);
  // Where another normal is taken on a smooth shape, it is a near neighbour's.
  double worst = 0.0;
  for (std::size_t i = 0; i < sc->size(); ++i) {
    const Eigen::Vector3d c =
        (*est2.getModel())[i].corrected_normal.cast<double>().normalized();
    const Eigen::Vector3d& t = smooth.targetNormals()[i];
    if (t.allFinite())
      worst = std::max(worst, std::acos(std::clamp(c.dot(t), -1.0, 1.0)));
  }
  EXPECT_LT(worst * 180.0 / M_PI, 30.0);
}

namespace {

struct Drift
{
  double rms_tangential{0.0}; // in h
  double p99_tangential{0.0}; // in h
  double max_tangential{0.0}; // in h
  double max_shrink{0.0};     // bounding box against the clean one, per side, in h
};

Drift
driftOf(const locus::synth::SynthCloud& s,
        const pcl::PointCloud<pcl::PointNormal>& in,
        const pcl::PointCloud<pcl::PointNormal>& out)
{
  const double h = s.spacing;
  Drift d;
  std::vector<double> t;
  Eigen::AlignedBox3d box_in, box_out;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Eigen::Vector3d p0 = in[i].getVector3fMap().cast<double>();
    const Eigen::Vector3d p1 = out[i].getVector3fMap().cast<double>();
    const Eigen::Vector3d n = s.points[i].truth.normal;
    const Eigen::Vector3d m = p1 - p0;
    t.push_back((m - m.dot(n) * n).norm() / h);
    d.rms_tangential += t.back() * t.back();
    box_in.extend(s.points[i].truth.position);
    box_out.extend(p1);
  }
  d.rms_tangential = std::sqrt(d.rms_tangential / static_cast<double>(t.size()));
  std::sort(t.begin(), t.end());
  d.p99_tangential = t[t.size() * 99 / 100];
  d.max_tangential = t.back();
  for (int a = 0; a < 3; ++a)
    d.max_shrink = std::max({d.max_shrink,
                             (box_out.min()[a] - box_in.min()[a]) / h,
                             (box_in.max()[a] - box_out.max()[a]) / h});
  return d;
}

} // namespace

// The crease choice's candidate bound skips only candidates that cannot win:
// over random local sets (a noisy face, part of them on a second face at 20
// to 90 degrees, a few outliers; nearest first, as the filter gathers them)
// and candidate normals (the faces', perturbed ones, random ones, exact
// repeats and the centre's own), the bounded scoring picks the same
// candidate with the same misfit, digit for digit, as scoring every
// candidate in full, with and without the margin.
TEST(NormalDenoisingEnergy, CandidateBoundPicksAsFullScores)
{
  std::mt19937 rng(2026);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const double s = 0.01;
  int others = 0, bounded_out = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const double angle = (20.0 + 70.0 * (0.5 + 0.5 * uni(rng))) * M_PI / 180.0;
    const Eigen::Vector3d n0(0, 0, 1);
    const Eigen::Vector3d n1(std::sin(angle), 0, std::cos(angle));
    const double edge = 0.05 * uni(rng); // the faces meet at x = edge
    const int m = 12 + trial % 60;
    std::vector<Eigen::Vector3d> rel;
    for (int k = 0; k < m; ++k) {
      Eigen::Vector3d p(0.2 * uni(rng), 0.2 * uni(rng), 0.0);
      if (trial % 3 != 0 && p.x() > edge) // on the second face
        p.z() = -(p.x() - edge) * std::tan(angle);
      p.z() += s * gauss(rng);
      if (k % 17 == 5)
        p.z() += 0.1 * uni(rng); // an outlier
      rel.push_back(p);
    }
    std::sort(rel.begin(), rel.end(), [](const auto& a, const auto& b) {
      return a.squaredNorm() < b.squaredNorm();
    });
    std::vector<Eigen::Vector3d> normals{
        (n0 + 0.05 * Eigen::Vector3d(gauss(rng), gauss(rng), 0)).normalized()};
    for (int c = 0; c < 12; ++c) {
      const Eigen::Vector3d& base = c % 3 == 0 ? n0 : n1;
      const double tilt = c % 4 == 0 ? 0.0 : 0.02 * c;
      normals.push_back(
          (base + tilt * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)))
              .normalized());
      if (c % 5 == 4)
        normals.push_back(Eigen::Vector3d(uni(rng), uni(rng), 1.0).normalized());
    }
    normals.push_back(normals[2]); // an exact tie: the first one wins
    for (double margin : {0.0, 0.1}) {
      double full = 0.0, bound = 0.0;
      const std::size_t a =
          locus::detail::pickCreasePlane(rel, normals, s, margin, false, full);
      const std::size_t b =
          locus::detail::pickCreasePlane(rel, normals, s, margin, true, bound);
      ASSERT_EQ(a, b) << "trial " << trial << " margin " << margin;
      ASSERT_EQ(full, bound) << "trial " << trial << " margin " << margin;
      others += a != 0;
      ASSERT_TRUE(std::isfinite(full));
    }
    // The bound does reject: some candidate scores far above the pick.
    double worst = 0.0, best = 0.0;
    for (const Eigen::Vector3d& t : normals) {
      double score = 0.0;
      locus::detail::pickCreasePlane(rel, {t}, s, 0.0, false, score);
      worst = std::max(worst, score);
    }
    locus::detail::pickCreasePlane(rel, normals, s, 0.0, false, best);
    bounded_out += worst > 2.0 * best;
  }
  // Both outcomes occur: the centre's own kept and another normal chosen.
  EXPECT_GT(others, 100);
  EXPECT_LT(others, 780);
  EXPECT_GT(bounded_out, 100);
}

// The energy with edge points: a noisy cube corner, so that fans hold
// triangles on a second face (per-triangle targets) and edge points move in
// their wider frame; gradient against central differences.
TEST(NormalDrivenDenoising, EdgePointGradientMatchesCentralDifferences)
{
  const Modelled m = modelled("cube", 1500, 0.3, 5);
  const auto& cloud = m.cloud;
  const auto& model = m.model;
  const std::size_t n = m.n;
  std::vector<std::uint8_t> free(n, 1), ok(n, 1);
  locus::NormalDenoisingOptions opt;
  opt.degenerate_area = 0.3;
  opt.epsilon = 0.05;
  const double h = model->spacing();
  const locus::detail::NormalDenoisingEnergy energy(
      positionsOf(*cloud), free, *model, ok, h, opt, 1);
  ASSERT_GT(energy.numEdgePoints(), 10u);
  std::mt19937 mt(3);
  std::normal_distribution<double> g(0.0, 0.5);
  std::vector<double> x(static_cast<std::size_t>(energy.numParameters()));
  for (auto& v : x)
    v = g(mt);
  EXPECT_LT(checkGradient(energy, x, 3).relative(), 1e-5);
}

// Each step of the crease-aware choice pays near the cube's edges: the
// two-plane side test over the plane choice alone, the edge points over the
// side test alone.
TEST(NormalDrivenDenoising, SideTestAndEdgePointsKeepEdges)
{
  const auto s = makeSynth("cube", 6000, 0.5, false);
  const auto cloud = toPcl(s);
  auto nearEdge = [&](bool wedge, bool two_face, bool snap, std::size_t* edge_points) {
    Denoiser d(2);
    auto o = d.getOptions();
    o.crease_options.wedge = wedge;
    o.crease_options.two_face = two_face;
    o.crease_options.snap = snap;
    d.setOptions(o);
    const auto out = denoise(cloud, 2, &d);
    if (edge_points) {
      *edge_points = d.getReport().edge_points;
      const auto& mask = d.getEdgePointMask();
      EXPECT_EQ(mask.size(), cloud->size());
      EXPECT_EQ(static_cast<std::size_t>(std::count(mask.begin(), mask.end(), 1)),
                *edge_points);
    }
    return rmsToSurface(s, positionsOf(out), 1);
  };
  std::size_t none = 0, some = 0;
  const double planes = nearEdge(false, false, false, &none);
  const double side = nearEdge(true, false, false, nullptr);
  const double edges = nearEdge(true, true, false, &some);
  const double snapped = nearEdge(true, true, true, nullptr);
  std::printf("cube 6k at 0.5 h, near-edge RMS: planes %.5f, side test %.5f, edge "
              "points %.5f (%zu edge points), snapped to their lines %.5f\n",
              planes,
              side,
              edges,
              some,
              snapped);
  EXPECT_EQ(none, 0u);
  EXPECT_GT(some, 50u);
  EXPECT_LT(side, 0.97 * planes);
  EXPECT_LT(edges, 0.99 * side);
  EXPECT_LT(snapped, 0.99 * edges);
}

// The noise scale: estimated near the true noise on a cube (most regions
// reach no edge), or taken as given.
TEST(NormalDrivenDenoising, NoiseScaleEstimatedOrGiven)
{
  const auto s = makeSynth("cube", 6000, 0.5, false);
  const auto cloud = toPcl(s);
  Denoiser d(2);
  d.setOuterIterations(1);
  denoise(cloud, 2, &d);
  EXPECT_GT(d.getReport().noise_scale, 0.8 * s.noise_sigma);
  EXPECT_LT(d.getReport().noise_scale, 1.25 * s.noise_sigma);
  Denoiser given(2);
  given.setOuterIterations(1);
  given.setNoiseScale(0.5 * s.noise_sigma);
  denoise(cloud, 2, &given);
  EXPECT_DOUBLE_EQ(given.getReport().noise_scale, 0.5 * s.noise_sigma);
}

// The noise scale of a cloud computed apart from the filter (locus tile's
// cloud-wide value): with every point as a centre it is the filter's own;
// over a strided sample of a fifth of them it is within 3%; a cloud without a
// usable point gives NaN and a message.
TEST(NormalDrivenDenoising, NoiseScaleEstimatedApartFromTheFilter)
{
  const auto s = makeSynth("cube", 6000, 0.5, false);
  const auto cloud = toPcl(s);
  Denoiser d(2);
  d.setOuterIterations(1);
  denoise(cloud, 2, &d);
  const double own = d.getReport().noise_scale;
  const locus::NormalDenoisingOptions options;
  EXPECT_DOUBLE_EQ(locus::estimateDenoisingNoiseScale(cloud, options, 0, 2), own);
  EXPECT_DOUBLE_EQ(locus::estimateDenoisingNoiseScale(cloud, options, 0, 1), own);
  const double sampled = locus::estimateDenoisingNoiseScale(cloud, options, 1200, 2);
  EXPECT_NEAR(sampled, own, 0.03 * own);
  EXPECT_NE(sampled, own); // it is a sample
  auto empty = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  std::string why;
  EXPECT_TRUE(
      std::isnan(locus::estimateDenoisingNoiseScale(empty, options, 0, 2, &why)));
  EXPECT_FALSE(why.empty());
  auto no_normals = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*cloud);
  for (auto& p : *no_normals)
    p.normal_x = p.normal_y = p.normal_z = 0.f;
  why.clear();
  EXPECT_TRUE(
      std::isnan(locus::estimateDenoisingNoiseScale(no_normals, options, 0, 2, &why)));
  EXPECT_NE(why.find("normal"), std::string::npos) << why;
}

TEST(NormalDrivenDenoising, DriftIsBounded)
{
  const auto s = makeSynth("torus", 5000, 0.5, false);
  const auto cloud = toPcl(s);
  // Free motion (the paper's): drift is bounded statistically, not per point
  // (measured: rms 0.4 h, p99 about 1.1 h, max about 3 h).
  Denoiser free(2);
  free.setMotion(locus::DenoisingMotion::Free);
  free.setOuterIterations(1);
  const Drift d_free = driftOf(s, *cloud, denoise(cloud, 2, &free));
  EXPECT_LT(d_free.rms_tangential, 0.5);
  EXPECT_LT(d_free.p99_tangential, 1.5);
  EXPECT_LT(d_free.max_shrink, 1.0);
  // Along the corrected normals: under one spacing for every point.
  Denoiser along(2);
  along.setMotion(locus::DenoisingMotion::AlongNormal);
  along.setOuterIterations(1);
  const Drift normal = driftOf(s, *cloud, denoise(cloud, 2, &along));
  EXPECT_LT(normal.max_tangential, 1.0);
  EXPECT_LT(normal.max_shrink, 1.0);
}

// The per-point bound, met by the default (bounded) motion: the
// tangential bound is 0.3 h per axis in all outer iterations together.
TEST(NormalDrivenDenoising, DriftUnderOneSpacingPerPoint)
{
  const auto s = makeSynth("torus", 5000, 0.5, false);
  const auto cloud = toPcl(s);
  Denoiser d(2);
  ASSERT_EQ(d.getOptions().motion, locus::DenoisingMotion::Bounded);
  const Drift drift = driftOf(s, *cloud, denoise(cloud, 2, &d));
  EXPECT_LT(drift.max_tangential, 1.0);
  EXPECT_LT(drift.max_shrink, 1.0);
}

TEST(NormalDrivenDenoising, CleanCloudBarelyMoves)
{
  const auto s = makeSynth("sphere", 4000, 0.0, true);
  const auto cloud = toPcl(s);
  const auto out = denoise(cloud);
  const double rms = rmsMotion(out, *cloud);
  std::printf("clean sphere: RMS motion %.4f h\n", rms / s.spacing);
  EXPECT_LT(rms, 0.05 * s.spacing);
}

/// RMS motion, in h, of a clean 4k sphere denoised with the default options
/// edited by `edit`.
template <typename Edit>
double
cleanSphereMotion(Edit edit)
{
  const auto s = makeSynth("sphere", 4000, 0.0, true);
  const auto cloud = toPcl(s);
  Denoiser d(2);
  auto o = d.getOptions();
  edit(o);
  d.setOptions(o);
  return rmsMotion(denoise(cloud, 2, &d), *cloud) / s.spacing;
}

// Targets transported by the fitted tensor: a clean curved surface is no
// longer flattened towards each point's tangent plane.
TEST(NormalDrivenDenoising, TransportedTargetsKeepCleanCurvedSurfaces)
{
  auto motion = [](bool transport) {
    return cleanSphereMotion(
        [&](locus::NormalDenoisingOptions& o) { o.transport_targets = transport; });
  };
  const double on = motion(true), off = motion(false);
  std::printf("clean sphere, RMS motion: transported %.4f h, plain %.4f h\n", on, off);
  EXPECT_LT(on, 0.6 * off);
}

// With every centre choosing (crease_gate 0, crease_margin 0), the quadric
// gate keeps a clean curved surface, which its fitted quadric explains, still.
TEST(NormalDrivenDenoising, QuadricGateKeepsCleanCurvedSurfacesStill)
{
  auto motion = [](double quadric_gate) {
    return cleanSphereMotion([&](locus::NormalDenoisingOptions& o) {
      o.crease_options.gate = 0.0;
      o.crease_options.margin = 0.0;
      o.crease_options.quadric_gate = quadric_gate;
    });
  };
  const double gated = motion(0.1), open = motion(0.0);
  std::printf("clean sphere, every centre choosing, RMS motion: quadric gate %.4f h, "
              "none %.4f h\n",
              gated,
              open);
  EXPECT_LT(gated, 0.05);
  EXPECT_LT(gated, 0.6 * open);
}

// The edge snap moves edge points only, towards their line, and never beyond
// the given distance from the origin positions.
TEST(NormalDrivenDenoising, SnapMovesOnlyEdgePointsWithinTheLimit)
{
  const Modelled m = modelled("cube", 1500, 0.3, 5);
  const auto& cloud = m.cloud;
  const auto& model = m.model;
  const std::size_t n = m.n;
  std::vector<std::uint8_t> free(n, 1), ok(n, 1);
  const double h = model->spacing();
  const locus::detail::NormalDenoisingEnergy energy(
      positionsOf(*cloud), free, *model, ok, h, locus::NormalDenoisingOptions(), 2);
  ASSERT_GT(energy.numEdgePoints(), 10u);
  const auto mask = energy.edgePointMask();
  const std::vector<Eigen::Vector3d> origin = positionsOf(*cloud);
  std::vector<std::uint8_t> unlimited;
  auto snapped = [&](double limit, std::size_t* moved, double* furthest) {
    std::vector<Eigen::Vector3d> p = origin;
    energy.snapEdgePoints(p, *model, origin, limit, unlimited);
    *moved = 0;
    *furthest = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double d = (p[i] - origin[i]).norm();
      if (d > 0) {
        ++*moved;
        EXPECT_EQ(mask[i], 1) << i;
      }
      *furthest = std::max(*furthest, d);
    }
  };
  const double reach =
      locus::NormalDenoisingOptions().crease_options.snap_reach * energy.noiseScale();
  std::size_t moved = 0;
  double furthest = 0.0;
  snapped(0.2 * h, &moved, &furthest);
  EXPECT_GT(moved, 5u);
  EXPECT_LE(furthest, 0.2 * h * (1 + 1e-9));
  snapped(100.0 * h, &moved, &furthest);
  EXPECT_GT(moved, 5u);
  EXPECT_LE(furthest, reach * (1 + 1e-9)); // crease_snap_reach
  snapped(0.0, &moved, &furthest);
  EXPECT_EQ(moved, 0u);
  snapped(std::numeric_limits<double>::quiet_NaN(), &moved, &furthest);
  EXPECT_EQ(moved, 0u);
  // Points flagged unlimited (coherent edge points) ignore the limit, not the
  // reach; the others keep it.
  unlimited.assign(n, 0);
  std::size_t flagged = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (mask[i] && flagged++ % 2 == 0)
      unlimited[i] = 1;
  std::vector<Eigen::Vector3d> p = origin;
  energy.snapEdgePoints(p, *model, origin, 0.2 * h, unlimited);
  std::size_t beyond = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = (p[i] - origin[i]).norm();
    EXPECT_LE(d, (unlimited[i] ? reach : 0.2 * h) * (1 + 1e-9)) << i;
    beyond += d > 0.2 * h * (1 + 1e-9);
  }
  EXPECT_GT(beyond, 0u);
}

/// Two perpendicular faces joined along y by a fillet of radius `radius` h (0:
/// a sharp edge): the profile z = 0 for x <= 0, the quarter circle, x =
/// radius for z <= -radius; jittered grid samples at spacing h = 1 with
/// Gaussian noise of `noise` h, exact normals.
pcl::PointCloud<pcl::PointNormal>::Ptr
filletCloud(double radius, double noise, std::uint64_t seed)
{
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  const double face = 12.0, arc = 0.5 * M_PI * radius;
  for (double u = -face; u <= arc + face; u += 1.0)
    for (double y = 0.0; y <= 30.0; y += 1.0) {
      const double t = u + jitter(rng);
      Eigen::Vector3d p, nrm;
      if (t <= 0) {
        p = {t, 0.0, 0.0};
        nrm = {0.0, 0.0, 1.0};
      } else if (t < arc) {
        const double a = t / radius;
        p = {radius * std::sin(a), 0.0, radius * (std::cos(a) - 1.0)};
        nrm = {std::sin(a), 0.0, std::cos(a)};
      } else {
        p = {radius, 0.0, -radius - (t - arc)};
        nrm = {1.0, 0.0, 0.0};
      }
      p.y() = y + jitter(rng);
      p += Eigen::Vector3d(g(rng), g(rng), g(rng));
      pcl::PointNormal q;
      q.getVector3fMap() = p.cast<float>();
      q.getNormalVector3fMap() = nrm.cast<float>();
      q.curvature = 0.f;
      cloud->push_back(q);
    }
  return cloud;
}

/// RMS distance of `cloud` to the surface of filletCloud(radius).
double
filletRms(const pcl::PointCloud<pcl::PointNormal>& cloud, double radius)
{
  double sum = 0.0;
  for (const auto& q : cloud.points) {
    const double x = q.x, z = q.z;
    // The nearest of face A {(t, 0): t <= 0}, face B {(radius, t): t <=
    // -radius} and the arc about (0, -radius) from +z to +x.
    const double da = x <= 0 ? std::abs(z) : std::hypot(x, z);
    const double db =
        z <= -radius ? std::abs(x - radius) : std::hypot(x - radius, z + radius);
    const double angle = std::atan2(x, z + radius);
    const double dc = angle >= 0 && angle <= 0.5 * M_PI
                          ? std::abs(std::hypot(x, z + radius) - radius)
                          : std::min(da, db);
    const double d = std::min({da, db, dc});
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(std::max<std::size_t>(cloud.size(), 1)));
}

/// RMS distance to the true surface of the denoised filletCloud(radius,
/// noise), with the on-line test (crease_line_share) at its default or off.
double
denoisedFilletRms(double radius, double noise, bool line_test)
{
  const auto cloud = filletCloud(radius, noise, 3);
  Denoiser d(2);
  auto o = d.getOptions();
  if (!line_test)
    o.crease_options.line_share = 0.0;
  d.setOptions(o);
  return filletRms(denoise(cloud, 2, &d), radius);
}

// A rounded edge (a fillet of radius 4 h) is explained by two planes too, but
// its surface stays a sagitta away from their line: the on-line test
// (crease_line_share) keeps its points from being pulled onto that line,
// and leaves a sharp edge as it was.
TEST(NormalDrivenDenoising, FilletsAreNotPulledOntoACorner)
{
  const double fillet_off = denoisedFilletRms(4.0, 0.25, false);
  const double fillet_on = denoisedFilletRms(4.0, 0.25, true);
  const double sharp_off = denoisedFilletRms(0.0, 0.25, false);
  const double sharp_on = denoisedFilletRms(0.0, 0.25, true);
  std::printf("fillet RMS %.3f h without the on-line test, %.3f h with it; sharp "
              "%.3f h / %.3f h\n",
              fillet_off,
              fillet_on,
              sharp_off,
              sharp_on);
  // Measured 0.122 h without the test, 0.112 h with it (0.140 / 0.111 before
  // the stages shared one median).
  EXPECT_LT(fillet_on, 0.95 * fillet_off);
  EXPECT_LT(fillet_on, 0.125);
  EXPECT_LT(sharp_on, 1.05 * sharp_off);
  EXPECT_LT(sharp_on, 0.4 * 0.25); // the sharp edge still denoised
}

// Coherent edge points (crease zones) follow the cube's edges; a noisy
// torus, whose few edge points are isolated, gets no zone.
TEST(NormalDrivenDenoising, CreaseZonesFollowRealEdges)
{
  {
    const Modelled m = modelled("cube", 6000, 0.5, 7);
    const auto& s = m.synth;
    const auto& cloud = m.cloud;
    const auto& model = m.model;
    std::vector<std::uint8_t> all(m.n, 1);
    const locus::detail::NormalDenoisingEnergy e(positionsOf(*cloud),
                                                 all,
                                                 *model,
                                                 all,
                                                 model->spacing(),
                                                 locus::NormalDenoisingOptions(),
                                                 2);
    const auto coherent = e.coherentEdgePoints(*model, 20.0, 3);
    // Near an edge: within 3 h of it (half the side less the second largest
    // coordinate magnitude).
    const double half = 0.5 * s.parameters.at("side");
    std::size_t count = 0, near = 0;
    for (std::size_t i = 0; i < coherent.size(); ++i)
      if (coherent[i]) {
        Eigen::Vector3d a = s.points[i].position.cwiseAbs();
        std::sort(a.data(), a.data() + 3);
        ++count;
        near += half - a[1] < 3.0 * model->spacing();
      }
    std::printf("cube: %zu edge points, %zu coherent, %zu of them within 3 h of an "
                "edge\n",
                e.numEdgePoints(),
                count,
                near);
    EXPECT_GT(count, e.numEdgePoints() / 2);
    EXPECT_GT(near, 0.9 * count);
    // With zones the cube's near-edge error is lower than without.
    Denoiser with(2), without(2);
    auto o = without.getOptions();
    o.crease_options.zones = false;
    without.setOptions(o);
    const double rms_with = rmsToSurface(s, positionsOf(denoise(cloud, 2, &with)), 1);
    const double rms_without =
        rmsToSurface(s, positionsOf(denoise(cloud, 2, &without)), 1);
    std::printf("cube near-edge RMS: %.5f with zones (%zu points), %.5f without\n",
                rms_with,
                with.getReport().zone_points,
                rms_without);
    EXPECT_GT(with.getReport().zone_points, 0u);
    EXPECT_LT(rms_with, rms_without);
  }
  {
    const auto s = makeSynth("torus", 5000, 0.5, false);
    Denoiser d(2);
    denoise(toPcl(s), 2, &d);
    EXPECT_EQ(d.getReport().zone_points, 0u);
  }
}

// Far from the origin, rotated, scaled and shuffled, the cube's denoised
// near-edge error and its crease zone stay about the same. The crease choice
// is discontinuous, so float rounding alone changes some choices: a rotation
// by 0.05 to 2 rad moves the near-edge RMS by 5-10%, hence the 15% bound.
TEST(NormalDrivenDenoising, InvariantToPlacementScaleAndOrder)
{
  const auto s = makeSynth("cube", 4000, 0.5, false);
  const auto cloud = toPcl(s);
  Denoiser ref(2);
  const double base = rmsToSurface(s, positionsOf(denoise(cloud, 2, &ref)), 1);
  const double input = rmsToSurface(s, positionsOf(*cloud), 1);
  ASSERT_GT(ref.getReport().zone_points, 0u);
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1.0, 2.0, -0.5).normalized())
          .toRotationMatrix();
  struct Placement
  {
    const char* name;
    double scale;
    Eigen::Matrix3d rotation;
    Eigen::Vector3d shift;
    bool shuffle;
  };
  const Placement placements[] = {
      {"far",
       1.0,
       Eigen::Matrix3d::Identity(),
       Eigen::Vector3d(300.0, -200.0, 100.0),
       false},
      {"rotated", 1.0, rot, Eigen::Vector3d::Zero(), false},
      {"scaled", 10.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), false},
      {"shuffled", 1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), true}};
  for (const auto& pl : placements) {
    std::vector<std::size_t> order(cloud->size());
    for (std::size_t i = 0; i < order.size(); ++i)
      order[i] = i;
    if (pl.shuffle)
      std::shuffle(order.begin(), order.end(), std::mt19937(5));
    auto moved = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    for (std::size_t k : order) {
      pcl::PointNormal q = (*cloud)[k];
      const Eigen::Vector3d p = q.getVector3fMap().cast<double>();
      const Eigen::Vector3d nrm = q.getNormalVector3fMap().cast<double>();
      q.getVector3fMap() = (pl.scale * (pl.rotation * p) + pl.shift).cast<float>();
      q.getNormalVector3fMap() = (pl.rotation * nrm).cast<float>();
      moved->push_back(q);
    }
    Denoiser d(2);
    const auto out = denoise(moved, 2, &d);
    // Back to the cube's frame and order.
    std::vector<Eigen::Vector3d> back(cloud->size());
    for (std::size_t k = 0; k < order.size(); ++k)
      back[order[k]] = pl.rotation.transpose() *
                       ((out[k].getVector3fMap().cast<double>() - pl.shift) / pl.scale);
    const double rms = rmsToSurface(s, back, 1);
    std::printf("%s: near-edge RMS %.5f (reference %.5f, input %.5f), zone %zu (%zu)\n",
                pl.name,
                rms,
                base,
                input,
                d.getReport().zone_points,
                ref.getReport().zone_points);
    EXPECT_LT(std::abs(rms - base), 0.15 * base) << pl.name;
    EXPECT_LT(rms, 0.6 * input) << pl.name;
    EXPECT_NEAR(static_cast<double>(d.getReport().zone_points),
                static_cast<double>(ref.getReport().zone_points),
                0.1 * static_cast<double>(ref.getReport().zone_points))
        << pl.name;
  }
}

// The filter works on the input in Morton order: any order of the same points
// gives the same points, edge mask and last model, each at its own index.
TEST(NormalDrivenDenoising, ShuffledInputGivesTheSameResultPointByPoint)
{
  for (const char* shape : {"cube", "torus"}) {
    const auto cloud = toPcl(makeSynth(shape, 3000, 0.5, false));
    const std::vector<std::size_t> perm = permutation(cloud->size(), 3);
    auto shuffled = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    for (const std::size_t p : perm)
      shuffled->push_back((*cloud)[p]);
    Denoiser a(2), b(2);
    const auto out_a = denoise(cloud, 2, &a);
    const auto out_b = denoise(shuffled, 2, &b);
    ASSERT_TRUE(a.getReport().success && b.getReport().success) << shape;
    const auto model_a = a.getCurvatureModel();
    const auto model_b = b.getCurvatureModel();
    ASSERT_TRUE(model_a && model_b);
    ASSERT_EQ(model_b->size(), cloud->size());
    std::vector<std::uint32_t> to_b(perm.size());
    for (std::size_t k = 0; k < perm.size(); ++k)
      to_b[perm[k]] = static_cast<std::uint32_t>(k);
    for (std::size_t k = 0; k < perm.size(); ++k) {
      const std::size_t i = perm[k];
      ASSERT_EQ(out_b[k].x, out_a[i].x) << shape << " " << k;
      ASSERT_EQ(out_b[k].y, out_a[i].y) << shape << " " << k;
      ASSERT_EQ(out_b[k].z, out_a[i].z) << shape << " " << k;
      ASSERT_EQ(out_b[k].normal_z, out_a[i].normal_z) << shape << " " << k;
      ASSERT_EQ(b.getEdgePointMask()[k], a.getEdgePointMask()[i]) << shape << " " << k;
      // The model's record and region, renumbered.
      ASSERT_EQ((*model_b)[k].k1, (*model_a)[i].k1) << shape << " " << k;
      const auto ra = model_a->regionIndices(i);
      const auto rb = model_b->regionIndices(k);
      ASSERT_EQ(ra.size(), rb.size()) << shape << " " << k;
      for (std::size_t q = 0; q < ra.size(); ++q)
        ASSERT_EQ(rb[q], to_b[ra[q]]) << shape << " " << k;
    }
    EXPECT_EQ(a.getReport().final_energy, b.getReport().final_energy) << shape;
    if (std::string(shape) == "cube") {
      EXPECT_GT(a.getReport().edge_points, 0u);
    }
  }
}

TEST(CurvatureModel, PermutedRenumbersRecordsRowsAndLabels)
{
  const auto cloud = toPcl(makeSynth("sphere", 1500, 0.25, false));
  const auto model = modelOf(cloud, 2);
  ASSERT_TRUE(model);
  const std::size_t n = model->size();
  std::vector<std::int32_t> labels(n);
  for (std::size_t i = 0; i < n; ++i)
    labels[i] = static_cast<std::int32_t>(i % 7) - 1;
  auto labelled = std::make_shared<locus::CurvatureModel>(*model);
  labelled->setUmbilicRegions(labels, 6);
  std::vector<std::uint32_t> order;
  for (const std::size_t i : permutation(n, 9))
    order.push_back(static_cast<std::uint32_t>(i));
  std::vector<std::uint32_t> to_new(n);
  for (std::size_t k = 0; k < n; ++k)
    to_new[order[k]] = static_cast<std::uint32_t>(k);
  const auto p = labelled->permuted(order, 1234u);
  ASSERT_EQ(p->size(), n);
  EXPECT_EQ(p->spacing(), model->spacing());
  EXPECT_EQ(p->umbilicRegionCount(), 6u);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    ASSERT_EQ((*p)[k].k2, (*model)[i].k2);
    ASSERT_EQ(p->umbilicRegion(k), labels[i]);
    const auto ra = model->regionIndices(i), rb = p->regionIndices(k);
    const auto wa = model->regionWeights(i), wb = p->regionWeights(k);
    ASSERT_EQ(ra.size(), rb.size());
    for (std::size_t q = 0; q < ra.size(); ++q) {
      ASSERT_EQ(rb[q], to_new[ra[q]]);
      ASSERT_EQ(wb[q], wa[q]);
    }
    const auto ma = model->minimumNeighbourhood(i), mb = p->minimumNeighbourhood(k);
    ASSERT_EQ(ma.size(), mb.size());
    for (std::size_t q = 0; q < ma.size(); ++q)
      ASSERT_EQ(mb[q], to_new[ma[q]]);
  }
  // Back again: the same model.
  const auto back = p->permuted(to_new, 99u);
  for (std::size_t i = 0; i < n; i += 13)
    ASSERT_EQ((*back)[i].k1, (*model)[i].k1);
  // Not a permutation: refused.
  std::vector<std::uint32_t> bad(order);
  bad[0] = bad[1];
  EXPECT_THROW(model->permuted(bad, 0u), std::invalid_argument);
  EXPECT_THROW(model->permuted(std::vector<std::uint32_t>(n - 1), 0u),
               std::invalid_argument);
  std::vector<std::uint32_t> outside(order);
  outside[0] = static_cast<std::uint32_t>(n);
  EXPECT_THROW(model->permuted(outside, 0u), std::invalid_argument);
}

TEST(NormalDrivenDenoising, OneAndTwoThreadsIdentical)
{
  // A torus (no crease zone) and a cube (crease zones, edge points, the
  // unlimited snap).
  for (const char* shape : {"torus", "cube"}) {
    const auto s = makeSynth(shape, 3000, 0.5, false);
    const auto cloud = toPcl(s);
    Denoiser d1, d2;
    d1.setOuterIterations(2);
    d2.setOuterIterations(2);
    const auto a = denoise(cloud, 1, &d1);
    const auto b = denoise(cloud, 2, &d2);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].x, b[i].x) << shape << " " << i;
      ASSERT_EQ(a[i].y, b[i].y) << shape << " " << i;
      ASSERT_EQ(a[i].z, b[i].z) << shape << " " << i;
      ASSERT_EQ(a[i].normal_x, b[i].normal_x) << shape << " " << i;
    }
    EXPECT_EQ(d1.getReport().final_energy, d2.getReport().final_energy) << shape;
    EXPECT_EQ(d1.getReport().iterations, d2.getReport().iterations) << shape;
    EXPECT_EQ(d1.getReport().zone_points, d2.getReport().zone_points) << shape;
    if (std::string(shape) == "cube") {
      EXPECT_GT(d1.getReport().zone_points, 0u);
      EXPECT_GT(d1.getReport().edge_points, 0u);
    }
  }
}

TEST(NormalDrivenDenoising, UsesAGivenModelAndRejectsAForeignOne)
{
  const auto s = makeSynth("sphere", 3000, 0.5, false);
  const auto cloud = toPcl(s);
  CurvatureEstimator est(2);
  estimate(cloud, est);
  Denoiser d(2);
  d.setOuterIterations(1); // the last outer iteration's model is the one given
  d.setInputCloud(cloud);
  EXPECT_TRUE(d.setCurvatureModel(est.getModel()));
  pcl::PointCloud<pcl::PointNormal> with_model;
  d.filter(with_model);
  EXPECT_TRUE(d.getReport().success);
  EXPECT_EQ(d.getCurvatureModel(), est.getModel());
  Denoiser own(2);
  own.setOuterIterations(1);
  own.setCurvatureOptions(locus::RobustCurvatureOptions()); // est's defaults
  const auto without_model = denoise(cloud, 2, &own);
  for (std::size_t i = 0; i < cloud->size(); i += 97)
    EXPECT_EQ(with_model[i].x, without_model[i].x);

  // A model of another cloud is refused, and refused again at filter time.
  const auto other = toPcl(makeSynth("sphere", 3000, 0.5, false, 0.0, 8));
  d.setInputCloud(other);
  EXPECT_FALSE(d.setCurvatureModel(est.getModel()));
  Denoiser e(2);
  e.setCurvatureModel(est.getModel()); // no input yet: taken
  e.setInputCloud(other);
  pcl::PointCloud<pcl::PointNormal> out;
  e.filter(out);
  EXPECT_FALSE(e.getReport().success);
  ASSERT_EQ(out.size(), other->size());
  EXPECT_EQ(out[5].x, (*other)[5].x);
  EXPECT_FALSE(e.setCurvatureModel(est.getModel()));
}

TEST(NormalDrivenDenoising, BadInputIsHeldFixed)
{
  const auto s = makeSynth("sphere", 3000, 0.5, false);
  auto cloud = toPcl(s);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  (*cloud)[10].x = nan;                          // NaN point
  (*cloud)[20].normal_x = nan;                   // NaN normal
  (*cloud)[30].getNormalVector3fMap().setZero(); // zero normal
  (*cloud)[41] = (*cloud)[40];                   // exact duplicate
  (*cloud)[42] = (*cloud)[40];
  cloud->is_dense = false;
  Denoiser one(2);
  one.setOuterIterations(1);
  const auto out = denoise(cloud, 2, &one);
  ASSERT_EQ(out.size(), cloud->size());
  EXPECT_TRUE(std::isnan(out[10].x));
  for (int i : {20, 30, 41, 42})
    EXPECT_EQ(out[i].getVector3fMap(), (*cloud)[i].getVector3fMap()) << i;
  std::size_t finite = 0;
  for (const auto& p : out.points)
    finite += std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  EXPECT_EQ(finite, out.size() - 1);
  const auto before = positionsOf(*cloud), after = positionsOf(out);
  std::vector<Eigen::Vector3d> b, a;
  for (std::size_t i = 0; i < out.size(); ++i)
    if (i != 10) {
      b.push_back(before[i]);
      a.push_back(after[i]);
    }
  auto shape = locus::synth::makeShape("sphere", {});
  EXPECT_LT(locus::synth::rmsDistance(*shape, a), locus::synth::rmsDistance(*shape, b));

  // Fewer than seven valid points: the output is the input.
  auto tiny = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (int i = 0; i < 6; ++i) {
    pcl::PointNormal p;
    p.x = static_cast<float>(i);
    p.y = static_cast<float>(i * i) * 0.1f;
    p.z = 0.f;
    p.normal_x = p.normal_y = 0.f;
    p.normal_z = 1.f;
    tiny->push_back(p);
  }
  tiny->push_back((*tiny)[0]); // a seventh point, but a duplicate
  Denoiser d(1);
  const auto tiny_out = denoise(tiny, 1, &d);
  EXPECT_FALSE(d.getReport().success);
  ASSERT_EQ(tiny_out.size(), tiny->size());
  for (std::size_t i = 0; i < tiny->size(); ++i)
    EXPECT_EQ(tiny_out[i].getVector3fMap(), (*tiny)[i].getVector3fMap());

  // All normals zero.
  auto flat = toPcl(makeSynth("sphere", 500, 0.5, false));
  for (auto& p : flat->points)
    p.getNormalVector3fMap().setZero();
  const auto flat_out = denoise(flat, 1);
  ASSERT_EQ(flat_out.size(), flat->size());
  EXPECT_EQ(flat_out[7].getVector3fMap(), (*flat)[7].getVector3fMap());

  // Empty cloud.
  auto empty = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  EXPECT_EQ(denoise(empty, 1).size(), 0u);
}

TEST(NormalDrivenDenoising, OtherPointTypes)
{
  const auto s = makeSynth("sphere", 2000, 0.5, false);
  auto rgb = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBNormal>>();
  auto cur = std::make_shared<pcl::PointCloud<locus::PointCurvature>>();
  for (const auto& p : s.points) {
    pcl::PointXYZRGBNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.r = 200;
    rgb->push_back(q);
    locus::PointCurvature c;
    c.getVector3fMap() = q.getVector3fMap();
    c.getNormalVector3fMap() = q.getNormalVector3fMap();
    c.k1 = 3.f;
    cur->push_back(c);
  }
  locus::NormalDrivenDenoising<pcl::PointXYZRGBNormal> a(2);
  a.setOuterIterations(1);
  a.setInputCloud(rgb);
  pcl::PointCloud<pcl::PointXYZRGBNormal> ra;
  a.filter(ra);
  locus::NormalDrivenDenoising<locus::PointCurvature> b(2);
  b.setOuterIterations(1);
  b.setInputCloud(cur);
  pcl::PointCloud<locus::PointCurvature> rb;
  b.filter(rb);
  ASSERT_EQ(ra.size(), rgb->size());
  ASSERT_EQ(rb.size(), cur->size());
  EXPECT_EQ(ra[3].r, 200);
  EXPECT_EQ(rb[3].k1, 3.f);
  EXPECT_EQ(ra[3].x, rb[3].x); // same xyz and normals in, same result out
  EXPECT_TRUE(a.getReport().success);
}

// ---- Options -------------------------------------------------------------------

namespace {

using DenoiserOptions = locus::NormalDenoisingOptions;
using DenoiserBad = BadOption<DenoiserOptions>;
#define LOCUS_BAD(field, ...) LOCUS_BAD_OPTION(DenoiserOptions, field, __VA_ARGS__)

/// Every rule of checkOptions(NormalDenoisingOptions) and
/// checkOptions(CreaseTargetOptions), and a few of the estimator's.
std::vector<DenoiserBad>
badDenoiserOptions()
{
  return joinBad<DenoiserOptions>({LOCUS_BAD(epsilon, 0.0, kNaN),
                                   LOCUS_BAD(degenerate_area, -1.0, kNaN),
                                   LOCUS_BAD(min_angle, -1.0, 181.0, kNaN),
                                   LOCUS_BAD(max_angle, 181.0, kNaN),
                                   std::vector<BadOption<DenoiserOptions>>{DenoiserBad{
                                       "max_angle",
                                       [](locus::NormalDenoisingOptions& o) {
                                         o.min_angle = 100.0;
                                         o.max_angle = 50.0; // below min_angle
                                       }}},
                                   LOCUS_BAD(outer_iterations, 0),
                                   LOCUS_BAD(normal_gate, -1.0, 181.0, kNaN),
                                   LOCUS_BAD(tangent_bound, 0.0, kNaN),
                                   LOCUS_BAD(normal_bound, -1.0, kNaN),
                                   LOCUS_BAD(noise_scale, -1.0, kNaN),
                                   LOCUS_BAD(noise_neighbours, -1),
                                   LOCUS_BAD(spacing, -1.0, kNaN),
                                   LOCUS_BAD(crease_options.support_scales, 0.0, kNaN),
                                   LOCUS_BAD(crease_options.rounds, -1),
                                   LOCUS_BAD(crease_options.margin, 1.0, -0.1),
                                   LOCUS_BAD(crease_options.gate, -1.0, kNaN),
                                   LOCUS_BAD(crease_options.quadric_gate, -1.0),
                                   LOCUS_BAD(crease_options.line_share, 1.5),
                                   LOCUS_BAD(crease_options.line_band, 0.0),
                                   LOCUS_BAD(crease_options.zone_support, -1),
                                   LOCUS_BAD(crease_options.zone_angle, 91.0),
                                   LOCUS_BAD(crease_options.zone_margin, 1.0),
                                   LOCUS_BAD(crease_options.zone_hops, -1),
                                   LOCUS_BAD(crease_options.points, -1),
                                   LOCUS_BAD(crease_options.points_noise, 0.0),
                                   LOCUS_BAD(crease_options.refine_scale, 0.0),
                                   LOCUS_BAD(crease_options.wedge_band, 0.0),
                                   LOCUS_BAD(crease_options.wedge_share, 1.5),
                                   LOCUS_BAD(crease_options.fan_points, -1),
                                   LOCUS_BAD(crease_options.fan_points_max, -1),
                                   LOCUS_BAD(crease_options.snap_reach, -1.0),
                                   LOCUS_BAD(crease_options.snap_limit, -1.0, kNaN),
                                   LOCUS_BAD(crease_options.min_turn, 181.0),
                                   LOCUS_BAD(curvature_options.candidates, 2),
                                   LOCUS_BAD(curvature_options.trim, kNaN),
                                   LOCUS_BAD(curvature_options.passes, 0),
                                   badSolverOptions<DenoiserOptions>()});
}

#undef LOCUS_BAD

} // namespace

TEST(NormalDrivenDenoising, DefaultOptionsValidate)
{
  const auto cloud = toPcl(makeSynth("sphere", 800, 0.5, false));
  Denoiser d(1);
  expectDefaultsValidate(d, [&](Denoiser& e) { e.setInputCloud(cloud); });
  d.setOuterIterations(1);
  const auto out = denoise(cloud, 1, &d);
  expectAccepted(d.getReport());
  EXPECT_GT(rmsMotion(out, *cloud), 0.0);
}

// Each bad option is refused by validate() with its name; filter() leaves the
// output equal to the input and says which option.
TEST(NormalDrivenDenoising, RejectsEachBadOption)
{
  const auto cloud = toPcl(makeSynth("sphere", 500, 0.5, false));
  expectRejectsEachBadOption<Denoiser>(
      badDenoiserOptions(),
      1,
      [&](Denoiser& d) { d.setInputCloud(cloud); },
      [&](Denoiser& d, const std::string& name) {
        pcl::PointCloud<pcl::PointNormal> out;
        d.filter(out);
        expectRefused(d.getReport(), name);
        ASSERT_EQ(out.size(), cloud->size()) << name;
        std::size_t same = 0;
        for (std::size_t i = 0; i < out.size(); ++i)
          same += samePoint(out[i], (*cloud)[i]) ? 1 : 0;
        EXPECT_EQ(same, cloud->size()) << name;
      });
}

// ---- Setters -------------------------------------------------------------------

namespace {

/// One outer iteration on a noisy 2k sphere after `edit`.
struct DenoiseRun
{
  pcl::PointCloud<pcl::PointNormal> out;
  locus::DenoisingReport report;
  locus::NormalDenoisingOptions options;
  double motion{0.0}; ///< RMS motion
};

template <typename Edit>
DenoiseRun
denoiseWith(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, Edit edit)
{
  Denoiser d(2);
  d.setOuterIterations(1);
  edit(d);
  DenoiseRun r;
  r.out = denoise(cloud, 2, &d);
  r.report = d.getReport();
  r.options = d.getOptions();
  r.motion = rmsMotion(r.out, *cloud);
  EXPECT_TRUE(r.report.success) << r.report.message;
  return r;
}

/// Points whose output position differs.
std::size_t
moved(const pcl::PointCloud<pcl::PointNormal>& a,
      const pcl::PointCloud<pcl::PointNormal>& b)
{
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    n += a[i].getVector3fMap() != b[i].getVector3fMap() ? 1 : 0;
  return n;
}

} // namespace

// The solver's setters: each reaches getOptions() and stops the solve earlier
// or changes it. Measured (2k sphere at 0.5 h, one outer iteration): 50
// iterations (the cap), energy 18346 -> 7596; the gradient's max norm at the
// start is between 10 and 100 (the tolerance is absolute).
TEST(NormalDrivenDenoising, SolverSettersTakeEffect)
{
  const auto s = makeSynth("sphere", 2000, 0.5, false);
  const auto cloud = toPcl(s);
  const auto base = denoiseWith(cloud, [](Denoiser&) {});
  ASSERT_EQ(base.report.iterations, 50);
  EXPECT_EQ(base.report.outer_iterations, 1);
  const std::size_t n = cloud->size();

  // A second outer iteration re-estimates on the moved points and solves again.
  const auto outer = denoiseWith(cloud, [](Denoiser& d) { d.setOuterIterations(2); });
  EXPECT_EQ(outer.options.outer_iterations, 2);
  EXPECT_EQ(outer.report.outer_iterations, 2);
  EXPECT_GT(outer.report.iterations, base.report.iterations);
  EXPECT_LT(rmsToSurface(s, positionsOf(outer.out)),
            rmsToSurface(s, positionsOf(base.out)));

  const auto capped = denoiseWith(cloud, [](Denoiser& d) { d.setMaxIterations(3); });
  EXPECT_EQ(capped.options.max_iterations, 3);
  EXPECT_LE(capped.report.iterations, 3);
  EXPECT_GT(capped.report.final_energy, base.report.final_energy);
  // Measured 9 iterations.
  const auto function =
      denoiseWith(cloud, [](Denoiser& d) { d.setFunctionTolerance(1e-2); });
  EXPECT_EQ(function.options.function_tolerance, 1e-2);
  EXPECT_LT(function.report.iterations, 25);
  const auto gradient =
      denoiseWith(cloud, [](Denoiser& d) { d.setGradientTolerance(100.0); });
  EXPECT_EQ(gradient.options.gradient_tolerance, 100.0);
  EXPECT_EQ(gradient.report.iterations, 0);
  // Measured 6 iterations.
  const auto parameter =
      denoiseWith(cloud, [](Denoiser& d) { d.setParameterTolerance(1e-1); });
  EXPECT_EQ(parameter.options.parameter_tolerance, 1e-1);
  EXPECT_LT(parameter.report.iterations, 25);
  const auto rank = denoiseWith(cloud, [](Denoiser& d) { d.setLbfgsRank(1); });
  EXPECT_EQ(rank.options.lbfgs_rank, 1);
  EXPECT_NE(rank.report.final_energy, base.report.final_energy);
  EXPECT_GT(moved(rank.out, base.out), n / 2);
  // The energy itself: another smoothing, another area ramp.
  const auto epsilon = denoiseWith(cloud, [](Denoiser& d) { d.setEpsilon(0.1); });
  EXPECT_EQ(epsilon.options.epsilon, 0.1);
  EXPECT_LT(epsilon.report.initial_energy, base.report.initial_energy);
  EXPECT_GT(moved(epsilon.out, base.out), n / 2);
  const auto area = denoiseWith(cloud, [](Denoiser& d) { d.setDegenerateArea(0.3); });
  EXPECT_EQ(area.options.degenerate_area, 0.3);
  EXPECT_LT(area.report.initial_energy, base.report.initial_energy);
  EXPECT_GT(moved(area.out, base.out), n / 2);
}

// The fan, target and motion setters. Measured (2k sphere at 0.5 h, one outer
// iteration): 32021 triangles, 306 retargeted, RMS motion 0.0224.
TEST(NormalDrivenDenoising, FanAndMotionSettersTakeEffect)
{
  const auto s = makeSynth("sphere", 2000, 0.5, false);
  const auto cloud = toPcl(s);
  const auto base = denoiseWith(cloud, [](Denoiser&) {});
  const std::size_t n = cloud->size();

  // Narrower fans: fewer triangles (24068, 17542); the normal gate drops
  // neighbours whose normals disagree (22859).
  const auto min_angle = denoiseWith(cloud, [](Denoiser& d) { d.setMinAngle(60.0); });
  EXPECT_EQ(min_angle.options.min_angle, 60.0);
  EXPECT_LT(min_angle.report.triangles, 0.9 * base.report.triangles);
  const auto max_angle = denoiseWith(cloud, [](Denoiser& d) { d.setMaxAngle(100.0); });
  EXPECT_EQ(max_angle.options.max_angle, 100.0);
  EXPECT_LT(max_angle.report.triangles, 0.9 * base.report.triangles);
  const auto gate = denoiseWith(cloud, [](Denoiser& d) { d.setNormalGate(10.0); });
  EXPECT_EQ(gate.options.normal_gate, 10.0);
  EXPECT_LT(gate.report.triangles, 0.9 * base.report.triangles);
  // Fit weights scale the triangles: another energy.
  const auto weights =
      denoiseWith(cloud, [](Denoiser& d) { d.setUseFitWeights(true); });
  EXPECT_TRUE(weights.options.use_fit_weights);
  EXPECT_LT(weights.report.initial_energy, base.report.initial_energy);
  EXPECT_GT(moved(weights.out, base.out), n / 2);
  // Tighter bounds: less motion (0.0186 and 0.0184).
  const auto tangent = denoiseWith(cloud, [](Denoiser& d) { d.setTangentBound(0.05); });
  EXPECT_EQ(tangent.options.tangent_bound, 0.05);
  EXPECT_LT(tangent.motion, 0.9 * base.motion);
  const auto normal = denoiseWith(cloud, [](Denoiser& d) { d.setNormalBound(0.2); });
  EXPECT_EQ(normal.options.normal_bound, 0.2);
  EXPECT_LT(normal.motion, 0.9 * base.motion);
  // Every centre choosing (no gate, no margin): every point retargeted.
  const auto crease = denoiseWith(cloud, [](Denoiser& d) {
    auto c = d.getOptions().crease_options;
    c.gate = 0.0;
    c.margin = 0.0;
    d.setCreaseOptions(c);
  });
  EXPECT_EQ(crease.options.crease_options.gate, 0.0);
  EXPECT_EQ(crease.options.crease_options.margin, 0.0);
  EXPECT_GT(crease.report.retargeted, 3 * base.report.retargeted);
  // The noise scale from the whole region instead of 16 neighbours: another
  // scale (0.0246 against 0.0201).
  const auto neighbours =
      denoiseWith(cloud, [](Denoiser& d) { d.setNoiseNeighbours(0); });
  EXPECT_EQ(neighbours.options.noise_neighbours, 0);
  EXPECT_GT(neighbours.report.noise_scale, 1.1 * base.report.noise_scale);
  // The spacing given is the one used.
  const auto spacing =
      denoiseWith(cloud, [&](Denoiser& d) { d.setSpacing(1.5 * s.spacing); });
  EXPECT_EQ(spacing.options.spacing, 1.5 * s.spacing);
  EXPECT_DOUBLE_EQ(spacing.report.spacing, 1.5 * s.spacing);
  // The estimator's options reach the estimate: smaller operating regions.
  locus::RobustCurvatureOptions small = locus::NormalDenoisingOptions::onePass();
  small.region_factor = 2.0;
  Denoiser own(2);
  own.setOuterIterations(1);
  own.setCurvatureOptions(small);
  EXPECT_EQ(own.getOptions().curvature_options.region_factor, 2.0);
  denoise(cloud, 2, &own);
  Denoiser plain(2);
  plain.setOuterIterations(1);
  denoise(cloud, 2, &plain);
  const auto meanRegion = [](const locus::CurvatureModel& m) {
    double sum = 0.0;
    for (std::size_t i = 0; i < m.size(); ++i)
      sum += static_cast<double>(m.regionIndices(i).size());
    return sum / static_cast<double>(m.size());
  };
  EXPECT_LT(meanRegion(*own.getCurvatureModel()),
            0.7 * meanRegion(*plain.getCurvatureModel()));
}

// Without transported targets a clean curved surface is flattened towards
// each point's tangent plane: it moves more.
TEST(NormalDrivenDenoising, TransportTargetsSetterTakesEffect)
{
  const auto s = makeSynth("sphere", 2000, 0.0, true);
  const auto cloud = toPcl(s);
  const auto with = denoiseWith(cloud, [](Denoiser&) {});
  const auto without =
      denoiseWith(cloud, [](Denoiser& d) { d.setTransportTargets(false); });
  EXPECT_FALSE(without.options.transport_targets);
  std::printf("clean 2k sphere, RMS motion: transported %.5f h, plain %.5f h\n",
              with.motion / s.spacing,
              without.motion / s.spacing);
  EXPECT_LT(with.motion, 0.6 * without.motion);
}

// Cancelled in a later outer round: the output is the input, the report says
// cancelled, and no round's model is offered as the last one (each round's
// model is released before the next is estimated); a full run offers it.
TEST(NormalDrivenDenoising, CancelledInALaterRoundGivesTheInputAndNoModel)
{
  const auto cloud = toPcl(makeSynth("sphere", 3000, 0.5, false));
  Denoiser d(2);
  d.setInputCloud(cloud);
  bool later_round = false;
  d.setProgressCallback([&](double f) {
    later_round = later_round || f > 0.4; // the second of three rounds
    return !later_round;
  });
  pcl::PointCloud<pcl::PointNormal> out;
  d.filter(out);
  EXPECT_TRUE(later_round);
  EXPECT_TRUE(d.getReport().cancelled);
  EXPECT_FALSE(d.getReport().success);
  ASSERT_EQ(out.size(), cloud->size());
  for (std::size_t i = 0; i < out.size(); ++i)
    ASSERT_TRUE(samePoint(out[i], (*cloud)[i])) << i;
  EXPECT_EQ(d.getCurvatureModel(), nullptr);
  d.setProgressCallback({});
  d.filter(out);
  EXPECT_TRUE(d.getReport().success);
  ASSERT_NE(d.getCurvatureModel(), nullptr);
  EXPECT_TRUE(d.getCurvatureModel()->size() == cloud->size());
}
