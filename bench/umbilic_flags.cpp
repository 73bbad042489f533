/// \file umbilic_flags.cpp
/// \brief The umbilic and flat flags under the paper's ratio rule and the
/// significance rule (docs/algorithm.md, "Umbilics by significance"), per
/// shape, spacing and noise; and the calibration of the fit's covariance:
/// the spread of the anisotropy T over repeated noise draws against the
/// jackknife's prediction.
///
/// Usage: umbilic_flags [--calibration] [--fractions] [--inflation X]
///                      [--confidence P] [--draws D] [--quick]
#include <locus/common/robust_statistics.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

using locus::CurvatureModel;
using locus::CurvatureRecord;
using locus::RobustCurvatureOptions;
using locus::synth::GeneratorOptions;
using locus::synth::Shape;
using locus::synth::SynthCloud;

struct Settings
{
  double inflation{-1.0}; ///< < 0: the estimator's default
  double confidence{-1.0};
  int draws{12};
  bool quick{false};
  int passes{0};           ///< 0: the default
  double region{0.0};      ///< operating region factor (0: the default)
  double spacing{0.0};     ///< > 0: patches at this spacing only
  double max_factor{-1.0}; ///< umbilic_max_factor (< 0: the default)
  std::string shape;       ///< non-empty: patch surfaces containing this only
  bool select_scale{false};
};

/// One estimate: the model and the flags under both rules.
struct Run
{
  SynthCloud synth;
  CurvatureModel::ConstPtr model;
  std::vector<std::uint32_t> ratio_flags;
};

RobustCurvatureOptions
optionsOf(const Settings& s)
{
  RobustCurvatureOptions o;
  if (s.inflation > 0.0)
    o.covariance_inflation = s.inflation;
  if (s.confidence > 0.0)
    o.umbilic_confidence = s.confidence;
  if (s.passes > 0)
    o.passes = s.passes;
  o.select_scale = o.select_scale || s.select_scale;
  if (s.region > 0.0)
    o.region_factor = s.region;
  if (s.max_factor >= 0.0)
    o.umbilic_max_factor = s.max_factor;
  return o;
}

Run
estimate(const Shape& shape, GeneratorOptions g, const Settings& s)
{
  Run run;
  run.synth = locus::synth::generate(shape, g);
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (const auto& p : run.synth.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    cloud->push_back(q);
  }
  locus::RobustCurvatureEstimation<pcl::PointNormal,
                                   pcl::PointNormal,
                                   pcl::PrincipalCurvatures>
      est;
  est.setOptions(optionsOf(s));
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  pcl::PointCloud<pcl::PrincipalCurvatures> out;
  est.compute(out);
  run.model = est.getModel();
  RobustCurvatureOptions ratio = optionsOf(s);
  ratio.umbilic_rule = locus::UmbilicRule::Ratio;
  for (std::size_t i = 0; i < run.model->size(); ++i)
    run.ratio_flags.push_back(
        locus::detail::shapeFlags((*run.model)[i], run.model->spacing(), ratio));
  return run;
}

/// Points away from the patch's rim (|x|, |y| <= half_width - margin), all
/// points for closed shapes (half_width <= 0).
std::vector<bool>
interior(const SynthCloud& c, double half_width, double margin)
{
  std::vector<bool> keep(c.points.size(), true);
  if (half_width <= 0.0)
    return keep;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    const Eigen::Vector3d& x = c.points[i].truth.position;
    keep[i] = std::abs(x.x()) <= half_width - margin &&
              std::abs(x.y()) <= half_width - margin;
  }
  return keep;
}

struct Fractions
{
  double ratio_umbilic{0}, ratio_flat{0}, sig_umbilic{0}, sig_flat{0};
  std::size_t points{0};
};

Fractions
fractions(const Run& run, const std::vector<bool>& keep)
{
  Fractions f;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    const CurvatureRecord& r = (*run.model)[i];
    if (!keep[i] || !r.estimated())
      continue;
    ++f.points;
    f.ratio_umbilic += (run.ratio_flags[i] & locus::FLAG_UMBILIC) != 0;
    f.ratio_flat += (run.ratio_flags[i] & locus::FLAG_FLAT) != 0;
    f.sig_umbilic += (r.flags & locus::FLAG_UMBILIC) != 0;
    f.sig_flat += (r.flags & locus::FLAG_FLAT) != 0;
  }
  const double n = static_cast<double>(std::max<std::size_t>(f.points, 1));
  f.ratio_umbilic *= 100.0 / n;
  f.ratio_flat *= 100.0 / n;
  f.sig_umbilic *= 100.0 / n;
  f.sig_flat *= 100.0 / n;
  return f;
}

GeneratorOptions
generatorFor(const Shape& shape, double spacing, double noise_h)
{
  GeneratorOptions g;
  // Area-uniform samples at density rho have a mean nearest-neighbour
  // distance of about 1 / (2 sqrt(rho)).
  g.points = static_cast<std::size_t>(shape.area() / (4.0 * spacing * spacing));
  g.noise = noise_h;
  return g;
}

void
printRow(const char* shape, const Run& run, double noise_h, const Fractions& f)
{
  std::printf("| %s | %zu | %.4f | %s | %.1f / %.1f | %.1f / %.1f |\n",
              shape,
              run.synth.points.size(),
              run.synth.spacing,
              noise_h == 0.0 ? "0"
                             : (std::to_string(noise_h).substr(0, 4) + " h").c_str(),
              f.ratio_umbilic,
              f.ratio_flat,
              f.sig_umbilic,
              f.sig_flat);
  std::fflush(stdout);
}

void
patchFractions(const Settings& s)
{
  std::printf("\n## Umbilic / flat %% away from the rims (15 h): ratio rule, "
              "significance rule\n\n");
  std::printf("| shape | points | h | noise | ratio: umbilic / flat %% | "
              "significance: umbilic / flat %% |\n|---|---|---|---|---|---|\n");
  const std::vector<double> spacings = s.spacing > 0.0 ? std::vector<double>{s.spacing}
                                       : s.quick
                                           ? std::vector<double>{0.005}
                                           : std::vector<double>{0.01, 0.005, 0.0025};
  struct P
  {
    const char* name;
    const char* surface;
    double r;
  };
  const P patches[] = {{"plane", "plane", 1.0},
                       {"paraboloid z = -x^2/2", "paraboloid", 1.0},
                       {"cylinder r = 2", "cylinder", 2.0},
                       {"sphere r = 1 (cap)", "sphere", 1.0}};
  for (const P& p : patches)
    for (const double h : spacings) {
      if (!s.shape.empty() && std::string(p.surface).find(s.shape) == std::string::npos)
        continue;
      const bool sphere = std::strcmp(p.surface, "sphere") == 0;
      // A cap stays within 45 degrees of the pole.
      const double L = std::min(100.0 * h, sphere ? 0.6 * p.r : 1.0);
      const auto shape = locus::synth::makePatch(p.surface, p.r, L);
      const std::vector<double> noises =
          sphere ? std::vector<double>{0.0, 0.1, 0.25, 0.5, 1.0}
                 : std::vector<double>{0.0, 0.1};
      for (const double noise : noises) {
        const Run run = estimate(*shape, generatorFor(*shape, h, noise), s);
        printRow(p.name, run, noise, fractions(run, interior(run.synth, L, 15.0 * h)));
      }
    }
}

/// The ellipsoid x^2/a^2 + y^2/b^2 + z^2/c^2 = 1 (a > b > c) has its four
/// umbilics in the plane y = 0.
std::vector<Eigen::Vector3d>
ellipsoidUmbilics(double a, double b, double c)
{
  const double x = a * std::sqrt((a * a - b * b) / (a * a - c * c));
  const double z = c * std::sqrt((b * b - c * c) / (a * a - c * c));
  return {{x, 0, z}, {-x, 0, z}, {x, 0, -z}, {-x, 0, -z}};
}

void
closedShapes(const Settings& s)
{
  std::printf("\n## Closed shapes (every point)\n\n| shape | points | h | noise | "
              "ratio: umbilic / flat %% | significance: umbilic / flat %% |\n"
              "|---|---|---|---|---|---|\n");
  const auto torus = locus::synth::makeShape("torus", {});
  for (const std::size_t n : {std::size_t(20000), std::size_t(200000)})
    for (const double noise : {0.0, 0.1, 0.25, 0.5}) {
      if (s.quick && n > 20000)
        continue;
      GeneratorOptions g;
      g.points = n;
      g.noise = noise;
      const Run run = estimate(*torus, g, s);
      printRow("torus R = 1, r = 0.4",
               run,
               noise,
               fractions(run, interior(run.synth, 0, 0)));
    }
  const auto sphere = locus::synth::makeShape("sphere", {});
  for (const double noise : {0.0, 0.5, 1.0}) {
    GeneratorOptions g;
    g.noise = noise;
    const Run run = estimate(*sphere, g, s);
    printRow("sphere r = 1", run, noise, fractions(run, interior(run.synth, 0, 0)));
  }
  std::printf("\n## Ellipsoid 1, 0.8, 0.6 (20k): the umbilic regions around its four "
              "umbilics\n\n| noise | umbilic %% | umbilics inside a region | region "
              "radius (median over the four, in h) |\n|---|---|---|---|\n");
  const auto ellipsoid = locus::synth::makeShape("ellipsoid", {});
  const auto umbilics = ellipsoidUmbilics(1.0, 0.8, 0.6);
  for (const double noise : {0.0, 0.1, 0.25, 0.5, 1.0}) {
    GeneratorOptions g;
    g.noise = noise;
    const Run run = estimate(*ellipsoid, g, s);
    const Fractions f = fractions(run, interior(run.synth, 0, 0));
    int inside = 0;
    std::vector<double> radii;
    for (const Eigen::Vector3d& u : umbilics) {
      // Inside: the nearest point is umbilic. Radius: the farthest umbilic
      // point of the connected... approximated by the farthest umbilic point
      // within 0.5 of this umbilic (the four are over 1 apart).
      double best = 1e300, far = 0.0;
      std::size_t nearest = 0;
      for (std::size_t i = 0; i < run.synth.points.size(); ++i) {
        const double d = (run.synth.points[i].truth.position - u).norm();
        if (d < best) {
          best = d;
          nearest = i;
        }
        if (d < 0.5 && ((*run.model)[i].flags & locus::FLAG_UMBILIC))
          far = std::max(far, d);
      }
      inside += ((*run.model)[nearest].flags & locus::FLAG_UMBILIC) != 0;
      radii.push_back(far / run.synth.spacing);
    }
    std::printf("| %.2f h | %.1f | %d of 4 | %.1f |\n",
                noise,
                f.sig_umbilic,
                inside,
                locus::detail::median(radii));
    std::fflush(stdout);
  }
}

/// T of a record in the truth's tangent frame (d1, d2 of the truth), so that
/// draws with different estimated frames compare.
Eigen::Vector2d
anisotropyInTruthFrame(const CurvatureRecord& r, const locus::synth::SurfacePoint& t)
{
  Eigen::Matrix<double, 3, 2> F;
  F.col(0) = r.u.cast<double>();
  F.col(1) = r.v.cast<double>();
  Eigen::Matrix2d S;
  S << r.s_uu, r.s_uv, r.s_uv, r.s_vv;
  const Eigen::Matrix3d S3 = F * S * F.transpose();
  Eigen::Matrix<double, 3, 2> E;
  E.col(0) = t.d1;
  E.col(1) = t.d2;
  const Eigen::Matrix2d St = E.transpose() * S3 * E;
  return Eigen::Vector2d(0.5 * (St(0, 0) - St(1, 1)), 0.5 * (St(0, 1) + St(1, 0)));
}

void
calibrationRow(const char* name,
               const Shape& shape,
               double h,
               double L,
               double noise,
               const Settings& s)
{
  GeneratorOptions g = generatorFor(shape, h, noise);
  const int D = s.draws;
  std::vector<Run> runs;
  for (int d = 0; d < D; ++d) {
    g.noise_seed = 1000 + static_cast<std::uint64_t>(d);
    runs.push_back(estimate(shape, g, s));
  }
  const SynthCloud& ref = runs[0].synth;
  const std::vector<bool> keep = interior(ref, L, 15.0 * h);
  std::vector<double> ratios;
  double obs_sum = 0.0, pred_sum = 0.0, cover = 0.0, cover_n = 0.0;
  const double q95 = locus::detail::chiSquareQuantile(0.95, 2);
  for (std::size_t i = 0; i < ref.points.size(); ++i) {
    if (!keep[i])
      continue;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    Eigen::Matrix2d outer = Eigen::Matrix2d::Zero();
    double pred = 0.0;
    int n = 0;
    const auto& truth = ref.points[i].truth;
    const Eigen::Vector2d T_true(0.5 * (truth.k1 - truth.k2), 0.0);
    for (const Run& run : runs) {
      const CurvatureRecord& r = (*run.model)[i];
      if (!r.estimated() || !r.shapeCovariance().allFinite())
        continue;
      const Eigen::Vector2d T = anisotropyInTruthFrame(r, truth);
      mean += T;
      outer += T * T.transpose();
      pred += r.anisotropyCovariance().trace();
      // Coverage of the truth by the 95% region (in the record's own frame the
      // Wald statistic of T - T_true needs T_true there: use the invariant
      // form with the truth frame covariance approximated by the isotropic
      // trace / 2).
      const double iso = 0.5 * r.anisotropyCovariance().trace();
      cover += (T - T_true).squaredNorm() / iso < q95;
      cover_n += 1.0;
      ++n;
    }
    if (n < 3)
      continue;
    mean /= n;
    const Eigen::Matrix2d cov = (outer - n * mean * mean.transpose()) / (n - 1);
    const double obs = cov.trace(), p = pred / n;
    obs_sum += obs;
    pred_sum += p;
    if (p > 0.0)
      ratios.push_back(obs / p);
  }
  std::printf("| %s | %.4f | %.2f h | %d | %zu | %.3g | %.3g | %.2f | %.2f | %.1f |\n",
              name,
              ref.spacing,
              noise,
              D,
              ratios.size(),
              std::sqrt(obs_sum / std::max<std::size_t>(ratios.size(), 1)),
              std::sqrt(pred_sum / std::max<std::size_t>(ratios.size(), 1)),
              obs_sum / pred_sum,
              locus::detail::median(ratios),
              100.0 * cover / std::max(cover_n, 1.0));
  std::fflush(stdout);
}

void
calibration(const Settings& s)
{
  std::printf(
      "\n## Calibration: the spread of T over %d noise draws (same samples) "
      "against the prediction\n\nobserved / predicted = trace of the "
      "draws' covariance of T (in the truth's frame) over the mean "
      "predicted trace (sum over points, and the median of the per-point "
      "ratios); coverage: draws whose |T - T_true|^2 / (trace / 2) is "
      "below the chi-square(2) 95%% quantile.\n\n| shape | h | noise | "
      "draws | points | observed sd | predicted sd | obs / pred (sum) | "
      "median ratio | coverage %% |\n|---|---|---|---|---|---|---|---|---|---|\n",
      s.draws);
  const std::vector<double> spacings =
      s.quick ? std::vector<double>{0.005} : std::vector<double>{0.01, 0.0025};
  for (const double h : spacings) {
    const double L = 50.0 * h;
    const auto sphere = locus::synth::makePatch("sphere", 1.0, L);
    const auto cylinder = locus::synth::makePatch("cylinder", 2.0, L);
    const auto paraboloid = locus::synth::makePatch("paraboloid", 1.0, L);
    for (const double noise : {0.1, 0.5, 1.0}) {
      calibrationRow("sphere cap r = 1", *sphere, h, L, noise, s);
      calibrationRow("cylinder r = 2", *cylinder, h, L, noise, s);
      calibrationRow("paraboloid", *paraboloid, h, L, noise, s);
    }
  }
}

} // namespace

int
main(int argc, char** argv)
{
  Settings s;
  bool want_cal = false, want_frac = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--calibration")
      want_cal = true;
    else if (arg == "--fractions")
      want_frac = true;
    else if (arg == "--quick")
      s.quick = true;
    else if (arg == "--inflation" && a + 1 < argc)
      s.inflation = std::atof(argv[++a]);
    else if (arg == "--confidence" && a + 1 < argc)
      s.confidence = std::atof(argv[++a]);
    else if (arg == "--passes" && a + 1 < argc)
      s.passes = std::atoi(argv[++a]);
    else if (arg == "--region" && a + 1 < argc)
      s.region = std::atof(argv[++a]);
    else if (arg == "--max-factor" && a + 1 < argc)
      s.max_factor = std::atof(argv[++a]);
    else if (arg == "--spacing" && a + 1 < argc)
      s.spacing = std::atof(argv[++a]);
    else if (arg == "--shape" && a + 1 < argc)
      s.shape = argv[++a];
    else if (arg == "--select-scale")
      s.select_scale = true;
    else if (arg == "--draws" && a + 1 < argc)
      s.draws = std::max(3, std::atoi(argv[++a]));
    else {
      std::fprintf(stderr,
                   "usage: umbilic_flags [--calibration] [--fractions] [--inflation X] "
                   "[--confidence P] [--draws D] [--quick]\n");
      return 2;
    }
  }
  if (!want_cal && !want_frac)
    want_cal = want_frac = true;
  const RobustCurvatureOptions o = optionsOf(s);
  std::printf("# umbilic_flags: covariance_inflation %.3g, umbilic_confidence %.3g, "
              "flat_confidence %.3g, umbilic_floor %.3g, min component %zu\n",
              o.covariance_inflation,
              o.umbilic_confidence,
              o.flat_confidence,
              o.umbilic_floor,
              o.umbilic_min_component);
  if (want_cal)
    calibration(s);
  if (want_frac) {
    patchFractions(s);
    if (s.shape.empty() && !(s.spacing > 0.0))
      closedShapes(s);
  }
  return 0;
}
