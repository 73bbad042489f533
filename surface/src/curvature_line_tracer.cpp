// CurvatureLineTracer: the non-template core (the field and cells of the input,
// the projection, the integrator, the stopping rules), the polyline output and
// the explicit instantiations.
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/impl/curvature_line_tracer.hpp>

#include <locus/common/local_frame.h>
#include <locus/common/threads.h>

#include <locus/common/fast_kd_tree.h>
#include <pcl/conversions.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <omp.h>

namespace locus {

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

/// Family `family`'s share of the network's progress when the families are
/// traced one after the other: [0, 1/2] for family 0, [1/2, 1] for family 1.
std::function<bool(double)>
familyProgress(const ProgressCallback& progress, int family)
{
  if (!progress)
    return {};
  return [&progress, family](double f) { return progress(0.5 * (family + f)); };
}

} // namespace

const char*
toString(LineStop stop)
{
  switch (stop) {
  case LineStop::None:
    return "none";
  case LineStop::Closed:
    return "closed";
  case LineStop::Spiral:
    return "spiral";
  case LineStop::Proximity:
    return "proximity";
  case LineStop::Umbilic:
    return "umbilic";
  case LineStop::LeftRegion:
    return "left_region";
  case LineStop::Boundary:
    return "boundary";
  case LineStop::Crease:
    return "crease";
  case LineStop::OffSurface:
    return "off_surface";
  case LineStop::Turn:
    return "turn";
  case LineStop::StepLimit:
    return "step_limit";
  case LineStop::MaxLength:
    return "max_length";
  case LineStop::MaxSteps:
    return "max_steps";
  case LineStop::InvalidSeed:
    return "invalid_seed";
  }
  return "unknown";
}

double
CurvatureLine::length() const
{
  double l = 0.0;
  for (std::size_t i = 1; i < samples.size(); ++i)
    l += (samples[i].position - samples[i - 1].position).cast<double>().norm();
  if (closed && samples.size() > 2)
    l += (samples.front().position - samples.back().position).cast<double>().norm();
  return l;
}

namespace detail {

void
checkOptions(const CurvatureLineTracerOptions& o, OptionCheck& check)
{
  check.require(o.step_fraction > 0.0 && o.step_fraction <= 4.0,
                "step_fraction",
                o.step_fraction,
                "in (0, 4]");
  check.positive("step_tolerance", o.step_tolerance);
  check.atLeast("step_retries", o.step_retries, 0);
  check.inRange("min_step_fraction", o.min_step_fraction, 0.0, 1.0, true);
  check.atLeast("lop_iterations", o.lop_iterations, 0);
  check.positive("kernel_width", o.kernel_width);
  check.positive("line_tolerance", o.line_tolerance);
  check.positive("min_separation", o.min_separation);
  check.require(std::isfinite(o.max_separation) && o.max_separation >= o.min_separation,
                "max_separation",
                o.max_separation,
                "finite and at least min_separation");
  check.nonNegative("spacing", o.spacing);
  check.require(o.stop_fraction > 0.0 && o.stop_fraction <= 1.0,
                "stop_fraction",
                o.stop_fraction,
                "in (0, 1]");
  check.require(
      o.max_turn > 0.0 && o.max_turn <= 90.0, "max_turn", o.max_turn, "in (0, 90]");
  check.require(o.crease_angle > 0.0 && o.crease_angle <= 90.0,
                "crease_angle",
                o.crease_angle,
                "in (0, 90]");
  check.positive("max_gap", o.max_gap);
  check.positive("max_length", o.max_length);
  check.atLeast("max_steps", o.max_steps, 1);
  check.require(o.seed_fraction > 0.0 && o.seed_fraction <= 1.0,
                "seed_fraction",
                o.seed_fraction,
                "in (0, 1]");
  check.atLeast("max_lines", o.max_lines, 1);
  check.nonNegative("seed_region_radius", o.seed_region_radius);
  check.nonNegative("spacing_turn", o.spacing_turn);
  check.positive("min_spacing", o.min_spacing);
  check.nonNegative("singularity_radius", o.singularity_radius);
  check.nonNegative("singular_region_reach", o.singular_region_reach);
  std::string previous = check.setPrefix("direction_options.");
  checkOptions(o.direction_options, check);
  check.setPrefix("cell_options.");
  checkOptions(o.cell_options, check);
  check.setPrefix(previous);
}

// ---- Preparation -----------------------------------------------------------------

void
LineTracerEngine::reset()
{
  ready_ = false;
  model_.reset();
  cells_ = SurfaceCells();
  positions_.clear();
  nearest_.clear();
  normals_.clear();
  near_singularity_.clear();
  stop_regions_.clear();
  lines_ = 0;
  split_ids_ = false;
}

bool
LineTracerEngine::prepare(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
                          const CurvatureModel::ConstPtr& given,
                          const CurvatureLineTracerOptions& options,
                          unsigned int threads,
                          const ProgressCallback& progress,
                          CurvatureLineTracerReport& report)
{
  reset();
  const std::size_t n = cloud->size();
  auto start = std::chrono::steady_clock::now();
  if (given && given->umbilicRegions().size() == given->size())
    model_ = given;
  else {
    PrincipalDirectionField<pcl::PointNormal> field(threads);
    field.setInputCloud(cloud);
    if (given)
      field.setCurvatureModel(given);
    field.setOptions(options.direction_options);
    if (progress)
      field.setProgressCallback([&](double f) { return progress(0.8 * f); });
    CurvatureModel out;
    if (!field.compute(out)) {
      report.cancelled = field.getReport().cancelled;
      report.message = "the direction field failed: " + field.getReport().message;
      return false;
    }
    model_ = field.getModel();
    report.field_computed = true;
  }
  report.field_seconds = detail::secondsSince(start);
  start = std::chrono::steady_clock::now();
  cells_.setNumberOfThreads(threads);
  threads_ = resolveThreads(threads);
  cells_.setOptions(options.cell_options);
  if (!cells_.compute(*cloud, *model_)) {
    report.message = "the cells failed: " + cells_.getReport().message;
    return false;
  }
  report.cells_seconds = detail::secondsSince(start);
  if (progress && !progress(0.9)) {
    report.cancelled = true;
    report.message = "cancelled";
    return false;
  }

  positions_.resize(n);
  normals_.resize(n);
  nearest_.assign(n, model_->spacing());
  Eigen::AlignedBox3d box;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = (*cloud)[i];
    positions_[i] = Eigen::Vector3d(p.x, p.y, p.z);
    normals_[i] = cells_.normal(i).cast<double>(); // corrected, else the frame's
    if (positions_[i].allFinite())
      box.extend(positions_[i]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    // The nearest neighbour, floored at 0.15 h_i (a near-duplicate point would
    // make every step tiny).
    double best = std::numeric_limits<double>::infinity();
    for (const auto j : model_->minimumNeighbourhood(i))
      if (j != i)
        best = std::min(best, (positions_[j] - positions_[i]).norm());
    const float hi = (*model_)[i].h;
    if (std::isfinite(hi) && hi > 0.f)
      best = std::max(best, 0.15 * hi);
    if (std::isfinite(best) && best > 0.0)
      nearest_[i] = best;
  }
  diagonal_ = box.isEmpty() ? 0.0 : box.diagonal().norm();
  spacing_ = model_->spacing();
  std::vector<double> kmax;
  kmax.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const CurvatureRecord& r = (*model_)[i];
    const double k = std::max(std::abs(double(r.k1)), std::abs(double(r.k2)));
    if (r.estimated() && std::isfinite(k))
      kmax.push_back(k);
  }
  curvature_75_ = 0.0;
  if (!kmax.empty()) {
    auto q = kmax.begin() + static_cast<std::ptrdiff_t>(3 * (kmax.size() - 1) / 4);
    std::nth_element(kmax.begin(), q, kmax.end());
    curvature_75_ = *q * spacing_;
  }
  report.curvature_75 = curvature_75_;
  report.regions_crossed = crossesRegions(options);
  report.singularities = prepareCrossing(options, threads);
  report.umbilic_regions = model_->umbilicRegionCount();
  report.boundary_points = model_->countFlag(FLAG_BOUNDARY);
  ready_ = true;
  return true;
}

std::size_t
LineTracerEngine::prepareCrossing(const CurvatureLineTracerOptions& options,
                                  unsigned int threads)
{
  const std::size_t n = positions_.size();
  near_singularity_.assign(n, 0);
  stop_regions_.assign(model_->umbilicRegionCount(), 0);
  // Flat regions: most of their points FLAG_FLAT.
  std::vector<std::size_t> flat(model_->umbilicRegionCount(), 0), all(flat.size(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t label = model_->umbilicRegion(i);
    if (label < 0)
      continue;
    ++all[static_cast<std::size_t>(label)];
    if ((*model_)[i].flags & FLAG_FLAT)
      ++flat[static_cast<std::size_t>(label)];
  }
  flat_regions_.assign(flat.size(), 0);
  for (std::size_t l = 0; l < flat.size(); ++l)
    flat_regions_[l] = 2 * flat[l] > all[l];
  if (!crossesRegions(options))
    return 0;
  std::vector<UmbilicRegion> none; // the field's singularities, regions as points
  const std::vector<Singularity> found =
      findSingularities(positions_, *model_, none, false, threads);
  const double radius = options.singularity_radius * spacing_;
  const double reach = options.singular_region_reach * spacing_;
  if (found.empty())
    return 0;
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<std::uint32_t> index;
  for (std::size_t i = 0; i < n; ++i)
    if (positions_[i].allFinite()) {
      const Eigen::Vector3f p = positions_[i].cast<float>();
      xyz->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      index.push_back(static_cast<std::uint32_t>(i));
    }
  FastKdTree<pcl::PointXYZ> tree(false);
  tree.setInputCloud(xyz);
  pcl::Indices hits;
  std::vector<float> d2;
  for (const Singularity& s : found) {
    const Eigen::Vector3f c = s.position.cast<float>();
    const pcl::PointXYZ centre(c.x(), c.y(), c.z());
    if (radius > 0.0 && tree.radiusSearch(centre, radius, hits, d2) > 0)
      for (const auto k : hits)
        near_singularity_[index[static_cast<std::size_t>(k)]] = 1;
    // The singular regions this singularity persists from.
    if (reach > 0.0 && tree.radiusSearch(centre, reach, hits, d2) > 0)
      for (const auto k : hits) {
        const std::int32_t label =
            model_->umbilicRegion(index[static_cast<std::size_t>(k)]);
        if (model_->singularRegion(label))
          stop_regions_[static_cast<std::size_t>(label)] = 1;
      }
  }
  return found.size();
}

CurvatureLineTracerOptions
LineTracerEngine::resolve(const CurvatureLineTracerOptions& options) const
{
  CurvatureLineTracerOptions o = options;
  if (o.spacing > 0.0 && o.spacing_turn > 0.0 && curvature_75_ > 0.0)
    o.spacing =
        std::min(o.spacing, std::max(o.min_spacing, o.spacing_turn / curvature_75_));
  return o;
}

bool
LineTracerEngine::crossesRegions(const CurvatureLineTracerOptions& options) const
{
  return options.cross_smoothed_regions && model_ && model_->directionsSmoothed();
}

void
LineTracerEngine::clearLines()
{
  cells_.clearSegments();
  lines_ = 0;
  split_ids_ = false;
}

double
LineTracerEngine::firstStep(std::uint32_t i,
                            const CurvatureLineTracerOptions& options) const
{
  return options.step_fraction * nearest_[i];
}

double
LineTracerEngine::separation(double k_across,
                             const CurvatureLineTracerOptions& options) const
{
  if (options.spacing > 0.0)
    return options.stop_fraction * options.spacing * spacing_;
  const double lo = options.min_separation * spacing_;
  const double hi = options.max_separation * spacing_;
  const double eps = options.line_tolerance * diagonal_;
  const double k = std::abs(k_across);
  if (!(k > 0.0) || !std::isfinite(k))
    return hi;
  if (eps >= 2.0 / k) // the tolerance exceeds the diameter: no chord
    return lo;
  const double d = 2.0 * std::sqrt(eps * (2.0 / k - eps));
  return std::clamp(d, lo, hi);
}

// ---- The projection --------------------------------------------------------------

/// The support of a projection: the points with non-zero weight in the fit of
/// the nearest data point `q`, their weights, the kernel.
struct LineTracerEngine::Support
{
  std::uint32_t q{0};
  std::int32_t region{-1}; ///< the line's umbilic label (region_share)
  CurvatureModel::Span<std::uint32_t> idx;
  CurvatureModel::Span<float> wts;
  double hq{0.0};         ///< h_i of q
  double inv_width2{0.0}; ///< 1 / (kernel_width h_q)^2
  double r_floor{0.0};    ///< floor of LOP's 1 / r
  Eigen::Vector3d nq{Eigen::Vector3d::Zero()};
  /// True when point a of the support takes part (non-zero weight, a normal on
  /// q's side).
  bool uses(const LineTracerEngine& e, std::size_t a) const
  {
    return wts[a] > 0.f && e.normals_[idx[a]].dot(nq) > 0.0 &&
           (*e.model_)[idx[a]].estimated();
  }
};

bool
LineTracerEngine::interpolate(const Support& sup,
                              const Eigen::Vector3d& x,
                              const Eigen::Vector3d& reference,
                              int family,
                              Projection& out) const
{
  // First-order weighted least squares in the tangent plane at x (extension:
  // the paper's weighted average is its degree-0 case, biased by the offset of
  // the weighted centroid from x wherever the field varies).
  const Eigen::Vector3d n0 = out.normal.squaredNorm() > 0.0 ? out.normal : sup.nq;
  const Eigen::Vector3d e1 = n0.unitOrthogonal(), e2 = n0.cross(e1);
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 9> rhs = Eigen::Matrix<double, 3, 9>::Zero();
  Eigen::Matrix<double, 9, 1> f;
  double share = 0.0, rim = 0.0;
  thread_local std::vector<std::pair<std::int32_t, double>> labels;
  labels.clear();
  for (std::size_t a = 0; a < sup.idx.size(); ++a) {
    if (!sup.uses(*this, a))
      continue;
    const std::uint32_t j = sup.idx[a];
    const CurvatureRecord& r = (*model_)[j];
    Eigen::Vector3d dj = (family == 0 ? r.d1 : r.d2).cast<double>();
    if (!dj.allFinite())
      continue;
    if (dj.dot(reference) < 0.0)
      dj = -dj;
    const Eigen::Vector3d t = positions_[j] - x;
    const double omega = sup.wts[a] * std::exp(-t.squaredNorm() * sup.inv_width2);
    const Eigen::Vector3d b(1.0, t.dot(e1), t.dot(e2));
    f << normals_[j], dj, r.k1, r.k2, r.confidence;
    m += omega * b * b.transpose();
    rhs += omega * b * f.transpose();
    const std::int32_t label = model_->umbilicRegion(j);
    if (label == sup.region)
      share += omega;
    auto it = std::find_if(
        labels.begin(), labels.end(), [&](const auto& e) { return e.first == label; });
    if (it == labels.end())
      labels.emplace_back(label, omega);
    else
      it->second += omega;
    if (r.flags & FLAG_BOUNDARY)
      rim += omega;
  }
  const double sum = m(0, 0);
  if (!(sum > 0.0))
    return false;
  out.region_share = share / sum;
  out.majority_region = -1;
  double most = -1.0;
  for (const auto& e : labels) // first in support order on ties
    if (e.second > most) {
      most = e.second;
      out.majority_region = e.first;
    }
  out.boundary_share = rim / sum;
  Eigen::Matrix<double, 1, 9> value = rhs.row(0) / sum;
  // The linear fit where the support spans the plane around x.
  const Eigen::Matrix2d cov = m.bottomRightCorner<2, 2>() / sum -
                              m.block<2, 1>(1, 0) * m.block<1, 2>(0, 1) / (sum * sum);
  if (cov.determinant() > std::pow(0.05 * sup.hq, 4)) {
    const Eigen::Matrix<double, 3, 9> coef = m.ldlt().solve(rhs);
    if (coef.allFinite())
      value = coef.row(0);
  }
  Eigen::Vector3d n = value.segment<3>(0).transpose();
  Eigen::Vector3d d = value.segment<3>(3).transpose();
  if (n.squaredNorm() < 1e-12)
    return false;
  out.normal = n.normalized();
  d -= out.normal * out.normal.dot(d);
  if (d.squaredNorm() < 1e-12)
    return false;
  out.direction = d.normalized();
  out.k_along = family == 0 ? value(6) : value(7);
  out.k_across = family == 0 ? value(7) : value(6);
  out.confidence = std::clamp(value(8), 0.0, 1.0);
  return true;
}

bool
LineTracerEngine::lop(const Support& sup,
                      const CurvatureLineTracerOptions& options,
                      Eigen::Vector3d& x,
                      Projection& out) const
{
  // LOP with one projected point: no repulsion, the update is the weighted
  // L1-median step; only its normal component is kept.
  for (int it = 0; it < options.lop_iterations; ++it) {
    Eigen::Vector3d num = Eigen::Vector3d::Zero();
    double den = 0.0;
    for (std::size_t a = 0; a < sup.idx.size(); ++a) {
      if (!sup.uses(*this, a))
        continue;
      const Eigen::Vector3d& p = positions_[sup.idx[a]];
      const double r2 = (p - x).squaredNorm();
      const double alpha = sup.wts[a] * std::exp(-r2 * sup.inv_width2) /
                           std::max(std::sqrt(r2), sup.r_floor);
      num += alpha * p;
      den += alpha;
    }
    ++out.lop_iterations;
    if (!(den > 0.0))
      return false;
    const double move = out.normal.dot(num / den - x);
    x += move * out.normal;
    if (std::abs(move) < 1e-7 * sup.hq)
      break;
  }
  return true;
}

LineTracerEngine::Projection
LineTracerEngine::project(const Eigen::Vector3d& x0,
                          const Eigen::Vector3d& reference,
                          std::uint32_t hint,
                          int family,
                          std::int32_t region,
                          const CurvatureLineTracerOptions& options) const
{
  Projection out;
  if (!x0.allFinite())
    return out;
  Support sup;
  sup.region = region;
  sup.q = cells_.locate(x0.cast<float>(), hint);
  if (sup.q == SurfaceCells::kNone || !(*model_)[sup.q].estimated() ||
      !normals_[sup.q].allFinite())
    return out;
  const CurvatureRecord& rq = (*model_)[sup.q];
  sup.hq = std::isfinite(rq.h) && rq.h > 0.f ? double(rq.h) : 2.0 * spacing_;
  sup.inv_width2 = 1.0 / std::pow(options.kernel_width * sup.hq, 2);
  sup.r_floor = 0.25 * sup.hq;
  sup.idx = model_->regionIndices(sup.q);
  sup.wts = model_->regionWeights(sup.q);
  sup.nq = normals_[sup.q];
  // Interpolate, project, interpolate at the projection, project again.
  Eigen::Vector3d x = x0;
  if (!interpolate(sup, x, reference, family, out) || !lop(sup, options, x, out) ||
      !interpolate(sup, x, reference, family, out) || !lop(sup, options, x, out))
    return out;
  out.position = x;
  out.site = cells_.locate(x.cast<float>(), sup.q);
  out.ok = out.site != SurfaceCells::kNone && x.allFinite();
  return out;
}

// ---- Tracing ---------------------------------------------------------------------

/// One half of a line being traced.
struct LineTracerEngine::Half
{
  std::uint32_t id{0};
  int family{0};
  bool forward{true};
  std::int32_t region{-1}; ///< the umbilic label of the territory it is in
  /// On a smoothed field, seeded outside the flat umbilic regions: crosses
  /// region boundaries (enterRegion).
  bool crosses{false};
  Eigen::Vector3d start{Eigen::Vector3d::Zero()}; ///< the seed's sample
  double start_step{0.0};                         ///< s0 at the seed
  double max_distance{0.0};                       ///< farthest sample from the seed
  Eigen::Vector3d c{Eigen::Vector3d::Zero()};     ///< the last sample
  Eigen::Vector3d d{Eigen::Vector3d::Zero()};     ///< its direction (tracing sense)
  std::uint32_t site{0};
  double arc{0.0}; ///< unsigned, from the seed
  double last_step{0.0};
  std::size_t* total_steps{nullptr}; ///< over both halves
  std::vector<LineSample> samples;   ///< in tracing order, seed first
  LineStepStats* stats{nullptr};
  double closure_gap{0.0};
  std::vector<SegmentHit> hits; ///< scratch
  /// The proximity cache (stopAt): the pieces found within `near_radius` of
  /// the sample at arc `near_arc`, whose separation was `near_sep`; negative
  /// radius: none.
  std::vector<std::uint32_t> near;
  double near_radius{-1.0}, near_arc{0.0}, near_sep{0.0};
  std::vector<CellPiece> pieces;    ///< scratch
  std::vector<std::uint32_t> cells; ///< crossed, in tracing order
};

namespace {

LineSample
sampleOf(const LineTracerEngine::Projection& p, double arc, const Eigen::Vector3d& dir)
{
  LineSample s;
  s.position = p.position.cast<float>();
  s.normal = p.normal.cast<float>();
  s.direction = dir.cast<float>();
  s.k_along = static_cast<float>(p.k_along);
  s.k_across = static_cast<float>(p.k_across);
  s.confidence = static_cast<float>(p.confidence);
  s.arc = static_cast<float>(arc);
  s.site = p.site;
  return s;
}

} // namespace

bool
LineTracerEngine::step(Half& half,
                       const CurvatureLineTracerOptions& options,
                       LineStop& stop)
{
  if (*half.total_steps >= static_cast<std::size_t>(options.max_steps)) {
    stop = LineStop::MaxSteps;
    return false;
  }
  const double s0 = firstStep(half.site, options);
  double s = s0;
  const double cos_turn = std::cos(options.max_turn * kDegree);
  Projection accepted;
  for (int attempt = 0;; ++attempt) {
    const bool last = attempt >= options.step_retries;
    auto proj = [&](const Eigen::Vector3d& dir, std::uint32_t hint) {
      const Projection p =
          project(half.c + s * dir, dir, hint, half.family, half.region, options);
      half.stats->lop_iterations += p.lop_iterations;
      ++half.stats->projections;
      return p;
    };
    const Projection p1 = proj(half.d, half.site);
    if (!p1.ok) {
      stop = LineStop::OffSurface;
      return false;
    }
    if (p1.direction.dot(half.d) < cos_turn) {
      if (last) {
        stop = LineStop::Turn;
        return false;
      }
      s *= 0.5;
      ++half.stats->retries;
      continue;
    }
    const Projection pb = proj(p1.direction, p1.site);
    const Projection pm = proj((half.d + p1.direction).normalized(), p1.site);
    if (!pb.ok || !pm.ok) {
      stop = LineStop::OffSurface;
      return false;
    }
    const double delta = (pb.position - pm.position).norm() / s;
    const double limit =
        delta > 0.0 ? s * std::sqrt(options.step_tolerance / delta) : s;
    if (limit < s && !last) {
      s = limit;
      ++half.stats->retries;
      if (s < options.min_step_fraction * s0) {
        stop = LineStop::StepLimit;
        return false;
      }
      continue;
    }
    accepted = options.second_order ? pm : pb;
    break;
  }
  // Where the new sample lies: rules that drop it.
  const std::uint32_t q = accepted.site;
  const CurvatureRecord& rq = (*model_)[q];
  const double hq = std::isfinite(rq.h) && rq.h > 0.f ? double(rq.h) : 2.0 * spacing_;
  // A projection that lands where the step began stalls the line (measured: a
  // line on the bunny took 100,000 steps of zero length at one flow point).
  if ((accepted.position - half.c).norm() < options.min_step_fraction * s0)
    stop = LineStop::StepLimit;
  else if ((accepted.position - positions_[q]).norm() > options.max_gap * hq)
    stop = LineStop::OffSurface;
  else if (options.stop_at_boundary && atRim(q, accepted))
    stop = LineStop::Boundary;
  else if (accepted.region_share < 0.5 && !enterRegion(half, accepted))
    stop = half.region < 0 || half.crosses ? LineStop::Umbilic : LineStop::LeftRegion;
  else if (creaseBetween(half, accepted, options))
    stop = LineStop::Crease;
  else if (near_singularity_[q])
    stop = LineStop::Umbilic; // a singularity of the smoothed field
  if (stop != LineStop::None)
    return false;

  Eigen::Vector3d dir = accepted.direction;
  if (dir.dot(half.d) < 0.0)
    dir = -dir;
  const double len = (accepted.position - half.c).norm();
  half.arc += len;
  half.last_step = len;
  LineStepStats& st = *half.stats;
  st.min_step = st.steps == 0 ? len : std::min(st.min_step, len);
  st.max_step = std::max(st.max_step, len);
  st.mean_step += len; // divided at the end
  ++st.steps;
  ++*half.total_steps;
  const Eigen::Vector3d prev = half.c;
  half.samples.push_back(sampleOf(accepted, half.forward ? half.arc : -half.arc, dir));
  half.c = accepted.position;
  half.d = dir;
  registerSegment(half);
  half.site = q;
  stop = stopAt(half, prev, options);
  return stop == LineStop::None;
}

bool
LineTracerEngine::enterRegion(Half& half, const Projection& next) const
{
  // Crossing (a smoothed field; a line seeded in a flat region stops at its
  // boundary, as on the paper's cube): the line moves into the territory
  // holding most of the weight, except from one umbilic region straight into
  // another, or into a region around an umbilic the smoothing kept
  // (stop_regions_).
  // Two regions that touch with no non-umbilic point between them were kept
  // apart by the labelling (zero mutual weights or normals over
  // region_normal_angle: a crease, which the smoothing does not couple either).
  if (!half.crosses)
    return false;
  if (half.region >= 0 && next.majority_region >= 0 &&
      next.majority_region != half.region)
    return false;
  if (next.majority_region >= 0 &&
      stop_regions_[static_cast<std::size_t>(next.majority_region)])
    return false; // an umbilic the smoothing could not remove
  half.region = next.majority_region;
  return true;
}

bool
LineTracerEngine::atRim(std::uint32_t q, const Projection& p) const
{
  // An open cell; or a support mostly flagged FLAG_BOUNDARY next to an open
  // cell (flags alone also appear on closed surfaces, cells open only at rims).
  if (cells_.boundary(q))
    return true;
  if (p.boundary_share < 0.5)
    return false;
  for (const auto j : cells_.neighbours(q))
    if (cells_.boundary(j))
      return true;
  return false;
}

bool
LineTracerEngine::creaseBetween(const Half& half,
                                const Projection& next,
                                const CurvatureLineTracerOptions& options) const
{
  // The paper's rule: the robust fits reject the points past a crease, so a
  // step onto a data point that neither fit (the last site's, the new one's)
  // kept has crossed one.
  if (next.site != half.site && !(model_->weight(half.site, next.site) > 0.f) &&
      !(model_->weight(next.site, half.site) > 0.f))
    return true;
  // The normal may turn by the estimated curvature times the step; a crease
  // turns it faster than any curvature the fits saw.
  const Eigen::Vector3d n = half.samples.back().normal.cast<double>();
  const double turn = std::acos(std::clamp(n.dot(next.normal), -1.0, 1.0));
  const double k = std::max(std::abs(next.k_along), std::abs(next.k_across));
  const double len = (next.position - half.c).norm();
  return turn - k * len > options.crease_angle * kDegree;
}

void
LineTracerEngine::registerSegment(Half& half)
{
  const LineSample& a = half.samples[half.samples.size() - 2];
  const LineSample& b = half.samples.back();
  cells_.splitSegment(a.position, b.position, half.site, half.pieces);
  for (const CellPiece& piece : half.pieces)
    if (half.cells.empty() || half.cells.back() != piece.cell)
      half.cells.push_back(piece.cell);
  cells_.addSegment(
      half.family, half.id, a.arc, b.arc, a.position, b.position, half.site);
}

void
LineTracerEngine::nearPieces(Half& half, double sep) const
{
  // The pieces within `sep` of the last sample are among those within
  // `near_radius` of the cached query point when the arc travelled since (a
  // bound on the distance) plus `sep` stays inside it. Pieces of other lines
  // do not change while one line is traced; this line's own new pieces are
  // within the travelled arc, below the spiral window (2 sep), so they could
  // not stop it: the cache changes no decision, it only saves cell walks.
  // The query looks 1.5 sep out and is redone when `sep` halves. This
  // assumes the walk finds every piece within its radius (its bound grows
  // with the circumradii of the cells it meets); the network tests and the
  // benchmark rows came out bit for bit the same with and without the cache.
  // walkNear's scratch is per thread and not reentrant: no visitor may walk.
  const double travelled = half.arc - half.near_arc;
  if (half.near_radius >= 0.0 && travelled + sep <= half.near_radius &&
      sep >= 0.5 * half.near_sep)
    return;
  half.near.clear();
  half.near_radius = -1.0;
  if (!cells_.findNear(
          half.family, half.samples.back().position, 1.5 * sep, half.site, half.hits))
    return;
  for (const SegmentHit& hit : half.hits)
    half.near.push_back(hit.segment);
  half.near_radius = 1.5 * sep;
  half.near_arc = half.arc;
  half.near_sep = sep;
}

LineStop
LineTracerEngine::stopAt(Half& half,
                         const Eigen::Vector3d& prev,
                         const CurvatureLineTracerOptions& options)
{
  if (half.arc >= options.max_length * diagonal_)
    return LineStop::MaxLength;
  const double s = half.last_step;
  if (half.forward) {
    // Closed when, after having left the ball of two reaches around the start
    // (and run four), the start lies within a reach (two steps) ahead (the gap
    // is its distance from the line's tangent) or the last segment passed by
    // it.
    const double reach = 2.0 * std::max(s, half.start_step);
    half.max_distance = std::max(half.max_distance, (half.c - half.start).norm());
    if (half.max_distance > 2.0 * reach && half.arc > 4.0 * reach) {
      const Eigen::Vector3d v = half.start - half.c;
      const double ahead = v.dot(half.d);
      const double lateral = (v - ahead * half.d).norm();
      const double passed = detail::pointSegmentDistance(half.start, prev, half.c);
      const bool before = ahead > 0.0 && ahead < reach && lateral < reach;
      if (before || passed < reach) {
        half.closure_gap = before ? std::min(lateral, passed) : passed;
        return LineStop::Closed;
      }
    }
  }
  const LineSample& last = half.samples.back();
  const double sep = separation(last.k_across, options);
  nearPieces(half, sep);
  const double window = 2.0 * sep + 4.0 * half.start_step;
  bool spiral = false;
  const Eigen::Vector3d x = last.position.cast<double>();
  for (const std::uint32_t id : half.near) {
    const FlowSegment& seg = cells_.segment(half.family, id);
    if (detail::pointSegmentDistance(x, seg.a.cast<double>(), seg.b.cast<double>()) >
        sep)
      continue;
    if (seg.line != half.id)
      return LineStop::Proximity;
    const double a = last.arc;
    const double along =
        (a >= std::min(seg.s0, seg.s1) && a <= std::max(seg.s0, seg.s1))
            ? 0.0
            : std::min(std::abs(a - seg.s0), std::abs(a - seg.s1));
    const bool start_zone =
        half.forward && std::min(std::abs(seg.s0), std::abs(seg.s1)) < window;
    if (along > window && !start_zone)
      spiral = true;
  }
  return spiral ? LineStop::Spiral : LineStop::None;
}

LineStop
LineTracerEngine::traceHalf(Half& half, const CurvatureLineTracerOptions& options)
{
  LineStop stop = LineStop::None;
  while (step(half, options, stop)) {
  }
  return stop;
}

CurvatureLine
LineTracerEngine::trace(std::uint32_t seed,
                        int family,
                        const CurvatureLineTracerOptions& given)
{
  const CurvatureLineTracerOptions options = resolve(given);
  CurvatureLine line;
  line.id = newId(family);
  line.family = family;
  line.seed = seed;
  line.stop_start = line.stop_end = LineStop::InvalidSeed;
  if (!ready_ || seed >= positions_.size() || !cells_.valid(seed) ||
      !(*model_)[seed].estimated())
    return line;
  const CurvatureRecord& r = (*model_)[seed];
  const Eigen::Vector3d ref = (family == 0 ? r.d1 : r.d2).cast<double>();
  if (!ref.allFinite())
    return line;
  const std::int32_t region = model_->umbilicRegion(seed);
  const Projection p0 = project(positions_[seed], ref, seed, family, region, options);
  if (!p0.ok)
    return line;
  traceFrom(p0, region, options, line);
  return line;
}

CurvatureLine
LineTracerEngine::traceAt(const Eigen::Vector3d& x,
                          const Eigen::Vector3d& reference,
                          std::uint32_t hint,
                          int family,
                          const CurvatureLineTracerOptions& options)
{
  CurvatureLine line;
  line.id = newId(family);
  line.family = family;
  line.stop_start = line.stop_end = LineStop::InvalidSeed;
  const std::uint32_t site =
      ready_ ? cells_.locate(x.cast<float>(), hint) : SurfaceCells::kNone;
  if (site == SurfaceCells::kNone)
    return line;
  line.seed = site;
  const std::int32_t region = model_->umbilicRegion(site);
  const Projection p0 = project(x, reference, site, family, region, options);
  if (!p0.ok)
    return line;
  traceFrom(p0, region, options, line);
  return line;
}

void
LineTracerEngine::traceFrom(const Projection& p0,
                            std::int32_t region,
                            const CurvatureLineTracerOptions& options,
                            CurvatureLine& line)
{
  const int family = line.family;
  line.stats.lop_iterations += p0.lop_iterations;
  ++line.stats.projections;

  std::size_t total = 0;
  Half forward;
  forward.id = line.id;
  forward.family = family;
  forward.region = region;
  forward.crosses = crossesRegions(options) &&
                    (region < 0 || !flat_regions_[static_cast<std::size_t>(region)]);
  forward.start = p0.position;
  forward.start_step = firstStep(p0.site, options);
  forward.c = p0.position;
  forward.d = p0.direction;
  forward.site = p0.site;
  forward.total_steps = &total;
  forward.stats = &line.stats;
  forward.samples.push_back(sampleOf(p0, 0.0, p0.direction));
  Half backward = forward;
  backward.forward = false;
  backward.d = -p0.direction;

  // A seed within the separation of a line of its family starts no line.
  if (cells_.anyNear(family,
                     p0.position.cast<float>(),
                     separation(p0.k_across, options),
                     p0.site,
                     line.id)) {
    line.samples = forward.samples;
    line.stop_start = line.stop_end = LineStop::Proximity;
    return;
  }

  line.stop_end = traceHalf(forward, options);
  if (line.stop_end == LineStop::Closed) {
    line.closed = true;
    line.closure_gap = forward.closure_gap;
    line.stop_start = LineStop::Closed;
    // The closing segment: from the last sample back to the first.
    forward.samples.push_back(forward.samples.front());
    registerSegment(forward);
    forward.samples.pop_back();
    line.samples = std::move(forward.samples);
    line.cells = std::move(forward.cells);
  } else {
    line.stop_start = traceHalf(backward, options);
    line.samples.reserve(forward.samples.size() + backward.samples.size() - 1);
    for (std::size_t i = backward.samples.size(); i-- > 1;) {
      LineSample s = backward.samples[i];
      s.direction = -s.direction;
      line.samples.push_back(s);
    }
    line.seed_sample = line.samples.size();
    line.samples.insert(
        line.samples.end(), forward.samples.begin(), forward.samples.end());
    line.cells.assign(backward.cells.rbegin(), backward.cells.rend());
    for (const auto c : forward.cells)
      if (line.cells.empty() || line.cells.back() != c)
        line.cells.push_back(c);
  }
  if (line.stats.steps > 0)
    line.stats.mean_step /= static_cast<double>(line.stats.steps);
}

// ---- The network -----------------------------------------------------------------

std::vector<std::uint32_t>
LineTracerEngine::seedOrder(double seed_region_radius) const
{
  const std::size_t n = positions_.size();
  std::vector<double> confidence(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto idx = model_->regionIndices(i);
    const auto wts = model_->regionWeights(i);
    for (std::size_t a = 0; a < idx.size(); ++a)
      if (idx[a] < n)
        confidence[idx[a]] += wts[a];
  }
  // Umbilic regions too small to hold a line take no seed: a disc of
  // seed_region_radius, at 4 h^2 of area per point.
  std::vector<std::size_t> region_size(model_->umbilicRegionCount(), 0);
  for (std::size_t i = 0; i < n; ++i)
    if (model_->umbilicRegion(i) >= 0)
      ++region_size[static_cast<std::size_t>(model_->umbilicRegion(i))];
  const double min_points =
      3.14159265358979323846 * std::pow(seed_region_radius, 2) / 4.0;
  std::vector<std::uint32_t> order;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t label = model_->umbilicRegion(i);
    if (cells_.valid(i) && (*model_)[i].estimated() && !near_singularity_[i] &&
        (label < 0 || region_size[static_cast<std::size_t>(label)] >= min_points))
      order.push_back(static_cast<std::uint32_t>(i));
  }
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return confidence[a] > confidence[b];
  });
  return order;
}

double
LineTracerEngine::seedSeparation(double k_across,
                                 const CurvatureLineTracerOptions& options) const
{
  if (options.spacing > 0.0)
    return options.seed_fraction * options.spacing * spacing_;
  return separation(k_across, options);
}

bool
LineTracerEngine::traceFamily(int family,
                              const std::vector<std::uint32_t>& order,
                              const CurvatureLineTracerOptions& options,
                              const std::function<bool(double)>& progress,
                              std::vector<CurvatureLine>& lines,
                              CurvatureLineTracerReport& report)
{
  // A candidate seed beside a traced line (constant spacing only).
  struct Candidate
  {
    Eigen::Vector3d x, reference;
    std::uint32_t hint;
  };
  std::deque<Candidate> candidates;
  const bool even = options.spacing > 0.0;
  const double spacing = options.spacing * spacing_;
  std::size_t next = 0;
  for (std::size_t round = 0;; ++round) {
    if (lines.size() >= static_cast<std::size_t>(options.max_lines))
      break;
    if (progress && round % 256 == 0 &&
        !progress(static_cast<double>(next) / std::max<std::size_t>(1, order.size())))
      return false;
    Candidate c;
    bool from_point = false;
    if (!candidates.empty()) {
      c = candidates.front();
      candidates.pop_front();
    } else if (next < order.size()) {
      const std::uint32_t j = order[next++];
      const CurvatureRecord& r = (*model_)[j];
      c = {positions_[j], (family == 0 ? r.d1 : r.d2).cast<double>(), j};
      from_point = true;
    } else
      break;
    ++report.seeds_tried;
    // A seed near a line of its family starts none (checked before the
    // projection: most seeds end here).
    const CurvatureRecord& rh = (*model_)[c.hint];
    const double k_across = family == 0 ? rh.k2 : rh.k1;
    if (cells_.anyNear(
            family, c.x.cast<float>(), seedSeparation(k_across, options), c.hint))
      continue;
    CurvatureLine line = from_point
                             ? trace(c.hint, family, options)
                             : traceAt(c.x, c.reference, c.hint, family, options);
    if (line.samples.size() < 2)
      continue;
    ++report.seeds_used;
    if (even) {
      double since = spacing; // a candidate pair at the first sample
      for (std::size_t k = 0; k < line.samples.size(); ++k) {
        const LineSample& s = line.samples[k];
        if (k > 0)
          since += (s.position - line.samples[k - 1].position).cast<double>().norm();
        if (since < 0.5 * spacing)
          continue;
        since = 0.0;
        const Eigen::Vector3d t = s.direction.cast<double>();
        const Eigen::Vector3d across = s.normal.cast<double>().cross(t).normalized();
        for (const double sign : {1.0, -1.0}) {
          Eigen::Vector3d x;
          if (candidateBeside(s, sign * across, spacing, family, options, x))
            candidates.push_back({x, t, s.site});
        }
      }
    }
    lines.push_back(std::move(line));
  }
  return true;
}

bool
LineTracerEngine::candidateBeside(const LineSample& s,
                                  const Eigen::Vector3d& across,
                                  double spacing,
                                  int family,
                                  const CurvatureLineTracerOptions& options,
                                  Eigen::Vector3d& x) const
{
  // The point of the surface at the distance `spacing` from the sample, on
  // the side `across`: the tangent offset lands nearer once projected on a
  // curved surface (by 27% at S = 1.1 r), so it is lengthened until the
  // projection is at the spacing (a few projections).
  const Eigen::Vector3d p = s.position.cast<double>();
  double reach = spacing;
  for (int it = 0; it < 4; ++it) {
    const Projection q = project(p + reach * across,
                                 s.direction.cast<double>(),
                                 s.site,
                                 family,
                                 model_->umbilicRegion(s.site),
                                 options);
    if (!q.ok)
      return false;
    x = q.position;
    const double got = (x - p).norm();
    if (!(got > 0.0) || std::abs(got - spacing) < 0.02 * spacing)
      return true;
    reach = std::min(reach * spacing / got, 4.0 * spacing);
  }
  return true;
}

bool
LineTracerEngine::traceNetwork(const CurvatureLineTracerOptions& given,
                               const ProgressCallback& progress,
                               std::vector<CurvatureLine>& lines,
                               CurvatureLineTracerReport& report)
{
  const CurvatureLineTracerOptions options = resolve(given);
  report.spacing = options.spacing;
  const std::vector<std::uint32_t> order = seedOrder(options.seed_region_radius);
  if (threads_ > 1) {
    if (!traceFamiliesAtOnce(order, options, progress, lines, report))
      return false;
  } else
    for (int family = 0; family < 2; ++family)
      if (!traceFamily(
              family, order, options, familyProgress(progress, family), lines, report))
        return false;
  for (int family = 0; family < 2; ++family)
    report.coverage[family] = coverage(family, options);
  return true;
}

bool
LineTracerEngine::traceFamiliesAtOnce(const std::vector<std::uint32_t>& order,
                                      const CurvatureLineTracerOptions& options,
                                      const ProgressCallback& progress,
                                      std::vector<CurvatureLine>& lines,
                                      CurvatureLineTracerReport& report)
{
  // A line meets lines of its own family only: its stops, its seed test and its
  // candidates query that family's registry, and the two registries are
  // separate. So family 1 is traced beside family 0 (on a second thread)
  // instead of after it, drawing ids from its own count; afterwards its ids
  // move past family 0's, as the serial order numbers them. Only the line cap
  // couples the families (family 1 may add max_lines less the lines before
  // it): where both families' lines together reach the cap, family 1 is traced
  // again after family 0. Either way the lines, ids, registry and counts are
  // the serial ones.
  // `progress` is called from the calling thread only (family 0's).
  std::vector<CurvatureLine> second;
  CurvatureLineTracerReport second_report;
  std::atomic<bool> stop{false};
  std::atomic<double> second_done{0.0};
  std::function<bool(double)> first_part, second_part;
  if (progress) {
    first_part = [&](double f) {
      if (stop.load() || !progress(0.5 * (f + second_done.load())))
        stop.store(true);
      return !stop.load();
    };
    second_part = [&](double f) {
      second_done.store(f);
      return !stop.load();
    };
  }
  split_ids_ = true;
  family_ids_[0] = lines_;
  family_ids_[1] = 0;
  bool ok[2] = {true, true};
#pragma omp parallel num_threads(2)
  {
    const int me = omp_get_thread_num();
    if (me == 0)
      ok[0] = traceFamily(0, order, options, first_part, lines, report);
    if (me == 1 || omp_get_num_threads() == 1)
      ok[1] = traceFamily(1, order, options, second_part, second, second_report);
  }
  split_ids_ = false;
  lines_ = family_ids_[0];
  if (!ok[0] || !ok[1])
    return false;
  const auto cap = static_cast<std::size_t>(std::max(options.max_lines, 0));
  if (lines.size() + second.size() >= cap) {
    // The cap may have stopped family 1 earlier in the serial order.
    cells_.clearSegments(1);
    return traceFamily(1, order, options, familyProgress(progress, 1), lines, report);
  }
  const std::uint32_t offset = lines_;
  for (CurvatureLine& line : second)
    line.id += offset;
  cells_.offsetLineIds(1, offset);
  lines_ += family_ids_[1];
  report.seeds_tried += second_report.seeds_tried;
  report.seeds_used += second_report.seeds_used;
  lines.insert(lines.end(),
               std::make_move_iterator(second.begin()),
               std::make_move_iterator(second.end()));
  return true;
}

double
LineTracerEngine::coverage(int family, const CurvatureLineTracerOptions& options) const
{
  const std::size_t n = positions_.size();
  std::vector<std::uint8_t> covered(n, 0), counted(n, 0);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(n); ++k) {
    const auto i = static_cast<std::size_t>(k);
    const CurvatureRecord& r = (*model_)[i];
    if (!cells_.valid(i) || !r.estimated())
      continue;
    counted[i] = 1;
    const double d = options.spacing > 0.0
                         ? options.spacing * spacing_
                         : separation(family == 0 ? r.k2 : r.k1, options);
    covered[i] = cells_.anyNear(
        family, positions_[i].cast<float>(), d, static_cast<std::uint32_t>(i));
  }
  std::size_t total = 0, hit = 0;
  for (std::size_t i = 0; i < n; ++i) {
    total += counted[i];
    hit += covered[i];
  }
  return total > 0 ? static_cast<double>(hit) / static_cast<double>(total) : 0.0;
}

} // namespace detail

// ---- Output ----------------------------------------------------------------------

void
linesToPolygonMesh(const std::vector<CurvatureLine>& lines, pcl::PolygonMesh& output)
{
  output = pcl::PolygonMesh();
  const char* names[] = {"x",
                         "y",
                         "z",
                         "normal_x",
                         "normal_y",
                         "normal_z",
                         "k_along",
                         "k_across",
                         "confidence",
                         "arc",
                         "line_id",
                         "family"};
  pcl::PCLPointCloud2& cloud = output.cloud;
  for (std::uint32_t f = 0; f < 12; ++f) {
    pcl::PCLPointField field;
    field.name = names[f];
    field.offset = 4 * f;
    field.datatype = f < 10 ? pcl::PCLPointField::FLOAT32 : pcl::PCLPointField::UINT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  cloud.point_step = 48;
  cloud.height = 1;
  cloud.is_dense = true;
  std::size_t count = 0;
  for (const CurvatureLine& line : lines)
    if (line.samples.size() >= 2)
      count += line.samples.size();
  cloud.width = static_cast<std::uint32_t>(count);
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.data.resize(cloud.row_step);
  std::size_t at = 0;
  for (const CurvatureLine& line : lines) {
    if (line.samples.size() < 2)
      continue;
    pcl::Vertices polyline;
    for (const LineSample& s : line.samples) {
      const float f[10] = {s.position.x(),
                           s.position.y(),
                           s.position.z(),
                           s.normal.x(),
                           s.normal.y(),
                           s.normal.z(),
                           s.k_along,
                           s.k_across,
                           s.confidence,
                           s.arc};
      const std::uint32_t u[2] = {line.id, static_cast<std::uint32_t>(line.family)};
      std::memcpy(&cloud.data[at * 48], f, sizeof(f));
      std::memcpy(&cloud.data[at * 48 + 40], u, sizeof(u));
      polyline.vertices.push_back(static_cast<pcl::index_t>(at));
      ++at;
    }
    if (line.closed)
      polyline.vertices.push_back(polyline.vertices.front());
    output.polygons.push_back(std::move(polyline));
  }
}

} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

// clang-format off
PCL_INSTANTIATE(CurvatureLineTracer,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif
