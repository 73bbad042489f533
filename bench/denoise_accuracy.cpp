// denoise_accuracy: NormalDrivenDenoising against PCL MovingLeastSquares
// (order 2, the best radius of a sweep, once for the overall error and once
// for the error near sharp edges), on the same clouds in one run: RMS distance
// to the true surface before and after, overall, near the sharp edges and away
// from them; seconds. Built as denoise_accuracy_cgal (LOCUS_BENCH_HAVE_CGAL)
// it also has CGAL jet_smooth_point_set and bilateral_smooth_point_set rows,
// best of a sweep in the same way. See bench/README.md.
#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/normal_driven_denoising.h>
#include <locus/io/cloud_io.h>
#include <locus/synth/generator.h>
#include <locus/synth/mesh_shape.h>
#include <locus/synth/metrics.h>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#ifdef LOCUS_BENCH_HAVE_CGAL
#include "cgal_smoothing.h"
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace {

/// The noise seed (--seed).
std::uint64_t g_seed = 7;

constexpr double kPi = 3.14159265358979323846;

// ---- Datasets ----------------------------------------------------------------

struct Dataset
{
  std::string label;
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud; // noisy positions, PCA normals
  std::vector<bool> near_edge;                  // empty: no sharp edges
  std::vector<bool> on_edge;                    // empty: not known
  std::vector<double> edge_angle;               // turning angle at on-edge points
  std::function<double(const Eigen::Vector3d&)> distance;
  double h{0.0};
  /// Per point, the true normals (a vertex on a mesh edge has one per adjacent
  /// face; the error of an estimate is the angle to the nearest of them).
  std::vector<std::vector<Eigen::Vector3d>> truth_normals;
};

/// Angle (degrees) of `n` to the nearest true normal of point `i`.
double
normalError(const Dataset& d, std::size_t i, const Eigen::Vector3d& n)
{
  double best = 180.0;
  if (!n.allFinite() || n.norm() < 1e-12)
    return best;
  for (const auto& t : d.truth_normals[i])
    best = std::min(
        best, std::acos(std::clamp(n.normalized().dot(t), -1.0, 1.0)) * 180.0 / kPi);
  return best;
}

/// Median and 90th percentile of the normal errors near edges and away.
std::string
normalErrorSummary(const Dataset& d, const pcl::PointCloud<pcl::PointNormal>& cloud)
{
  std::vector<double> near, away;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double e = normalError(d, i, cloud[i].getNormalVector3fMap().cast<double>());
    (!d.near_edge.empty() && d.near_edge[i] ? near : away).push_back(e);
  }
  auto q = [](std::vector<double> v, double f) -> double {
    if (v.empty())
      return NAN;
    const auto k = v.begin() + static_cast<std::ptrdiff_t>(f * (v.size() - 1));
    std::nth_element(v.begin(), k, v.end());
    return *k;
  };
  char buf[160];
  std::snprintf(buf,
                sizeof buf,
                "normal error deg near edges median %.2f p90 %.2f; away median %.2f "
                "p90 %.2f",
                q(near, 0.5),
                q(near, 0.9),
                q(away, 0.5),
                q(away, 0.9));
  std::string text = buf;
  if (d.near_edge.empty())
    return text;
  // Near the edges, by normal error: the share of points, their RMS distance.
  const double limits[] = {5.0, 15.0, 30.0, 180.1};
  double sum[4] = {0, 0, 0, 0};
  std::size_t count[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!d.near_edge[i])
      continue;
    const double e = normalError(d, i, cloud[i].getNormalVector3fMap().cast<double>());
    const Eigen::Vector3d p = cloud[i].getVector3fMap().cast<double>();
    const double dist = p.allFinite() ? d.distance(p) : 0.0;
    std::size_t b = 0;
    while (e >= limits[b])
      ++b;
    sum[b] += dist * dist;
    ++count[b];
  }
  text += "; near edges by normal error (<5, <15, <30, more deg):";
  for (int b = 0; b < 4; ++b) {
    std::snprintf(buf,
                  sizeof buf,
                  " %zu pts rms %.5f;",
                  count[b],
                  count[b] ? std::sqrt(sum[b] / static_cast<double>(count[b])) : 0.0);
    text += buf;
  }
  return text;
}

struct Errors
{
  double all{0.0}, near{NAN}, away{NAN};
  std::size_t scored{0};
  double on{NAN};   // the clean point on a sharp edge (fandisk: within 0.05 h)
  double ring{NAN}; // near an edge but not on one
};

/// RMS distances of `cloud` to the truth; `index[k]` the input point of output
/// point `k` (empty: the identity).
Errors
errorsOf(const Dataset& d,
         const pcl::PointCloud<pcl::PointNormal>& cloud,
         const std::vector<int>& index = {})
{
  const std::size_t n = cloud.size();
  std::vector<double> dist(n);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::ptrdiff_t k = 0; k < static_cast<std::ptrdiff_t>(n); ++k) {
    const auto u = static_cast<std::size_t>(k);
    const Eigen::Vector3d p = cloud[u].getVector3fMap().cast<double>();
    dist[u] = p.allFinite() ? d.distance(p) : NAN;
  }
  double s_all = 0, s_near = 0, s_away = 0, s_on = 0;
  std::size_t n_all = 0, n_near = 0, n_away = 0, n_on = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(dist[k]))
      continue;
    const double e = dist[k] * dist[k];
    s_all += e;
    ++n_all;
    if (d.near_edge.empty())
      continue;
    const std::size_t i = index.empty() ? k : static_cast<std::size_t>(index[k]);
    if (!d.on_edge.empty() && d.on_edge[i]) {
      s_on += e;
      ++n_on;
    }
    if (d.near_edge[i]) {
      s_near += e;
      ++n_near;
    } else {
      s_away += e;
      ++n_away;
    }
  }
  Errors r;
  r.scored = n_all;
  r.all = std::sqrt(s_all / static_cast<double>(std::max<std::size_t>(n_all, 1)));
  if (n_near)
    r.near = std::sqrt(s_near / static_cast<double>(n_near));
  if (n_away)
    r.away = std::sqrt(s_away / static_cast<double>(n_away));
  if (n_on)
    r.on = std::sqrt(s_on / static_cast<double>(n_on));
  if (n_near > n_on)
    r.ring = std::sqrt((s_near - s_on) / static_cast<double>(n_near - n_on));
  return r;
}

/// The generator's options of every sampled dataset: PCA normals (k = 16)
/// oriented by the truth, seed --seed.
locus::synth::GeneratorOptions
samplingOptions(std::size_t points,
                double noise,
                locus::synth::LengthUnit unit,
                double density_variation)
{
  locus::synth::GeneratorOptions o;
  o.points = points;
  o.noise = noise;
  o.noise_unit = unit;
  o.normals = locus::synth::NormalMode::Pca;
  o.pca_k = 16;
  o.seed = g_seed;
  o.density_variation = density_variation;
  return o;
}

/// The dataset of a sampled cloud: positions and normals, the truth's
/// near-edge flags and normals, the distance to `shape`.
Dataset
datasetOf(const locus::synth::SynthCloud& s, locus::synth::Shape::ConstPtr shape)
{
  Dataset d;
  d.h = s.spacing;
  d.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  bool edges = false;
  for (const auto& p : s.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.curvature = 0.f;
    d.cloud->push_back(q);
    d.near_edge.push_back(p.truth.near_edge);
    d.truth_normals.push_back({p.truth.normal});
    edges = edges || p.truth.near_edge;
  }
  if (!edges)
    d.near_edge.clear();
  d.distance = [shape](const Eigen::Vector3d& p) { return shape->distance(p); };
  return d;
}

/// "uniform" or "density 4x" (density_variation 3: growing along x).
std::string
samplingName(double density_variation)
{
  if (density_variation <= 0.0)
    return "uniform";
  char buf[32];
  std::snprintf(buf, sizeof buf, "density %.0fx", 1.0 + density_variation);
  return buf;
}

/// The mesh `path` sampled by area (`points`, noise `noise_h` h, PCA
/// normals), near edges within 2 h of a sharp edge (dihedral angle above 30
/// degrees), the truth the distance to its triangles.
Dataset
meshSampling(const std::string& path,
             const std::string& name,
             std::size_t points,
             double noise_h,
             double density_variation)
{
  std::string error;
  const auto shape =
      locus::synth::readMeshShape(path, locus::synth::MeshShapeOptions(), &error);
  if (!shape) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::exit(1);
  }
  const auto o = samplingOptions(
      points, noise_h, locus::synth::LengthUnit::Spacing, density_variation);
  Dataset d = datasetOf(locus::synth::generateMeshCloud(*shape, o), shape);
  std::size_t near = 0;
  for (bool b : d.near_edge)
    near += b;
  char buf[160];
  std::snprintf(buf,
                sizeof buf,
                "%s %s %zuk, noise %.2f h (%zu near-edge points)",
                name.c_str(),
                samplingName(density_variation).c_str(),
                points / 1000,
                noise_h,
                near);
  d.label = buf;
  return d;
}

Dataset
synthetic(const std::string& shape_name,
          std::size_t points,
          double noise,
          locus::synth::LengthUnit unit,
          double density_variation = 0.0)
{
  locus::synth::Shape::ConstPtr shape = locus::synth::makeShape(shape_name, {});
  const locus::synth::SynthCloud s = locus::synth::generate(
      *shape, samplingOptions(points, noise, unit, density_variation));
  Dataset d = datasetOf(s, shape);
  const std::string sampling =
      density_variation > 0.0 ? " " + samplingName(density_variation) : "";
  char buf[128];
  if (unit == locus::synth::LengthUnit::Diagonal)
    std::snprintf(buf,
                  sizeof buf,
                  "%s%s %zuk, noise %.1f%% diag",
                  shape_name.c_str(),
                  sampling.c_str(),
                  points / 1000,
                  100 * noise);
  else
    std::snprintf(buf,
                  sizeof buf,
                  "%s%s %zuk, noise %.2f h",
                  shape_name.c_str(),
                  sampling.c_str(),
                  points / 1000,
                  noise);
  d.label = buf;
  return d;
}

/// The fandisk's vertices with Gaussian noise of `noise_h` h per coordinate
/// (seed 7 or --seed), PCA normals (k = 16) oriented by the mesh's vertex normals; the
/// truth is the distance to the mesh's triangles; "near a sharp edge": the
/// clean vertex within 2 h of a mesh edge whose dihedral angle exceeds 30
/// degrees.
Dataset
fandisk(const std::string& path, double noise_h)
{
  std::string error;
  const std::shared_ptr<const locus::synth::MeshShape> mesh =
      locus::synth::readMeshShape(path, locus::synth::MeshShapeOptions(), &error);
  if (!mesh) {
    std::fprintf(stderr, "%s\n", error.c_str());
    std::exit(1);
  }
  const std::vector<Eigen::Vector3d>& v = mesh->mesh().vertices;
  const auto& f = mesh->mesh().faces;
  const std::vector<Eigen::Vector3d>& fn = mesh->faceNormals();
  const double h = locus::synth::meanNearestNeighbourDistance(v);

  // Vertex normals (area weighted) orient the PCA normals; a vertex's true
  // normals are those of its faces.
  Dataset d;
  d.h = h;
  std::vector<Eigen::Vector3d> vn(v.size(), Eigen::Vector3d::Zero());
  d.truth_normals.resize(v.size());
  for (std::size_t t = 0; t < f.size(); ++t) {
    const Eigen::Vector3d c = (v[f[t][1]] - v[f[t][0]]).cross(v[f[t][2]] - v[f[t][0]]);
    for (std::uint32_t k : f[t]) {
      vn[k] += c;
      d.truth_normals[k].push_back(fn[t]);
    }
  }
  d.near_edge.assign(v.size(), false);
  d.on_edge.assign(v.size(), false);
  d.edge_angle.assign(v.size(), 0.0);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double dist = mesh->sharpEdgeDistance(v[i]);
    d.near_edge[i] = dist < 2.0 * h;
    d.on_edge[i] = dist < 0.05 * h;
    if (d.on_edge[i])
      d.edge_angle[i] = mesh->sharpEdgeAngle(v[i]);
  }

  std::mt19937_64 rng(g_seed);
  std::normal_distribution<double> g(0.0, noise_h * h);
  d.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (const auto& p : v) {
    pcl::PointNormal q;
    const double dx = g(rng), dy = g(rng), dz = g(rng);
    q.getVector3fMap() = (p + Eigen::Vector3d(dx, dy, dz)).cast<float>();
    q.curvature = 0.f;
    d.cloud->push_back(q);
  }
  pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> ne;
  ne.setInputCloud(d.cloud);
  ne.setKSearch(16);
  pcl::PointCloud<pcl::PointNormal> normals;
  ne.compute(normals);
  for (std::size_t i = 0; i < v.size(); ++i) {
    Eigen::Vector3f nrm = normals[i].getNormalVector3fMap();
    if (nrm.cast<double>().dot(vn[i]) < 0)
      nrm = -nrm;
    (*d.cloud)[i].getNormalVector3fMap() = nrm;
  }
  d.distance = [mesh](const Eigen::Vector3d& p) { return mesh->distance(p); };
  std::size_t near = 0;
  for (bool b : d.near_edge)
    near += b;
  char buf[160];
  std::snprintf(buf,
                sizeof buf,
                "fandisk %zu, noise %.2f h (%zu sharp edges, %zu near-edge points)",
                v.size(),
                noise_h,
                mesh->sharpEdges(),
                near);
  d.label = buf;
  return d;
}

// ---- Methods -----------------------------------------------------------------

struct Row
{
  std::string method, params;
  Errors e;
  double seconds{0.0};
};

template <typename F>
double
timed(F&& fn)
{
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// `key=value` settings of NormalDrivenDenoising (for experiments; the table
/// rows use the defaults unless --set is given).
bool
applySetting(locus::NormalDrivenDenoising<pcl::PointNormal>& d,
             const std::string& kv,
             double h)
{
  const auto eq = kv.find('=');
  if (eq == std::string::npos)
    return false;
  const std::string k = kv.substr(0, eq);
  const double x = std::atof(kv.c_str() + eq + 1);
  locus::NormalDenoisingOptions o = d.getOptions();
  if (k == "epsilon")
    o.epsilon = x;
  else if (k == "area")
    o.degenerate_area = x;
  else if (k == "min_angle")
    o.min_angle = x;
  else if (k == "max_angle")
    o.max_angle = x;
  else if (k == "iterations")
    o.max_iterations = static_cast<int>(x);
  else if (k == "rank")
    o.lbfgs_rank = static_cast<int>(x);
  else if (k == "outer")
    o.outer_iterations = static_cast<int>(x);
  else if (k == "fit_weights")
    o.use_fit_weights = x != 0;
  else if (k == "gate")
    o.normal_gate = x;
  else if (k == "crease")
    o.crease_targets = x != 0;
  else if (k == "gate_fit")
    o.crease_options.gate = x;
  else if (k == "margin")
    o.crease_options.margin = x;
  else if (k == "rounds")
    o.crease_options.rounds = static_cast<int>(x);
  else if (k == "anchor")
    o.crease_options.anchor = x != 0;
  else if (k == "noise_h")
    o.noise_scale = x * h; // in units of the dataset's h
  else if (k == "noise_k")
    o.noise_neighbours = static_cast<int>(x);
  else if (k == "transport")
    o.transport_targets = x != 0;
  else if (k == "two_face")
    o.crease_options.two_face = x != 0;
  else if (k == "input_cand")
    o.crease_options.input_candidates = x != 0;
  else if (k == "points")
    o.crease_options.points = static_cast<int>(x);
  else if (k == "points_noise")
    o.crease_options.points_noise = x;
  else if (k == "refine_scale")
    o.crease_options.refine_scale = x;
  else if (k == "wedge_band")
    o.crease_options.wedge_band = x;
  else if (k == "wedge_share")
    o.crease_options.wedge_share = x;
  else if (k == "fan_points")
    o.crease_options.fan_points = static_cast<int>(x);
  else if (k == "fan_grows")
    o.crease_options.fan_grows = x != 0;
  else if (k == "fan_max")
    o.crease_options.fan_points_max = static_cast<int>(x);
  else if (k == "qgate")
    o.crease_options.quadric_gate = x;
  else if (k == "zones")
    o.crease_options.zones = x != 0;
  else if (k == "zone_support")
    o.crease_options.zone_support = static_cast<int>(x);
  else if (k == "zone_angle")
    o.crease_options.zone_angle = x;
  else if (k == "line_share")
    o.crease_options.line_share = x;
  else if (k == "line_band")
    o.crease_options.line_band = x;
  else if (k == "zone_hops")
    o.crease_options.zone_hops = static_cast<int>(x);
  else if (k == "zone_margin")
    o.crease_options.zone_margin = x;
  else if (k == "snap_reach")
    o.crease_options.snap_reach = x;
  else if (k == "snap_limit")
    o.crease_options.snap_limit = x;
  else if (k == "snap")
    o.crease_options.snap = x != 0;
  else if (k == "wedge")
    o.crease_options.wedge = x != 0;
  else if (k == "refine")
    o.crease_options.refine = x != 0;
  else if (k == "support")
    o.crease_options.support_scales = x;
  else if (k == "passes")
    o.curvature_options.passes = static_cast<int>(x);
  else if (k == "motion")
    o.motion = x == 1   ? locus::DenoisingMotion::AlongNormal
               : x == 2 ? locus::DenoisingMotion::Bounded
                        : locus::DenoisingMotion::Free;
  else if (k == "tbound")
    o.tangent_bound = x;
  else if (k == "nbound")
    o.normal_bound = x;
  else
    return false;
  d.setOptions(o);
  return true;
}

Row
runLocus(const Dataset& d, const std::vector<std::string>& settings, bool diagnose)
{
  locus::NormalDrivenDenoising<pcl::PointNormal> f(0);
  std::string params = "defaults";
  bool oracle = false;
  for (const auto& s : settings) {
    if (s == "oracle=1") {
      // Diagnostic: the true normals as the corrected normals (one solve).
      oracle = true;
      params = params == "defaults" ? s : params + " " + s;
      continue;
    }
    if (!applySetting(f, s, d.h)) {
      std::fprintf(stderr, "unknown setting %s\n", s.c_str());
      std::exit(2);
    }
    params = params == "defaults" ? s : params + " " + s;
  }
  f.setInputCloud(d.cloud);
  if (oracle) {
    locus::RobustCurvatureEstimation<pcl::PointNormal,
                                     pcl::PointNormal,
                                     pcl::PrincipalCurvatures>
        est(0);
    est.setPasses(f.getOptions().curvature_options.passes);
    est.setInputCloud(d.cloud);
    est.setInputNormals(d.cloud);
    pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
    est.compute(curvatures);
    auto model = std::make_shared<locus::CurvatureModel>(*est.getModel());
    for (std::size_t i = 0; i < model->size(); ++i) {
      auto& rec = model->record(i);
      const Eigen::Vector3d own = rec.corrected_normal.cast<double>();
      Eigen::Vector3d best = d.truth_normals[i].front();
      for (const auto& t : d.truth_normals[i])
        if (own.allFinite() && t.dot(own) > best.dot(own))
          best = t;
      rec.corrected_normal = best.cast<float>();
    }
    f.setCurvatureModel(model);
    f.setOuterIterations(1);
  }
  pcl::PointCloud<pcl::PointNormal> out;
  const double t = timed([&] { f.filter(out); });
  if (diagnose && !d.on_edge.empty()) {
    // On-edge points split by whether the filter made them edge points.
    const auto& mask = f.getEdgePointMask();
    double s[4] = {0, 0, 0, 0};
    std::size_t c[4] = {0, 0, 0, 0};
    std::vector<double> ang[4];
    for (std::size_t i = 0; i < out.size() && i < mask.size(); ++i) {
      if (!d.near_edge[i])
        continue;
      const Eigen::Vector3d p = out[i].getVector3fMap().cast<double>();
      const double e = d.distance(p);
      const std::size_t b = (d.on_edge[i] ? 0 : 2) + (mask[i] ? 0 : 1);
      s[b] += e * e;
      ++c[b];
      ang[b].push_back(normalError(d, i, out[i].getNormalVector3fMap().cast<double>()));
    }
    {
      // Away from the sharp edges: the edge points and the others.
      double sa[2] = {0, 0}, sa0[2] = {0, 0};
      std::size_t ca[2] = {0, 0};
      for (std::size_t i = 0; i < out.size() && i < mask.size(); ++i) {
        if (d.near_edge[i])
          continue;
        const double e = d.distance(out[i].getVector3fMap().cast<double>());
        const double e0 = d.distance((*d.cloud)[i].getVector3fMap().cast<double>());
        sa[mask[i] ? 0 : 1] += e * e;
        sa0[mask[i] ? 0 : 1] += e0 * e0;
        ++ca[mask[i] ? 0 : 1];
      }
      std::fprintf(
          stderr,
          "  away from edges: %zu edge points rms %.5f (input %.5f), %zu others "
          "rms %.5f (input %.5f)\n",
          ca[0],
          ca[0] ? std::sqrt(sa[0] / ca[0]) : 0.0,
          ca[0] ? std::sqrt(sa0[0] / ca[0]) : 0.0,
          ca[1],
          ca[1] ? std::sqrt(sa[1] / ca[1]) : 0.0,
          ca[1] ? std::sqrt(sa0[1] / ca[1]) : 0.0);
    }
    for (int b = 0; b < 4; ++b) {
      std::sort(ang[b].begin(), ang[b].end());
      if (!ang[b].empty())
        std::fprintf(stderr,
                     "  class %d normal error p25 %.1f p50 %.1f p75 %.1f p90 %.1f\n",
                     b,
                     ang[b][ang[b].size() / 4],
                     ang[b][ang[b].size() / 2],
                     ang[b][3 * ang[b].size() / 4],
                     ang[b][9 * ang[b].size() / 10]);
    }
    auto rms = [&](int b) {
      return c[b] ? std::sqrt(s[b] / static_cast<double>(c[b])) : 0.0;
    };
    std::fprintf(stderr,
                 "[%s] noise scale %.3f h; on an edge: %zu edge points rms %.5f, %zu "
                 "others rms %.5f; near but off: %zu edge points rms %.5f, %zu others "
                 "rms %.5f\n",
                 params.c_str(),
                 f.getReport().noise_scale / d.h,
                 c[0],
                 rms(0),
                 c[1],
                 rms(1),
                 c[2],
                 rms(2),
                 c[3],
                 rms(3));
  }
  if (diagnose && !d.edge_angle.empty()) {
    const double lim[] = {45, 75, 105, 181};
    double s[4] = {0, 0, 0, 0}, s0[4] = {0, 0, 0, 0};
    std::size_t c[4] = {0, 0, 0, 0};
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (!d.on_edge[i])
        continue;
      std::size_t b = 0;
      while (d.edge_angle[i] >= lim[b])
        ++b;
      const double e = d.distance(out[i].getVector3fMap().cast<double>());
      const double e0 = d.distance((*d.cloud)[i].getVector3fMap().cast<double>());
      s[b] += e * e;
      s0[b] += e0 * e0;
      ++c[b];
    }
    std::fprintf(stderr,
                 "[%s] on an edge by turning angle (<45, <75, <105, more):",
                 params.c_str());
    for (int b = 0; b < 4; ++b)
      std::fprintf(stderr,
                   " %zu pts %.5f (input %.5f);",
                   c[b],
                   c[b] ? std::sqrt(s[b] / c[b]) : 0.0,
                   c[b] ? std::sqrt(s0[b] / c[b]) : 0.0);
    std::fprintf(stderr, "\n");
  }
  if (diagnose) {
    // The largest displacement from the input (tangential to the true surface
    // where it is smooth) and how many points moved more than one spacing (the
    // issue's drift bound).
    double max_move = 0.0;
    std::size_t over = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      Eigen::Vector3d m3 =
          (out[i].getVector3fMap() - (*d.cloud)[i].getVector3fMap()).cast<double>();
      if (!d.truth_normals[i].empty() && d.truth_normals[i].size() == 1)
        m3 -= m3.dot(d.truth_normals[i].front()) * d.truth_normals[i].front();
      const double m = m3.norm() / d.h;
      max_move = std::max(max_move, m);
      over += m > 1.0;
    }
    std::fprintf(stderr,
                 "[%s] retargeted %zu, edge points %zu, zone points %zu, noise scale "
                 "%.3f h, largest "
                 "tangential move %.2f h, %zu points over 1 h\n",
                 params.c_str(),
                 f.getReport().retargeted,
                 f.getReport().edge_points,
                 f.getReport().zone_points,
                 f.getReport().noise_scale / d.h,
                 max_move,
                 over);
  }
  if (diagnose)
    std::fprintf(stderr,
                 "[%s] input: %s\n[%s] targets: %s\n",
                 params.c_str(),
                 normalErrorSummary(d, *d.cloud).c_str(),
                 params.c_str(),
                 normalErrorSummary(d, out).c_str());
  return {"LOCUS NormalDrivenDenoising", params, errorsOf(d, out), t};
}

Row
runMls(const Dataset& d, double radius_h)
{
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : d.cloud->points) {
    pcl::PointXYZ q;
    q.getVector3fMap() = p.getVector3fMap();
    xyz->push_back(q);
  }
  pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
  mls.setInputCloud(xyz);
  mls.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  mls.setPolynomialOrder(2);
  mls.setSearchRadius(radius_h * d.h);
  mls.setComputeNormals(true);
  mls.setNumberOfThreads(0);
  pcl::PointCloud<pcl::PointNormal> out;
  const double t = timed([&] { mls.process(out); });
  std::vector<int> index;
  for (auto i : mls.getCorrespondingIndices()->indices)
    index.push_back(static_cast<int>(i));
  if (index.size() != out.size())
    index.clear();
  char p[64];
  std::snprintf(p, sizeof p, "r %.0f h", radius_h);
  Row r{"PCL MovingLeastSquares", p, errorsOf(d, out, index), t};
  if (out.size() != d.cloud->size()) {
    char extra[64];
    std::snprintf(
        extra, sizeof extra, " (%zu of %zu points)", out.size(), d.cloud->size());
    r.params += extra;
  }
  return r;
}

#ifdef LOCUS_BENCH_HAVE_CGAL
std::vector<Eigen::Vector3d>
positionsOf(const pcl::PointCloud<pcl::PointNormal>& cloud)
{
  std::vector<Eigen::Vector3d> p;
  p.reserve(cloud.size());
  for (const auto& q : cloud.points)
    p.push_back(q.getVector3fMap().cast<double>());
  return p;
}

/// `cloud` with its positions replaced by `p` (normals kept: only positions
/// are scored).
pcl::PointCloud<pcl::PointNormal>
withPositions(const pcl::PointCloud<pcl::PointNormal>& cloud,
              const std::vector<Eigen::Vector3d>& p)
{
  pcl::PointCloud<pcl::PointNormal> out = cloud;
  for (std::size_t i = 0; i < p.size(); ++i)
    out[i].getVector3fMap() = p[i].cast<float>();
  return out;
}

/// CGAL::jet_smooth_point_set, jet degree 2, k nearest neighbours.
Row
runCgalJet(const Dataset& d, int k)
{
  std::vector<Eigen::Vector3d> p = positionsOf(*d.cloud);
  bool ok = false;
  const double t = timed([&] { ok = locus_bench::cgalJetSmooth(p, k, 2); });
  char params[64];
  std::snprintf(params, sizeof params, "d2 k %d", k);
  Row r{
      "CGAL jet_smooth_point_set", params, errorsOf(d, withPositions(*d.cloud, p)), t};
  if (!ok) {
    r.params += " (failed)";
    r.e = Errors{NAN, NAN, NAN, 0};
  }
  return r;
}

/// CGAL::bilateral_smooth_point_set on the input's PCA normals, k nearest
/// neighbours, the sharpness angle in degrees; one row after each count of
/// `iterations` (ascending; the run continues from the previous count, the
/// seconds are cumulative).
std::vector<Row>
runCgalBilateral(const Dataset& d,
                 int k,
                 double angle,
                 const std::vector<int>& iterations)
{
  std::vector<Eigen::Vector3d> p = positionsOf(*d.cloud);
  std::vector<Eigen::Vector3d> nrm;
  nrm.reserve(p.size());
  for (const auto& q : d.cloud->points)
    nrm.push_back(q.getNormalVector3fMap().cast<double>());
  std::vector<Row> rows;
  double seconds = 0;
  int done = 0;
  bool ok = true;
  for (int it : iterations) {
    if (ok)
      seconds += timed(
          [&] { ok = locus_bench::cgalBilateralSmooth(p, nrm, k, angle, it - done); });
    done = it;
    char params[96];
    std::snprintf(params, sizeof params, "k %d, %.0f deg, %d it", k, angle, it);
    Row r{"CGAL bilateral_smooth_point_set",
          params,
          errorsOf(d, withPositions(*d.cloud, p)),
          seconds};
    if (!ok) {
      r.params += " (failed)";
      r.e = Errors{NAN, NAN, NAN, 0};
    }
    rows.push_back(r);
  }
  return rows;
}
#endif

/// The row of `sweep` with the least finite error (`near`: near the edges,
/// else overall), its parameters marked with `what`; false when none is
/// finite.
bool
bestOf(const std::vector<Row>& sweep, bool near, const char* what, Row& best)
{
  bool found = false;
  for (const auto& r : sweep) {
    const double e = near ? r.e.near : r.e.all;
    if (!std::isfinite(e))
      continue;
    if (!found || e < (near ? best.e.near : best.e.all)) {
      best = r;
      found = true;
    }
  }
  if (found)
    best.params += what;
  return found;
}

std::string
cell(double value, double before)
{
  if (!std::isfinite(value))
    return "-";
  char buf[64];
  if (std::isfinite(before) && before > 0)
    std::snprintf(
        buf, sizeof buf, "%.5f (%+.0f%%)", value, 100.0 * (value / before - 1.0));
  else
    std::snprintf(buf, sizeof buf, "%.5f", value);
  return buf;
}

/// data/fandisk.off of the source tree this file was compiled from.
std::string
defaultFandisk()
{
  std::string here = __FILE__;
  const auto slash = here.find_last_of('/');
  here = slash == std::string::npos ? std::string(".") : here.substr(0, slash);
  return here + "/../data/fandisk.off";
}

} // namespace

int
main(int argc, char** argv)
{
  bool quick = false, peers = true, diagnose = false;
  [[maybe_unused]] bool cgal = true; // read in the _cgal build only
  std::string only, fandisk_path = defaultFandisk();
  std::size_t points = 0;
  std::vector<std::string> settings;
  std::vector<std::vector<std::string>> variants;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--quick"))
      quick = true;
    else if (!std::strcmp(argv[a], "--no-peers"))
      peers = false;
    else if (!std::strcmp(argv[a], "--seed") && a + 1 < argc)
      g_seed = std::strtoull(argv[++a], nullptr, 10);
    else if (!std::strcmp(argv[a], "--diagnose"))
      diagnose = true; // normal errors of the input and the targets, on stderr
    else if (!std::strcmp(argv[a], "--no-cgal"))
      cgal = false; // no CGAL rows (denoise_accuracy_cgal); ignored otherwise
    else if (!std::strcmp(argv[a], "--only") && a + 1 < argc)
      only = argv[++a];
    else if (!std::strcmp(argv[a], "--points") && a + 1 < argc)
      points = std::strtoull(argv[++a], nullptr, 10); // the sampled clouds' size
    else if (!std::strcmp(argv[a], "--fandisk") && a + 1 < argc)
      fandisk_path = argv[++a];
    else if (!std::strcmp(argv[a], "--set") && a + 1 < argc)
      settings.emplace_back(argv[++a]);
    else if (!std::strcmp(argv[a], "--variant")) {
      // Every --set after this one belongs to a further LOCUS row.
      variants.push_back(settings);
      settings.clear();
    } else {
      std::fprintf(
          stderr,
          "usage: denoise_accuracy [--quick] [--no-peers] [--no-cgal] [--diagnose] "
          "[--seed N] "
          "[--only NAME,...] [--points N] "
          "[--fandisk FILE.off] [--set key=value ...] [--variant --set ...]\n");
      return 2;
    }
  }
  variants.push_back(settings);

  const std::size_t n = points > 0 ? points : quick ? 5000 : 20000;
  using locus::synth::LengthUnit;
  // (name for --only, dataset): the analytic shapes, the fandisk's mesh
  // vertices (an uneven sampling), and the fandisk and the cube sampled
  // uniformly by area and with a density growing 4x along x.
  std::vector<std::pair<std::string, std::function<Dataset()>>> datasets = {
      {"torus", [&] { return synthetic("torus", n, 0.005, LengthUnit::Diagonal); }},
      {"torus", [&] { return synthetic("torus", n, 0.01, LengthUnit::Diagonal); }},
      {"sphere", [&] { return synthetic("sphere", n, 0.005, LengthUnit::Diagonal); }},
      {"sphere", [&] { return synthetic("sphere", n, 0.01, LengthUnit::Diagonal); }}};
  for (double noise : {0.25, 0.5, 1.0}) {
    datasets.push_back({"cube", [&, noise] {
                          return synthetic("cube", n, noise, LengthUnit::Spacing);
                        }});
    datasets.push_back({"cube-4x", [&, noise] {
                          return synthetic("cube", n, noise, LengthUnit::Spacing, 3.0);
                        }});
    datasets.push_back(
        {"fandisk", [&, noise] { return fandisk(fandisk_path, noise); }});
    datasets.push_back({"fandisk-uniform", [&, noise] {
                          return meshSampling(fandisk_path, "fandisk", n, noise, 0.0);
                        }});
    datasets.push_back({"fandisk-4x", [&, noise] {
                          return meshSampling(fandisk_path, "fandisk", n, noise, 3.0);
                        }});
  }
  const std::vector<double> radii =
      quick ? std::vector<double>{3, 6} : std::vector<double>{2, 3, 4, 6, 8, 12, 16};
  std::printf("PCA normals (k = 16) as the input normals; seed %llu; MLS order 2 with "
              "radii %s h; near edges: cube within 0.02 of an edge, fandisk within "
              "2 h of a mesh edge with a dihedral angle above 30 degrees. Changes in "
              "parentheses are relative to the input.\n\n",
              static_cast<unsigned long long>(g_seed),
              quick ? "3, 6" : "2, 3, 4, 6, 8, 12, 16");
#ifdef LOCUS_BENCH_HAVE_CGAL
  const std::vector<int> jet_k =
      quick ? std::vector<int>{16, 64} : std::vector<int>{16, 32, 64, 128};
  const std::vector<int> bilateral_k =
      quick ? std::vector<int>{32} : std::vector<int>{16, 32, 64};
  const std::vector<double> bilateral_angle =
      quick ? std::vector<double>{25} : std::vector<double>{15, 25, 45};
  const std::vector<int> bilateral_iterations = {1, 3};
  cgal = cgal && peers;
  if (cgal)
    std::printf("%s: jet_smooth_point_set jet degree 2, Monge degree 2, k "
                "%s; bilateral_smooth_point_set on the PCA normals, k %s x "
                "sharpness angle %s deg x 1, 3 iterations (seconds cumulative over "
                "the iterations); best overall and best near edges of each "
                "sweep.\n\n",
                locus_bench::cgalDescription().c_str(),
                quick ? "16, 64" : "16, 32, 64, 128",
                quick ? "32" : "16, 32, 64",
                quick ? "25" : "15, 25, 45");
#endif
  std::printf("| cloud | method | parameters | RMS all | RMS near edges | RMS away "
              "from edges | seconds |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (std::size_t k = 0; k < datasets.size(); ++k) {
    // --only NAME[,NAME...]: torus, sphere, cube, cube-4x, fandisk (the mesh's
    // vertices), fandisk-uniform, fandisk-4x, or row numbers.
    if (!only.empty()) {
      bool match = false;
      std::size_t from = 0;
      while (from <= only.size()) {
        const std::size_t comma = std::min(only.find(',', from), only.size());
        const std::string token = only.substr(from, comma - from);
        match = match || token == datasets[k].first || token == std::to_string(k);
        from = comma + 1;
      }
      if (!match)
        continue;
    }
    const Dataset d = datasets[k].second();
    const Errors in = errorsOf(d, *d.cloud);
    std::vector<Row> rows;
    rows.push_back({"input", "", in, 0.0});
    for (const auto& v : variants)
      rows.push_back(runLocus(d, v, diagnose));
    if (peers) {
      std::vector<std::vector<Row>> sweeps(1);
      for (double r : radii)
        sweeps[0].push_back(runMls(d, r));
#ifdef LOCUS_BENCH_HAVE_CGAL
      if (cgal) {
        sweeps.emplace_back();
        for (int k_nn : jet_k)
          sweeps.back().push_back(runCgalJet(d, k_nn));
        sweeps.emplace_back();
        for (int k_nn : bilateral_k)
          for (double angle : bilateral_angle)
            for (const Row& r : runCgalBilateral(d, k_nn, angle, bilateral_iterations))
              sweeps.back().push_back(r);
      }
#endif
      for (const auto& sweep : sweeps) {
        Row best;
        if (bestOf(sweep, false, ", best overall", best))
          rows.push_back(best);
        if (!d.near_edge.empty() && bestOf(sweep, true, ", best near edges", best))
          rows.push_back(best);
      }
    }
    for (const auto& r : rows) {
      const bool input = r.method == "input";
      if (diagnose && std::isfinite(r.e.on))
        std::fprintf(stderr,
                     "[%s %s] near edges: on an edge %.5f, off them %.5f\n",
                     r.method.c_str(),
                     r.params.c_str(),
                     r.e.on,
                     r.e.ring);
      std::printf("| %s | %s | %s | %s | %s | %s | %s |\n",
                  d.label.c_str(),
                  r.method.c_str(),
                  r.params.c_str(),
                  cell(r.e.all, input ? NAN : in.all).c_str(),
                  cell(r.e.near, input ? NAN : in.near).c_str(),
                  cell(r.e.away, input ? NAN : in.away).c_str(),
                  input ? "-" : (std::to_string(r.seconds).substr(0, 5)).c_str());
    }
    std::fflush(stdout);
  }
  return 0;
}
