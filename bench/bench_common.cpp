/// \file bench_common.cpp
/// \brief Clouds, LOCUS/PCL adapters and scoring shared by the benchmarks.
#include "bench_common.h"

#include <locus/common/point_types.h>
#include <locus/features/robust_curvature_estimation.h>

#include <pcl/features/principal_curvatures.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include <Eigen/Eigenvalues>

#include <omp.h>

#include <chrono>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace locus_bench {

namespace {

double
secondsSince(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

locus::synth::CurvatureEstimate
invalidEstimate()
{
  locus::synth::CurvatureEstimate e;
  e.k1 = e.k2 = kNaN;
  e.d1 = Eigen::Vector3d::Constant(kNaN);
  return e;
}

/// First and second derivatives of an MLSResult's height polynomial.
struct PolynomialDerivatives
{
  double z_u{0.0}, z_v{0.0}, z_uu{0.0}, z_uv{0.0}, z_vv{0.0};
};

/// The derivatives of z(u, v) = sum c_j u^a v^b, with PCL's coefficient order
/// (mls.hpp computeMLSSurface: a = 0..order outer, b = 0..order-a inner; for
/// order 2: 1, v, v^2, u, u v, u^2).
PolynomialDerivatives
polynomialDerivatives(const pcl::MLSResult& r, double u, double v)
{
  auto power = [](double x, int n) { return n < 0 ? 0.0 : std::pow(x, n); };
  PolynomialDerivatives d;
  int j = 0;
  for (int a = 0; a <= r.order; ++a)
    for (int b = 0; b <= r.order - a; ++b, ++j) {
      const double c = r.c_vec[j];
      d.z_u += c * a * power(u, a - 1) * power(v, b);
      d.z_v += c * b * power(u, a) * power(v, b - 1);
      d.z_uu += c * a * (a - 1) * power(u, a - 2) * power(v, b);
      d.z_uv += c * a * b * power(u, a - 1) * power(v, b - 1);
      d.z_vv += c * b * (b - 1) * power(u, a) * power(v, b - 2);
    }
  return d;
}

} // namespace

int
defaultThreads()
{
  return omp_get_max_threads();
}

std::string
noiseLabel(double noise_h)
{
  if (noise_h == 0.0)
    return "0";
  std::ostringstream s;
  s << noise_h << "h";
  return s.str();
}

BenchCloud
makeBenchCloud(const std::string& shape,
               std::size_t points,
               double noise_h,
               bool exact_normals,
               double outlier_fraction,
               std::uint64_t seed,
               int pca_k)
{
  std::string error;
  const auto s = locus::synth::makeShape(shape, {}, &error);
  if (!s)
    throw std::runtime_error("unknown shape " + shape + ": " + error);
  locus::synth::GeneratorOptions o;
  o.points = points;
  o.noise = noise_h;
  o.noise_unit = locus::synth::LengthUnit::Spacing;
  o.normals =
      exact_normals ? locus::synth::NormalMode::Exact : locus::synth::NormalMode::Pca;
  o.pca_k = pca_k;
  o.outlier_fraction = outlier_fraction;
  o.seed = seed;

  BenchCloud c;
  c.synth = locus::synth::generate(*s, o);
  c.noise_h = noise_h;
  c.exact_normals = exact_normals;
  c.outlier_fraction = outlier_fraction;
  c.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  c.cloud->reserve(c.synth.points.size());
  for (const auto& p : c.synth.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.curvature = 0.f;
    c.cloud->push_back(q);
    c.truth.push_back(p.truth);
    c.mask.push_back(!p.outlier && !p.truth.boundary);
  }
  return c;
}

locus::synth::CurvatureErrors
score(const BenchCloud& c, const MethodOutput& out)
{
  return locus::synth::curvatureErrors(c.truth, out.estimate, c.mask);
}

// ---------------------------------------------------------------------------
// LOCUS

MethodOutput
runLocus(const BenchCloud& c, const LocusConfig& config, int threads)
{
  locus::RobustCurvatureEstimation<pcl::PointNormal,
                                   pcl::PointNormal,
                                   locus::PointCurvature>
      est(static_cast<unsigned int>(threads));
  est.setOptions(config.options);
  if (config.passes > 0)
    est.setPasses(config.passes);
  pcl::PointCloud<locus::PointCurvature> result;
  const auto start = std::chrono::steady_clock::now();
  est.setInputCloud(c.cloud);
  est.setInputNormals(c.cloud);
  est.compute(result);
  MethodOutput out;
  out.seconds = secondsSince(start);
  out.threads = static_cast<int>(est.getNumberOfThreads());
  if (const auto model = est.getModel()) {
    double iterations = 0.0, region = 0.0;
    std::size_t estimated = 0;
    for (std::size_t i = 0; i < model->size(); ++i)
      if ((*model)[i].estimated()) {
        iterations += (*model)[i].iterations;
        region += static_cast<double>(model->regionIndices(i).size());
        ++estimated;
      }
    if (estimated) {
      out.mean_iterations = iterations / static_cast<double>(estimated);
      out.mean_region = region / static_cast<double>(estimated);
    }
  }
  out.estimate.reserve(result.size());
  for (const auto& p : result) {
    locus::synth::CurvatureEstimate e;
    e.k1 = p.k1;
    e.k2 = p.k2;
    e.d1 = p.getD1Vector3fMap().cast<double>();
    out.estimate.push_back(e);
  }
  return out;
}

// ---------------------------------------------------------------------------
// PCL PrincipalCurvaturesEstimation

MethodOutput
runPclPrincipalCurvatures(const BenchCloud& c, int k, double radius)
{
  pcl::PrincipalCurvaturesEstimation<pcl::PointNormal,
                                     pcl::PointNormal,
                                     pcl::PrincipalCurvatures>
      est;
  pcl::PointCloud<pcl::PrincipalCurvatures> result;
  const auto start = std::chrono::steady_clock::now();
  est.setInputCloud(c.cloud);
  est.setInputNormals(c.cloud);
  est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
  if (k > 0)
    est.setKSearch(k);
  else
    est.setRadiusSearch(radius);
  est.compute(result);
  MethodOutput out;
  out.seconds = secondsSince(start);
  out.threads = 1;
  out.estimate.reserve(result.size());
  for (const auto& p : result) {
    const Eigen::Vector3d d(
        p.principal_curvature_x, p.principal_curvature_y, p.principal_curvature_z);
    if (!std::isfinite(p.pc1) || !std::isfinite(p.pc2) || !d.allFinite()) {
      out.estimate.push_back(invalidEstimate());
      continue;
    }
    locus::synth::CurvatureEstimate e;
    e.k1 = p.pc1;
    e.k2 = p.pc2;
    e.d1 = d;
    out.estimate.push_back(e);
  }
  return out;
}

// ---------------------------------------------------------------------------
// PCL MovingLeastSquares
//
// MLSResult (PCL 1.13, surface/impl/mls.hpp computeMLSSurface): a PCA plane
// with normal `plane_normal` (eigen33's smallest eigenvector: its sign is
// arbitrary), origin `mean` = the query point projected on that plane, axes
// u_axis, v_axis, and a height polynomial w = z(u, v) along plane_normal.
// calculatePrincipalCurvatures(u, v) returns H +- sqrt(H^2 - K) of that graph,
// ordered by increasing magnitude: the eigenvalues of the Weingarten map
// W = I^-1 II with II taken against the graph normal +plane_normal. A graph
// bending towards +plane_normal (z_uu > 0) has positive values, which is
// -dN/dp for that normal: in LOCUS's convention (dN = S dp) with the normal
// n = s plane_normal, s = sign(plane_normal . cloud normal), the curvatures are
// k = -s * lambda. The sphere check of --selftest confirms the sign.
// Directions: PCL returns values only, so d1 is derived here from the same
// polynomial: the generalised eigenvectors of II x = lambda I x in the (u, v)
// parameters, mapped to 3D by x_u = u_axis + z_u plane_normal and
// x_v = v_axis + z_v plane_normal. The eigenvalues of that problem are checked
// against calculatePrincipalCurvatures (MlsCheck).

MethodOutput
runPclMls(const BenchCloud& c, double radius, int threads, MlsCheck* check)
{
  pcl::MovingLeastSquares<pcl::PointNormal, pcl::PointNormal> mls;
  pcl::PointCloud<pcl::PointNormal> projected;
  MethodOutput out;
  const auto start = std::chrono::steady_clock::now();
  mls.setInputCloud(c.cloud);
  mls.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
  mls.setSearchRadius(radius);
  mls.setPolynomialOrder(2);
  mls.setComputeNormals(true);
  mls.setCacheMLSResults(true);
  mls.setProjectionMethod(pcl::MLSResult::SIMPLE);
  mls.setUpsamplingMethod(
      pcl::MovingLeastSquares<pcl::PointNormal, pcl::PointNormal>::NONE);
  mls.setNumberOfThreads(static_cast<unsigned int>(threads));
  mls.process(projected);
  // With caching and no upsampling the results are aligned with the input
  // indices (mls.h: getMLSResults), one per input point.
  const auto& results = mls.getMLSResults();
  if (results.size() != c.cloud->size())
    throw std::runtime_error("MLS: expected one MLSResult per input point");
  out.estimate.assign(results.size(), invalidEstimate());
  double mismatch = 0.0;
  std::size_t checked = 0;
  std::size_t fallbacks = 0;
  const int n = static_cast<int>(results.size());
#pragma omp parallel for schedule(static) num_threads(threads)                     \
    reduction(max : mismatch) reduction(+ : checked, fallbacks)
  for (int i = 0; i < n; ++i) {
    const pcl::MLSResult& r = results[static_cast<std::size_t>(i)];
    const int nr_coeff = (r.order + 1) * (r.order + 2) / 2;
    if (!r.valid || r.order < 2 || r.c_vec.size() < nr_coeff || !r.c_vec.allFinite())
      continue; // too few neighbours for the polynomial: no curvature
    // MLSResult::getMLSCoordinates, spelled out (its inline definition lives
    // in PCL's impl header, which this file does not instantiate).
    const Eigen::Vector3d delta = r.query_point - r.mean;
    const double u = delta.dot(r.u_axis);
    const double v = delta.dot(r.v_axis);
    const Eigen::Vector2f k = r.calculatePrincipalCurvatures(u, v);
    const Eigen::Vector3d normal =
        (*c.cloud)[static_cast<std::size_t>(i)].getNormalVector3fMap().cast<double>();
    const double s = r.plane_normal.dot(normal) < 0.0 ? -1.0 : 1.0;

    const PolynomialDerivatives d = polynomialDerivatives(r, u, v);
    Eigen::Matrix2d first;
    first << 1.0 + d.z_u * d.z_u, d.z_u * d.z_v, d.z_u * d.z_v, 1.0 + d.z_v * d.z_v;
    Eigen::Matrix2d second;
    second << d.z_uu, d.z_uv, d.z_uv, d.z_vv;
    second /= std::sqrt(1.0 + d.z_u * d.z_u + d.z_v * d.z_v);
    const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> es(second, first);
    if (es.info() != Eigen::Success)
      continue;
    // Eigenvalues ascending. LOCUS k = -s lambda: k1 comes from the smallest
    // lambda when s = +1, from the largest when s = -1.
    const int i1 = s > 0.0 ? 0 : 1;
    const Eigen::Vector2d x = es.eigenvectors().col(i1);
    const Eigen::Vector3d xu = r.u_axis + d.z_u * r.plane_normal;
    const Eigen::Vector3d xv = r.v_axis + d.z_v * r.plane_normal;
    const Eigen::Vector3d d1 = (x[0] * xu + x[1] * xv).normalized();

    double la = -s * es.eigenvalues()[0];
    double lb = -s * es.eigenvalues()[1];
    if (la < lb)
      std::swap(la, lb);
    double ka = -s * static_cast<double>(k[0]);
    double kb = -s * static_cast<double>(k[1]);
    if (ka < kb)
      std::swap(ka, kb);
    if (std::isfinite(ka) && std::isfinite(kb)) {
      // PCL's values against the eigenvalues of the same polynomial.
      const double scale = std::max({1.0, std::abs(la), std::abs(lb)});
      mismatch =
          std::max(mismatch, std::max(std::abs(la - ka), std::abs(lb - kb)) / scale);
      ++checked;
    } else {
      // PCL takes sqrt(H^2 - K) without clamping: at (near-)umbilic points
      // rounding makes it NaN. Its intended values are the eigenvalues.
      ka = la;
      kb = lb;
      ++fallbacks;
    }
    locus::synth::CurvatureEstimate e;
    e.k1 = ka;
    e.k2 = kb;
    e.d1 = d1;
    out.estimate[static_cast<std::size_t>(i)] = e;
  }
  out.seconds = secondsSince(start);
  out.threads = threads;
  if (check) {
    check->max_value_mismatch = mismatch;
    check->checked = checked;
    check->nan_fallbacks = fallbacks;
  }
  return out;
}

} // namespace locus_bench
