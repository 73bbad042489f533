/// \file locus_test_support.h
/// \brief The helpers the LOCUS tests share: synthetic clouds to PCL, the
/// estimator run and its scores, positions, motion and distance to the true
/// surface, outlier scores, gradient checks against central differences,
/// bit-exact comparisons and permutations (library locus_test_support).
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/point_types.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>
#include <locus/synth/shapes.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/types.h>

#include <Eigen/Core>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace locus_test {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using CurvatureEstimator = locus::RobustCurvatureEstimation<pcl::PointNormal,
                                                            pcl::PointNormal,
                                                            locus::PointCurvature>;

// ---- Clouds --------------------------------------------------------------------

/// The positions and (generated) normals of a synthetic cloud, curvature 0.
Cloud::Ptr toPcl(const locus::synth::SynthCloud& s);

/// A synthetic cloud of `shape`: `points` surface points, noise `noise_h` (in
/// h), exact or PCA normals, a fraction of uniform `outliers` and of `blobs`.
locus::synth::SynthCloud makeSynth(const std::string& shape,
                                   std::size_t points,
                                   double noise_h,
                                   bool exact,
                                   double outliers = 0.0,
                                   std::uint64_t seed = 7,
                                   const std::map<std::string, double>& params = {},
                                   double blobs = 0.0);

/// The positions of a cloud.
std::vector<Eigen::Vector3d> positionsOf(const Cloud& cloud);

/// Each point's xyz and the normal `normal(position)` (a unit vector field).
template <typename NormalField>
Cloud::Ptr
cloudFrom(const std::vector<Eigen::Vector3d>& positions, NormalField normal)
{
  auto cloud = std::make_shared<Cloud>();
  for (const auto& p : positions) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.cast<float>();
    q.getNormalVector3fMap() = normal(p).normalized().template cast<float>();
    q.curvature = 0.f;
    cloud->push_back(q);
  }
  return cloud;
}

/// `0, 1, ..., n - 1` shuffled by std::mt19937(seed) (Fisher-Yates).
std::vector<std::size_t> permutation(std::size_t n, std::uint32_t seed);

// ---- The estimator ---------------------------------------------------------------

/// Runs `est` on the cloud with its own normals.
pcl::PointCloud<locus::PointCurvature> estimate(const Cloud::Ptr& cloud,
                                                CurvatureEstimator& est);

/// The curvature model of the cloud (`passes` 0: the estimator's default).
locus::CurvatureModel::ConstPtr
modelOf(const Cloud::Ptr& cloud, unsigned int threads = 2, int passes = 0);

/// Scores an estimate against the truth; `skip_boundary` leaves out the points
/// the truth marks as rim points and the points the estimator flags boundary.
locus::synth::CurvatureErrors score(const locus::synth::SynthCloud& s,
                                    const pcl::PointCloud<locus::PointCurvature>& out,
                                    bool skip_boundary = true);

/// Scores a curvature model against the truth, leaving out the outliers and
/// the points the model flags boundary (not those the truth marks).
locus::synth::CurvatureErrors score(const locus::synth::SynthCloud& s,
                                    const locus::CurvatureModel& model);

// ---- Positions -----------------------------------------------------------------

/// RMS displacement between two clouds of the same points (same order).
double rmsMotion(const Cloud& a, const Cloud& b);

/// RMS distance of `positions` (one per point of `s`) to the true surface of
/// `s`: all of them (`near_edge` -1), those away from edges (0) or near them (1).
double rmsToSurface(const locus::synth::SynthCloud& s,
                    const std::vector<Eigen::Vector3d>& positions,
                    int near_edge = -1);

// ---- Outliers ------------------------------------------------------------------

/// QUALITY.md's outlier scores when the points of `s` not in `kept` are
/// removed (outliers within 3 sigma + 2 h of the surface count neither way).
locus::synth::OutlierScores outlierScore(const locus::synth::SynthCloud& s,
                                         const pcl::Indices& kept);

// ---- Gradients -----------------------------------------------------------------

/// An analytic gradient against central differences.
struct GradientCheck
{
  bool evaluated{false};    ///< the energy evaluated at the point
  double max_error{0.0};    ///< largest |numeric - analytic| over the checked variables
  double max_gradient{0.0}; ///< largest |analytic| over every variable
  /// max_error relative to max_gradient (infinity when the evaluation failed or
  /// the gradient vanishes).
  double relative() const
  {
    return evaluated && max_gradient > 0.0 ? max_error / max_gradient
                                           : std::numeric_limits<double>::infinity();
  }
};

/// Checks `energy.evaluate(x, cost, gradient)` at `x`, every `stride`-th
/// variable, with central differences of step `step`.
template <typename Energy>
GradientCheck
checkGradient(const Energy& energy,
              const std::vector<double>& x,
              std::size_t stride,
              double step = 1e-6)
{
  GradientCheck c;
  std::vector<double> grad(x.size());
  double e = 0.0;
  if (!energy.evaluate(x.data(), &e, grad.data()))
    return c;
  c.evaluated = true;
  for (double v : grad)
    c.max_gradient = std::max(c.max_gradient, std::abs(v));
  for (std::size_t k = 0; k < x.size(); k += stride) {
    std::vector<double> xp = x, xm = x;
    xp[k] += step;
    xm[k] -= step;
    double ep = 0.0, em = 0.0;
    energy.evaluate(xp.data(), &ep, nullptr);
    energy.evaluate(xm.data(), &em, nullptr);
    c.max_error = std::max(c.max_error, std::abs((ep - em) / (2 * step) - grad[k]));
  }
  return c;
}

/// The energy alone at `x`.
template <typename Energy>
double
energyAt(const Energy& energy, const std::vector<double>& x)
{
  double c = 0.0;
  energy.evaluate(x.data(), &c, nullptr);
  return c;
}

// ---- Options ---------------------------------------------------------------------

/// The message of a rejected option names it: "option NAME = VALUE: must be ...".
inline bool
namesOption(const std::string& message, const std::string& name)
{
  return message.find("option " + name + " =") != std::string::npos;
}

/// One bad value of one option of `Options`: its name (as validate() spells
/// it) and the edit that sets it.
template <typename Options>
struct BadOption
{
  std::string name;
  std::function<void(Options&)> set;
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// The rows of `Options` that set `field` (a member, or a member's member) to
/// each of `values`, named as validate() spells it.
template <typename Options, typename Set, typename Value>
std::vector<BadOption<Options>>
badValues(const std::string& field, Set set, std::initializer_list<Value> values)
{
  std::vector<BadOption<Options>> rows;
  for (const Value& v : values)
    rows.push_back({field, [set, v](Options& o) { set(o, v); }});
  return rows;
}

/// LOCUS_BAD_OPTION(Options, field, value...): badValues() for `o.field`.
#define LOCUS_BAD_OPTION(Options, field, ...) \
  ::locus_test::badValues<Options>(           \
      #field, [](Options& o, const auto& v) { o.field = v; }, {__VA_ARGS__})

/// The tables one after the other.
template <typename Options>
std::vector<BadOption<Options>>
joinBad(std::initializer_list<std::vector<BadOption<Options>>> tables)
{
  std::vector<BadOption<Options>> rows;
  for (const auto& t : tables)
    rows.insert(rows.end(), t.begin(), t.end());
  return rows;
}

/// The rows of the L-BFGS solver's options (max_iterations, the three
/// tolerances, lbfgs_rank), for the stages that run one.
template <typename Options>
std::vector<BadOption<Options>>
badSolverOptions()
{
  return joinBad<Options>({LOCUS_BAD_OPTION(Options, max_iterations, -1),
                           LOCUS_BAD_OPTION(Options, function_tolerance, -1.0, kNaN),
                           LOCUS_BAD_OPTION(Options, gradient_tolerance, -1.0, kNaN),
                           LOCUS_BAD_OPTION(Options, parameter_tolerance, -1.0, kNaN),
                           LOCUS_BAD_OPTION(Options, lbfgs_rank, 0)});
}

/// A stage's report after a run it refused: no success, the message names
/// the option `name`.
template <typename Report>
void
expectRefused(const Report& r, const std::string& name)
{
  EXPECT_FALSE(r.success) << name;
  EXPECT_TRUE(namesOption(r.message, name)) << name << ": " << r.message;
}

/// A stage's report after a run it accepted: success and no message.
template <typename Report>
void
expectAccepted(const Report& r)
{
  EXPECT_TRUE(r.success) << r.message;
  EXPECT_TRUE(r.message.empty()) << r.message;
}

/// A stage at its default options: validate() refuses it without input (and
/// says why), accepts it once `give_input(stage)` has set its input.
template <typename Stage, typename GiveInput>
void
expectDefaultsValidate(Stage& stage, GiveInput give_input)
{
  std::string message;
  EXPECT_FALSE(stage.validate(&message)); // no input yet
  EXPECT_FALSE(message.empty());
  give_input(stage);
  EXPECT_TRUE(stage.validate(&message)) << message;
  EXPECT_TRUE(message.empty()) << message;
}

/// For each row of `table`: a `Stage(arg)` given the bad options and then
/// `give_input(stage)`; validate() refuses it naming the option, then
/// `run_and_check(stage, name)` runs it and checks what the refusal left.
template <typename Stage,
          typename Options,
          typename Arg,
          typename GiveInput,
          typename RunAndCheck>
void
expectRejectsEachBadOption(const std::vector<BadOption<Options>>& table,
                           Arg arg,
                           GiveInput give_input,
                           RunAndCheck run_and_check)
{
  for (const auto& bad : table) {
    Options o;
    bad.set(o);
    Stage stage(arg);
    stage.setOptions(o);
    give_input(stage);
    std::string message;
    EXPECT_FALSE(stage.validate(&message)) << bad.name;
    EXPECT_TRUE(namesOption(message, bad.name)) << bad.name << ": " << message;
    run_and_check(stage, bad.name);
  }
}

// ---- Exact comparisons ---------------------------------------------------------

/// The same bits (NaN equals the same NaN).
bool sameBits(float a, float b);

/// Every field of two PointNormal points, bit for bit.
bool samePoint(const pcl::PointNormal& a, const pcl::PointNormal& b);

/// The estimator's fields of two PointCurvature points, bit for bit.
bool samePoint(const locus::PointCurvature& a, const locus::PointCurvature& b);

} // namespace locus_test
