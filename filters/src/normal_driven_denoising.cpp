/// \file normal_driven_denoising.cpp
/// \brief The denoising energy, its gradient and the Ceres solve; explicit
/// instantiations of NormalDrivenDenoising for common point types. Users with
/// other point types define PCL_NO_PRECOMPILE.
#include <locus/common/lbfgs.h>
#include <locus/common/local_frame.h>
#include <locus/common/robust_statistics.h>
#include <locus/filters/impl/normal_driven_denoising.hpp>
#include <locus/filters/normal_denoising_energy.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {
namespace detail {

namespace {

bool
finite(const Eigen::Vector3d& p)
{
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

/// The weighted least-squares plane of the points `q[k]` with `pick(k)`,
/// weights `w[k]`: the weighted centroid and the covariance's least
/// eigenvector, turned to the side of `normal`, which it replaces (and `c`, the
/// plane's offset `centroid . normal`). False, leaving both, without weight or
/// a defined eigenvector.
template <typename Pick>
bool
weightedPlane(const std::vector<Eigen::Vector3d>& q,
              const std::vector<double>& w,
              Pick pick,
              Eigen::Vector3d& normal,
              double& c)
{
  double sw = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < q.size(); ++k)
    if (pick(k)) {
      sw += w[k];
      mean += w[k] * q[k];
    }
  if (!(sw > 0))
    return false;
  mean /= sw;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < q.size(); ++k)
    if (pick(k)) {
      const Eigen::Vector3d d = q[k] - mean;
      cov.noalias() += w[k] * d * d.transpose();
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  Eigen::Vector3d m = eig.eigenvectors().col(0);
  if (!m.allFinite() || m.norm() < 0.5)
    return false;
  m.normalize();
  normal = m.dot(normal) < 0 ? Eigen::Vector3d(-m) : m;
  c = mean.dot(normal);
  return true;
}

/// Heights of `rel` (positions relative to the centre) over the quadric of
/// `rec` (stage 1's tensor) on the unit normal `normal`: z = -x^T S x / 2 along
/// the normal (dN = S dp), S flipped with the normal. False without a finite
/// tensor.
bool
quadricHeights(const CurvatureRecord& rec,
               const Eigen::Vector3d& normal,
               const std::vector<Eigen::Vector3d>& rel,
               std::vector<double>& r)
{
  if (!rec.u.allFinite() || !rec.v.allFinite() || !std::isfinite(rec.s_uu) ||
      !std::isfinite(rec.s_uv) || !std::isfinite(rec.s_vv))
    return false;
  const Eigen::Vector3d fu = rec.u.cast<double>(), fv = rec.v.cast<double>();
  const double sgn =
      rec.w.allFinite() && rec.w.cast<double>().dot(normal) < 0 ? -1.0 : 1.0;
  r.resize(rel.size());
  for (std::size_t k = 0; k < rel.size(); ++k) {
    const double x = rel[k].dot(fu), y = rel[k].dot(fv);
    const double quad =
        -0.5 * sgn * (rec.s_uu * x * x + 2.0 * rec.s_uv * x * y + rec.s_vv * y * y);
    r[k] = rel[k].dot(normal) - quad;
  }
  return true;
}

} // namespace

NormalDenoisingEnergy::NormalDenoisingEnergy(
    const std::vector<Eigen::Vector3d>& positions,
    const std::vector<std::uint8_t>& free,
    const CurvatureModel& model,
    const std::vector<std::uint8_t>& centre_ok,
    double spacing,
    const NormalDenoisingOptions& options,
    unsigned int threads,
    const std::vector<Eigen::Vector3d>& candidates,
    const std::vector<std::uint8_t>& crease_seeds,
    bool choice_only) :
    start_(positions),
    candidates_(candidates),
    spacing_(spacing > 0 && std::isfinite(spacing) ? spacing : 1.0),
    epsilon_(options.epsilon),
    sqrt_epsilon_(std::sqrt(options.epsilon)),
    threads_(threads == 0 ? 1 : threads)
{
  const std::size_t n = positions.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Unit corrected normals; the targets start as them.
  targets_.assign(n, Eigen::Vector3d::Constant(nan));
  std::vector<std::uint8_t> centre(n, 0);
  for (std::size_t i = 0; i < n && i < model.size(); ++i) {
    if (!model[i].estimated() || !finite(positions[i]))
      continue;
    const Eigen::Vector3d nrm = model[i].corrected_normal.cast<double>();
    const double len = nrm.norm();
    if (!std::isfinite(len) || len < 1e-12)
      continue;
    targets_[i] = nrm / len;
    centre[i] = centre_ok[i];
  }
  noise_neighbours_ = options.noise_neighbours > 0
                          ? static_cast<std::size_t>(options.noise_neighbours)
                          : 0;
  if (options.noise_scale > 0 && std::isfinite(options.noise_scale))
    noise_scale_ = options.noise_scale;
  // The crease zone: the seeds (coherent edge points of the previous outer
  // iteration), grown `crease_zone_hops` times by the operating regions.
  if (options.crease_options.zones && crease_seeds.size() == n) {
    zone_.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i)
      zone_[i] = crease_seeds[i] ? 1 : 0;
    for (int hop = 0; hop < options.crease_options.zone_hops; ++hop) {
      std::vector<std::uint8_t> grown(zone_);
      for (std::size_t i = 0; i < n && i < model.size(); ++i)
        if (!zone_[i])
          for (std::uint32_t j : model.regionIndices(i))
            if (j < n && zone_[j]) {
              grown[i] = 1;
              break;
            }
      zone_.swap(grown);
    }
    for (std::uint8_t z : zone_)
      zone_points_ += z;
  }
  std::vector<double> offset(n, 0.0);
  std::vector<std::uint8_t> crease_centre(n, 0);
  const bool crease = options.crease_targets;
  if (crease)
    chooseCreaseTargets(positions, model, centre, offset, crease_centre, options);
  refine_scale_ = options.crease_options.refine_scale;
  support_scales_ = options.crease_options.support_scales;
  snap_reach_ = options.crease_options.snap_reach;
  // A trial energy (choice_only) stops at its targets and edge points.
  if (choice_only)
    return;
  const double support = options.crease_options.support_scales * noise_scale_;

  const bool along = options.motion == DenoisingMotion::AlongNormal;
  bounded_ = options.motion == DenoisingMotion::Bounded;
  dims_ = along ? 1 : 3;
  if (bounded_) {
    tangent_bound_ = options.tangent_bound;
    if (options.normal_bound > 0)
      normal_bound_ = options.normal_bound;
    else {
      if (!(noise_scale_ > 0))
        estimateNoiseScale(positions, model, centre);
      normal_bound_ = std::max(4.0 * noise_scale_ / spacing_, 1.0);
    }
  }
  variable_.assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (!free[i] || !finite(positions[i]))
      continue;
    if (along || bounded_) {
      if (!targets_[i].allFinite())
        continue;
      if (bounded_) {
        Eigen::Vector3d u, v;
        const bool edge = twoFace(i);
        if (edge) {
          // Along the edge the tangential bound; across it, in the first face,
          // the normal bound: the point may have to reach the edge line.
          u = edge_dir_[i];
          v = u.cross(targets_[i]).normalized();
        } else
          tangentBasis(targets_[i], u, v);
        directions_.push_back(u);
        directions_.push_back(v);
        wide_.push_back(edge ? 1 : 0);
      }
      directions_.push_back(targets_[i]);
    }
    variable_[i] = static_cast<std::int32_t>(free_points_.size());
    free_points_.push_back(static_cast<std::uint32_t>(i));
  }

  const bool transport = options.transport_targets;
  transport_ = transport;
  // Fans: the centre is slot 0, its minimum neighbourhood the further slots.
  const double min_angle = options.min_angle * kPi / 180.0;
  const double max_angle = options.max_angle * kPi / 180.0;
  slot_offsets_.push_back(0);
  tri_offsets_.push_back(0);
  std::vector<std::uint32_t> slots;
  std::vector<Eigen::Vector3d> dirs;
  std::vector<float> conf;
  std::vector<std::uint8_t> faces;
  std::vector<std::uint32_t> fan;
  std::vector<std::pair<double, std::uint32_t>> near;
  const double cos_turn = std::cos(options.crease_options.min_turn * kPi / 180.0);
  for (std::size_t i = 0; i < n && i < model.size(); ++i) {
    if (!centre[i])
      continue;
    const CurvatureRecord& rec = model[i];
    const Eigen::Vector3d ni = targets_[i];
    slots.assign(1, static_cast<std::uint32_t>(i));
    dirs.assign(1, Eigen::Vector3d::Zero());
    conf.assign(1, 1.f);
    double mean_weight = 0.0;
    if (options.use_fit_weights) {
      const auto rw = model.regionWeights(i);
      for (float w : rw)
        mean_weight += w;
      mean_weight = rw.empty() ? 0.0 : mean_weight / static_cast<double>(rw.size());
    }
    const bool edge = twoFace(i);
    const Eigen::Vector3d nb = edge ? second_[i] : ni;
    faces.assign(1, 3);
    // Crease-aware centres: the `crease_fan_points` nearest region points
    // (ties by index), others the minimum neighbourhood.
    fan.clear();
    if (crease_centre[i] && options.crease_options.fan_points > 0) {
      near.clear();
      for (std::uint32_t j : model.regionIndices(i))
        if (j != i && j < n && finite(positions[j]))
          near.emplace_back((positions[j] - positions[i]).squaredNorm(), j);
      const std::size_t keep =
          std::min(near.size(), static_cast<std::size_t>(options.crease_options.fan_points));
      std::partial_sort(
          near.begin(), near.begin() + static_cast<std::ptrdiff_t>(keep), near.end());
      for (std::size_t q = 0; q < keep; ++q)
        fan.push_back(near[q].second);
    } else
      for (std::uint32_t j : model.minimumNeighbourhood(i))
        fan.push_back(j);
    for (std::uint32_t j : fan) {
      if (j == i || j >= n || !finite(positions[j]) ||
          std::find(slots.begin(), slots.end(), j) != slots.end())
        continue;
      Eigen::Vector3d d = positions[j] - positions[i];
      // Crease-aware fans: only neighbours the centre's plane supports (at an
      // edge point: either face's plane; bit 1 the first face, bit 2 the
      // second).
      std::uint8_t face = 1;
      if (crease_centre[i]) {
        face = std::abs(d.dot(ni) - offset[i]) <= support ? 1 : 0;
        if (edge && std::abs(d.dot(nb) - second_offset_[i]) <= support)
          face |= 2;
        if (!face)
          continue;
      }
      slots.push_back(j);
      dirs.push_back(d);
      faces.push_back(face);
      float c = 1.f;
      if (options.use_fit_weights && mean_weight > 0)
        c = static_cast<float>(
            std::min(1.0, model.weight(i, j) / (0.25 * mean_weight)));
      if (options.normal_gate > 0 && model[j].estimated()) {
        const Eigen::Vector3d nj =
            model[j].corrected_normal.cast<double>().normalized();
        const double angle = std::acos(std::clamp(nj.dot(ni), -1.0, 1.0));
        const double lo = 0.5 * options.normal_gate * kPi / 180.0;
        const double hi = options.normal_gate * kPi / 180.0;
        const double r = std::clamp((hi - angle) / (hi - lo), 0.0, 1.0);
        c *= static_cast<float>(r * r * (3.0 - 2.0 * r));
      }
      conf.push_back(c);
    }
    const std::size_t tri_begin = triangles_.size();
    // Transport by the tensor only where the target is (near) the corrected
    // normal: a retargeted centre's target is a face's plane (flat), and an
    // edge point's are two.
    const Eigen::Vector3d own = rec.corrected_normal.cast<double>().normalized();
    const bool near_own = !crease_centre[i] || (!edge && ni.dot(own) > cos_turn);
    const bool curved = transport && near_own && rec.u.allFinite() &&
                        rec.v.allFinite() && std::isfinite(rec.s_uu) &&
                        std::isfinite(rec.s_uv) && std::isfinite(rec.s_vv);
    Eigen::Vector3d fu = Eigen::Vector3d::Zero(), fv = Eigen::Vector3d::Zero();
    double s_uu = 0.0, s_uv = 0.0, s_vv = 0.0;
    if (curved) {
      fu = rec.u.cast<double>();
      fv = rec.v.cast<double>();
      // The tensor belongs to the frame (u, v, w); with the target oriented
      // against w, dn flips with it.
      const double sgn =
          rec.w.allFinite() && rec.w.cast<double>().dot(ni) < 0 ? -1.0 : 1.0;
      s_uu = sgn * rec.s_uu;
      s_uv = sgn * rec.s_uv;
      s_vv = sgn * rec.s_vv;
    }
    for (std::uint8_t f = 0; f < (edge ? 2 : 1); ++f)
      for (std::size_t a = 1; a < slots.size(); ++a)
        for (std::size_t b = a + 1; b < slots.size(); ++b) {
          // Both neighbours on face f; directions in that face's plane.
          const std::uint8_t bit = static_cast<std::uint8_t>(1u << f);
          if (!(faces[a] & faces[b] & bit))
            continue;
          const Eigen::Vector3d& nf = f ? nb : ni;
          const Eigen::Vector3d da = dirs[a] - dirs[a].dot(nf) * nf;
          const Eigen::Vector3d db = dirs[b] - dirs[b].dot(nf) * nf;
          if (da.squaredNorm() <= 0 || db.squaredNorm() <= 0)
            continue;
          const double angle = std::atan2(nf.dot(da.cross(db)), da.dot(db));
          const double mag = std::abs(angle);
          if (mag < min_angle || mag > max_angle)
            continue;
          DenoisingTriangle t;
          t.j = static_cast<std::uint8_t>(a);
          t.k = static_cast<std::uint8_t>(b);
          t.face = f;
          t.sign = angle > 0 ? 1 : -1;
          t.weight = conf[a] * conf[b];
          if (!(t.weight > 0.f))
            continue;
          triangles_.push_back(t);
          if (transport) {
            // The target normal transported from p_i to the triangle's
            // centroid by the fitted tensor (dn = S dp, stage 1's model), so
            // that a triangle inscribed in a curved surface is not asked to
            // be parallel to the tangent plane at p_i (which flattens it).
            Eigen::Vector3d target = nf;
            if (curved) {
              const Eigen::Vector3d c = (dirs[a] + dirs[b]) / 3.0;
              const double cu = c.dot(fu), cv = c.dot(fv);
              const Eigen::Vector3d dn =
                  (s_uu * cu + s_uv * cv) * fu + (s_uv * cu + s_vv * cv) * fv;
              const Eigen::Vector3d m = nf + dn;
              if (m.allFinite() && m.norm() > 0.5)
                target = m.normalized();
            }
            tri_normals_.push_back(target);
          }
        }
    if (triangles_.size() == tri_begin)
      continue;
    centres_.push_back(static_cast<std::uint32_t>(i));
    normals_.push_back(ni);
    second_normals_.push_back(nb);
    const double hi = std::isfinite(rec.h) && rec.h > 0 ? rec.h : 2.0 * spacing_;
    area_scale_.push_back(std::max(options.degenerate_area, 1e-12) * hi * hi);
    slots_.insert(slots_.end(), slots.begin(), slots.end());
    slot_offsets_.push_back(slots_.size());
    tri_offsets_.push_back(triangles_.size());
  }

  // Gather lists: the slots of each variable, ascending (a fixed order).
  gather_offsets_.assign(free_points_.size() + 1, 0);
  for (std::uint32_t p : slots_)
    if (variable_[p] >= 0)
      ++gather_offsets_[static_cast<std::size_t>(variable_[p]) + 1];
  for (std::size_t v = 0; v < free_points_.size(); ++v)
    gather_offsets_[v + 1] += gather_offsets_[v];
  gather_.resize(gather_offsets_.back());
  std::vector<std::uint64_t> fill(gather_offsets_.begin(), gather_offsets_.end() - 1);
  for (std::size_t s = 0; s < slots_.size(); ++s) {
    const std::int32_t v = variable_[slots_[s]];
    if (v >= 0)
      gather_[fill[static_cast<std::size_t>(v)]++] = s;
  }
  slot_gradient_.assign(3 * slots_.size(), 0.0);
  centre_energy_.assign(centres_.size(), 0.0);
  current_ = start_;
}

void
NormalDenoisingEnergy::estimateNoiseScale(const std::vector<Eigen::Vector3d>& positions,
                                          const CurvatureModel& model,
                                          const std::vector<std::uint8_t>& centre)
{
  const std::size_t n = positions.size();
  const auto nn = static_cast<std::ptrdiff_t>(n);
  auto median = [](std::vector<double>& v) {
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
  };
  // The robust noise scale: 1.4826 times the median over centres of the
  // median absolute deviation of the heights of the region's nearest
  // `noise_neighbours` points over the plane of the corrected normal (edge
  // points, where that plane is wrong, are a minority; the nearest points,
  // because on a CAD part most whole regions reach across a crease: fandisk at
  // 0.25 h, the whole region gave twice the true noise).
  std::vector<double> mad(n, std::numeric_limits<double>::quiet_NaN());
#pragma omp parallel num_threads(threads_)
  {
    std::vector<double> r;
    std::vector<std::pair<double, double>> near;
#pragma omp for schedule(dynamic, 256)
    for (std::ptrdiff_t ii = 0; ii < nn; ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      if (!centre[i])
        continue;
      r.clear();
      near.clear();
      for (std::uint32_t j : model.regionIndices(i))
        if (j < n && finite(positions[j]))
          near.emplace_back((positions[j] - positions[i]).squaredNorm(),
                            (positions[j] - positions[i]).dot(targets_[i]));
      const std::size_t keep = noise_neighbours_;
      if (keep > 0 && near.size() > keep) {
        std::nth_element(near.begin(), near.begin() + keep, near.end());
        near.resize(keep);
      }
      for (const auto& q : near)
        r.push_back(q.second);
      if (r.size() < 3)
        continue;
      const double c = median(r);
      for (double& x : r)
        x = std::abs(x - c);
      mad[i] = median(r);
    }
  }
  std::vector<double> all;
  for (double m : mad)
    if (std::isfinite(m))
      all.push_back(m);
  if (all.empty())
    return;
  noise_scale_ = std::max(1.4826 * median(all), 0.05 * spacing_);
}

void
NormalDenoisingEnergy::chooseCreaseTargets(
    const std::vector<Eigen::Vector3d>& positions,
    const CurvatureModel& model,
    const std::vector<std::uint8_t>& centre,
    std::vector<double>& offset,
    std::vector<std::uint8_t>& crease_centre,
    const NormalDenoisingOptions& options)
{
  const int rounds = options.crease_options.rounds;
  const double margin = options.crease_options.margin;
  const double gate = options.crease_options.gate;
  const bool anchor_planes = options.crease_options.anchor;
  const bool refine = options.crease_options.refine;
  const bool wedge = options.crease_options.wedge;
  const double support_scales = options.crease_options.support_scales;
  const bool two_face = options.crease_options.wedge && options.crease_options.two_face;
  const double min_turn_degrees = options.crease_options.min_turn;
  const std::size_t n = positions.size();
  const auto nn = static_cast<std::ptrdiff_t>(n);
  auto median = [](std::vector<double>& v) {
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return *mid;
  };
  if (!(noise_scale_ > 0))
    estimateNoiseScale(positions, model, centre);
  if (!(noise_scale_ > 0))
    return;
  const double inv_s2 = 1.0 / (noise_scale_ * noise_scale_);
  const bool anchor = anchor_planes;

  // Per centre: the candidate normal (its own target first, then those of its
  // region within 90 degrees of it) of the best-fitting plane, score sum_j
  // rho((h_j - c) / s), rho(x) = x^2 / (1 + x^2), c the median height; the
  // first best candidate wins ties. Repeated `rounds` times, each round's
  // candidates the previous round's choices, so that face normals from beyond
  // the smeared band reach the points at the crease.
  const std::vector<Eigen::Vector3d> corrected(targets_);
  std::vector<Eigen::Vector3d> chosen(targets_);
  const double s = noise_scale_;
  // Two Geman-McClure weighted mean steps of the heights from `c` (weights
  // w(x) = 1 / (1 + x^2)^2, x = (h - c) / s), bounded to [lo, hi].
  auto robustOffset =
      [&](const std::vector<double>& heights, double c, double lo, double hi) {
        for (int step = 0; step < 2; ++step) {
          double sw = 0.0, swr = 0.0;
          for (double x : heights) {
            const double e2 = (x - c) * (x - c) * inv_s2;
            const double w = 1.0 / ((1.0 + e2) * (1.0 + e2));
            sw += w;
            swr += w * x;
          }
          if (sw > 0)
            c = std::clamp(swr / sw, lo, hi);
        }
        return c;
      };
  // sum_k rho((h_k - c) / s), rho(x) = x^2 / (1 + x^2).
  auto misfit = [&](const std::vector<double>& heights, double c) {
    double score = 0.0;
    for (double x : heights) {
      const double e2 = (x - c) * (x - c) * inv_s2;
      score += e2 / (1.0 + e2);
    }
    return score;
  };
  auto planeScore = [&](const std::vector<Eigen::Vector3d>& rel,
                        const Eigen::Vector3d& t,
                        std::vector<double>& r,
                        std::vector<double>& sorted,
                        double& c) {
    r.resize(rel.size());
    for (std::size_t k = 0; k < rel.size(); ++k)
      r[k] = rel[k].dot(t);
    if (anchor) {
      // The plane through the centre: its offset is the Geman-McClure weighted
      // mean height near 0, limited to 2 noise scales.
      c = robustOffset(r, 0.0, -2.0 * s, 2.0 * s);
    } else {
      sorted = r;
      c = median(sorted);
    }
    return misfit(r, c);
  };
  // Only centres whose own plane fits poorly (mean rho above `gate` times the
  // median over centres) look for another normal: on smooth shapes the own
  // plane's misfit is curvature, alike everywhere, and a tilted neighbour's
  // plane could fit a flank better.
  std::vector<double> own_fit(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<double> quadric_fit(n, std::numeric_limits<double>::quiet_NaN());
  const double quadric_gate = options.crease_options.quadric_gate;
#pragma omp parallel num_threads(threads_)
  {
    std::vector<double> r, sorted;
    std::vector<Eigen::Vector3d> rel;
#pragma omp for schedule(dynamic, 128)
    for (std::ptrdiff_t ii = 0; ii < nn; ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      if (!centre[i])
        continue;
      rel.clear();
      for (std::uint32_t j : model.regionIndices(i))
        if (j < n && finite(positions[j]))
          rel.push_back(positions[j] - positions[i]);
      if (rel.size() < 3)
        continue;
      double c = 0.0;
      own_fit[i] =
          planeScore(rel, targets_[i], r, sorted, c) / static_cast<double>(rel.size());
      offset[i] = c;
      // The misfit of the fitted quadric (stage 1's tensor on the centre's
      // normal): what the smooth model leaves unexplained.
      if (quadric_gate > 0 && quadricHeights(model[i], targets_[i], rel, r)) {
        const double cq = robustOffset(r, 0.0, -2.0 * s, 2.0 * s);
        quadric_fit[i] = misfit(r, cq) / static_cast<double>(rel.size());
      }
    }
  }
  std::vector<double> fits;
  for (double f : own_fit)
    if (std::isfinite(f))
      fits.push_back(f);
  if (fits.empty())
    return;
  // The lower quartile: where a third of the points are near creases (CAD
  // parts), the median is already a crease's misfit.
  const auto quartile = fits.begin() + static_cast<std::ptrdiff_t>(fits.size() / 4);
  std::nth_element(fits.begin(), quartile, fits.end());
  const double fit_limit = gate * *quartile;
  // Pure Gaussian noise of scale s leaves E[x^2 / (1 + x^2)] = 0.344 per
  // point (x = N(0, 1)): the quadric gate's unit.
  constexpr double kNoiseMisfit = 0.3443;
  const bool zones = zone_.size() == n;
  for (std::size_t i = 0; i < n; ++i) {
    crease_centre[i] = gate > 0 && !(zones && zone_[i]) ? own_fit[i] > fit_limit
                                                        : std::isfinite(own_fit[i]);
    if (quadric_gate > 0 && std::isfinite(quadric_fit[i]))
      crease_centre[i] =
          crease_centre[i] && quadric_fit[i] > quadric_gate * kNoiseMisfit;
  }
  // A robust plane fit from a candidate: Geman-McClure weights of the heights
  // over the current plane (scale s), the weighted centroid and covariance,
  // the normal its least eigenvector; three steps.
  const double refine_scale =
      options.crease_options.refine_scale;
  const double inv_r2 = inv_s2 / (refine_scale * refine_scale);
  auto refinePlane =
      [&](const std::vector<Eigen::Vector3d>& rel, Eigen::Vector3d& normal, double& c) {
        std::vector<double> w(rel.size());
        for (int step = 0; step < 3; ++step) {
          for (std::size_t k = 0; k < rel.size(); ++k) {
            const double e = rel[k].dot(normal) - c;
            const double e2 = e * e * inv_r2;
            w[k] = 1.0 / ((1.0 + e2) * (1.0 + e2));
          }
          if (!weightedPlane(
                  rel, w, [](std::size_t) { return true; }, normal, c))
            return;
        }
      };
  // The two-plane (wedge) side test. The chosen plane A explains the region
  // but for its outliers; the best candidate tilted by more than 25 degrees
  // from A, fitted to those outliers, is the other face B (if it explains at
  // least 5 of them). The faces are the half-planes of A and B bounded by their
  // line of intersection, on the side of their own inliers; the centre takes
  // the face it is nearer to. Near an edge the majority of the region decides
  // which plane fits best, while the nearer face is the one the centre's
  // closest true surface point lies on.
  const double cos_apart = std::cos(25.0 * kPi / 180.0);
  const double cos_turn = std::cos(min_turn_degrees * kPi / 180.0);
  const double band = support_scales * s;
  const double wedge_band = options.crease_options.wedge_band * s;
  const double wedge_share = options.crease_options.wedge_share;
  const double line_band = std::max(options.crease_options.line_band * s, spacing_);
  const double line_share = options.crease_options.line_share;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (two_face) {
    second_.assign(n, Eigen::Vector3d::Constant(nan));
    second_offset_.assign(n, 0.0);
    edge_dir_.assign(n, Eigen::Vector3d::Constant(nan));
    line_point_.assign(n, Eigen::Vector3d::Constant(nan));
  }
  auto chooseWedgeSide = [&](const std::vector<Eigen::Vector3d>& rel,
                             Eigen::Vector3d& na,
                             double& ca,
                             std::size_t i,
                             std::vector<Eigen::Vector3d>& outl,
                             std::vector<double>& hs) {
    outl.clear();
    Eigen::Vector3d mean_a = Eigen::Vector3d::Zero();
    std::size_t count_a = 0;
    for (const auto& q : rel) {
      if (std::abs(q.dot(na) - ca) > wedge_band)
        outl.push_back(q);
      else {
        mean_a += q;
        ++count_a;
      }
    }
    if (outl.size() < 5 || count_a < 5)
      return;
    mean_a /= static_cast<double>(count_a);
    double best_b = std::numeric_limits<double>::infinity(), cb = 0.0;
    Eigen::Vector3d nb = Eigen::Vector3d::Zero();
    auto tryB = [&](const Eigen::Vector3d& t) {
      if (!t.allFinite() || std::abs(t.dot(na)) > cos_apart)
        return;
      hs.resize(outl.size());
      for (std::size_t k = 0; k < outl.size(); ++k)
        hs[k] = outl[k].dot(t);
      std::vector<double> tmp(hs);
      const double inf = std::numeric_limits<double>::infinity();
      const double c = robustOffset(hs, median(tmp), -inf, inf);
      const double score = misfit(hs, c);
      if (score < best_b) {
        best_b = score;
        nb = t;
        cb = c;
      }
    };
    for (std::uint32_t j : model.regionIndices(i))
      if (j != i && j < n)
        tryB(targets_[j]);
    if (!std::isfinite(best_b))
      return;
    if (refine)
      refinePlane(outl, nb, cb);
    Eigen::Vector3d mean_b = Eigen::Vector3d::Zero();
    std::size_t count_b = 0;
    for (const auto& q : outl)
      if (std::abs(q.dot(nb) - cb) <= wedge_band) {
        mean_b += q;
        ++count_b;
      }
    // A genuine wedge: the second face holds a real share of the region, and
    // the two faces together explain most of it (on a smooth surface with a
    // small noise scale, a tilted plane explains a sliver, and the union little).
    const auto m = static_cast<double>(rel.size());
    if (count_b < 5 || static_cast<double>(count_b) < wedge_share * m ||
        static_cast<double>(count_a + count_b) < 0.8 * m)
      return;
    mean_b /= static_cast<double>(count_b);
    const double g = na.dot(nb);
    const double det = 1.0 - g * g;
    if (!(det > 1e-6))
      return;
    Eigen::Vector3d l = na.cross(nb).normalized();
    const Eigen::Vector3d x0 = ((ca - g * cb) / det) * na + ((cb - g * ca) / det) * nb;
    Eigen::Vector3d ua = l.cross(na), ub = l.cross(nb);
    if ((mean_a - x0).dot(ua) < 0)
      ua = -ua;
    if ((mean_b - x0).dot(ub) < 0)
      ub = -ub;
    // The centre is the origin of `rel`.
    const Eigen::Vector3d p = -x0;
    const Eigen::Vector3d off_line = p - p.dot(l) * l;
    const double to_line = off_line.norm();
    const double da = p.dot(ua) >= 0 ? std::abs(ca) : to_line;
    const double db = p.dot(ub) >= 0 ? std::abs(cb) : to_line;
    if (db < da) {
      std::swap(na, nb);
      std::swap(ca, cb);
    }
    // A centre within the noise band of the edge line belongs to both faces.
    // A sharp edge has points on its line; a rounded one (a fillet, which two
    // planes also explain) leaves the line empty, its surface a sagitta away.
    bool on_line = true;
    if (line_share > 0) {
      std::size_t near_line = 0;
      for (const auto& q : rel) {
        const Eigen::Vector3d dq = q - x0;
        near_line += (dq - dq.dot(l) * l).norm() <= line_band;
      }
      on_line = static_cast<double>(near_line) >= line_share * m;
    }
    if (two_face && to_line <= band && on_line) {
      line_point_[i] = x0;
      second_[i] = nb;
      second_offset_[i] = cb;
      edge_dir_[i] = l;
    }
  };
  // The local set of the choice: it grows as (s / (crease_points_noise h))^2.
  std::size_t local_points = 0;
  if (options.crease_options.points > 0) {
    const double ratio = options.crease_options.points_noise > 0
                             ? s / (options.crease_options.points_noise * spacing_)
                             : 1.0;
    local_points =
        static_cast<std::size_t>(options.crease_options.points * std::max(1.0, ratio * ratio));
  }
  for (int round = 0; round < rounds; ++round) {
#pragma omp parallel num_threads(threads_)
    {
      std::vector<double> r, sorted, hs;
      std::vector<Eigen::Vector3d> rel, outl;
#pragma omp for schedule(dynamic, 128)
      for (std::ptrdiff_t ii = 0; ii < nn; ++ii) {
        const auto i = static_cast<std::size_t>(ii);
        if (!centre[i] || !crease_centre[i])
          continue;
        rel.clear();
        for (std::uint32_t j : model.regionIndices(i))
          if (j < n && finite(positions[j]))
            rel.push_back(positions[j] - positions[i]);
        // The nearest `local_points` (a stable sort: ties keep the region's
        // order).
        if (local_points > 0 && rel.size() > local_points) {
          std::stable_sort(rel.begin(),
                           rel.end(),
                           [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
                             return a.squaredNorm() < b.squaredNorm();
                           });
          rel.resize(local_points);
        }
        if (rel.size() < 3)
          continue;
        const Eigen::Vector3d& own = targets_[i];
        double best_score = std::numeric_limits<double>::infinity();
        double best_offset = 0.0;
        Eigen::Vector3d best = own;
        auto consider = [&](const Eigen::Vector3d& t) {
          double c = 0.0;
          const double score = planeScore(rel, t, r, sorted, c);
          if (score < best_score) {
            best_score = score;
            best_offset = c;
            best = t;
          }
        };
        consider(own);
        // Another normal must fit clearly better than the centre's own.
        best_score *= 1.0 - (zones && zone_[i] ? options.crease_options.zone_margin : margin);
        // Candidates turned by at least `min_turn` from the centre's own: near
        // a crease the faces are far apart, while on a smooth patch a slightly
        // tilted neighbour's plane can fit a little better by chance (a clean
        // 4k sphere: 339 points retargeted without this, 0.052 h RMS motion;
        // with 10 degrees 0.049 h).
        for (std::uint32_t j : model.regionIndices(i))
          if (j != i && j < n && targets_[j].allFinite() &&
              targets_[j].dot(corrected[i]) > 0 && targets_[j].dot(own) <= cos_turn)
            consider(targets_[j]);
        if (candidates_.size() == n)
          for (std::uint32_t j : model.regionIndices(i))
            if (j < n && candidates_[j].allFinite()) {
              const Eigen::Vector3d t = candidates_[j].dot(corrected[i]) < 0
                                            ? Eigen::Vector3d(-candidates_[j])
                                            : candidates_[j];
              if (t.dot(own) <= cos_turn)
                consider(t);
            }
        if (refine)
          refinePlane(rel, best, best_offset);
        if (two_face) {
          second_[i] = Eigen::Vector3d::Constant(nan);
          edge_dir_[i] = Eigen::Vector3d::Constant(nan);
          line_point_[i] = Eigen::Vector3d::Constant(nan);
        }
        if (wedge)
          chooseWedgeSide(rel, best, best_offset, i, outl, hs);
        if (best.dot(corrected[i]) < 0)
          best = -best, best_offset = -best_offset;
        if (two_face && second_[i].allFinite() && second_[i].dot(corrected[i]) < 0) {
          second_[i] = -second_[i];
          second_offset_[i] = -second_offset_[i];
        }
        chosen[i] = best;
        offset[i] = best_offset;
      }
    }
    targets_ = chosen;
  }
  retargeted_ = 0;
  for (std::size_t i = 0; i < n; ++i)
    retargeted_ += centre[i] && targets_[i] != corrected[i];
}

void
NormalDenoisingEnergy::snapEdgePoints(std::vector<Eigen::Vector3d>& out,
                                      const CurvatureModel& model,
                                      const std::vector<Eigen::Vector3d>& origin,
                                      double limit,
                                      const std::vector<std::uint8_t>& unlimited) const
{
  const std::size_t n = out.size();
  if (second_.size() != n || line_point_.size() != n || origin.size() != n ||
      !(noise_scale_ > 0) || !(limit >= 0))
    return;
  const std::vector<Eigen::Vector3d> in = out;
  const double scale = refine_scale_ * noise_scale_;
  const double inv = 1.0 / (scale * scale);
  const double reach = snap_reach_ * noise_scale_;
  const auto nn = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel num_threads(threads_)
  {
    std::vector<Eigen::Vector3d> rel;
    std::vector<double> weight;
    std::vector<std::uint8_t> side;
#pragma omp for schedule(dynamic, 64)
    for (std::ptrdiff_t ii = 0; ii < nn; ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      if (!twoFace(i) || variable_[i] < 0 || !line_point_[i].allFinite() ||
          !finite(in[i]))
        continue;
      // The two faces as chosen at the start of this outer iteration, their
      // line carried to the moved centre.
      Eigen::Vector3d na = targets_[i], nb = second_[i];
      const Eigen::Vector3d line = start_[i] + line_point_[i] - in[i];
      double ca = line.dot(na), cb = line.dot(nb);
      rel.clear();
      for (std::uint32_t j : model.regionIndices(i))
        if (j < n && finite(in[j]))
          rel.push_back(in[j] - in[i]);
      weight.resize(rel.size());
      side.resize(rel.size());
      bool ok = true;
      // Four steps: each point on the nearer plane, Geman-McClure weights of
      // its residual, each plane refitted by weighted PCA.
      for (int step = 0; step < 4 && ok; ++step) {
        for (std::size_t k = 0; k < rel.size(); ++k) {
          const double ea = rel[k].dot(na) - ca, eb = rel[k].dot(nb) - cb;
          side[k] = std::abs(ea) <= std::abs(eb) ? 0 : 1;
          const double e2 = (side[k] ? eb * eb : ea * ea) * inv;
          weight[k] = 1.0 / ((1.0 + e2) * (1.0 + e2));
        }
        ok = weightedPlane(
                 rel, weight, [&](std::size_t k) { return side[k] == 0; }, na, ca) &&
             weightedPlane(
                 rel, weight, [&](std::size_t k) { return side[k] == 1; }, nb, cb);
      }
      const double g = na.dot(nb);
      const double det = 1.0 - g * g;
      // Faces at least 13 degrees apart; the line within the noise band.
      if (!ok || !(det > 0.05))
        continue;
      // The line's point nearest the centre (the origin of `rel`).
      const Eigen::Vector3d x0 =
          ((ca - g * cb) / det) * na + ((cb - g * ca) / det) * nb;
      if (!x0.allFinite() || x0.norm() > reach)
        continue;
      // The largest step t x0, t in [0, 1], that keeps the point within
      // `limit` of its input position: |d + t x0| <= limit, d = in - origin.
      const Eigen::Vector3d d = in[i] - origin[i];
      const double a = x0.squaredNorm(), b = d.dot(x0),
                   c = d.squaredNorm() - limit * limit;
      double t = 1.0;
      const bool free_move = unlimited.size() == n && unlimited[i];
      if (!free_move && (d + x0).squaredNorm() > limit * limit) {
        const double disc = b * b - a * c;
        t = disc >= 0 && a > 0 ? std::clamp((-b + std::sqrt(disc)) / a, 0.0, 1.0) : 0.0;
      }
      out[i] = in[i] + t * x0;
    }
  }
}

std::vector<std::uint8_t>
NormalDenoisingEnergy::coherentEdgePoints(const CurvatureModel& model,
                                          double angle_degrees,
                                          int support) const
{
  const std::size_t n = start_.size();
  std::vector<std::uint8_t> out(n, 0);
  if (second_.size() != n || edge_dir_.size() != n || line_point_.size() != n ||
      !(noise_scale_ > 0))
    return out;
  const double cos_angle = std::cos(angle_degrees * kPi / 180.0);
  const double band = support_scales_ * noise_scale_;
  for (std::size_t i = 0; i < n && i < model.size(); ++i) {
    if (!twoFace(i) || !edge_dir_[i].allFinite() || !line_point_[i].allFinite())
      continue;
    const Eigen::Vector3d& l = edge_dir_[i];
    const Eigen::Vector3d x = start_[i] + line_point_[i];
    int agree = 0;
    for (std::uint32_t j : model.regionIndices(i)) {
      if (j == i || j >= n || !twoFace(j) || !edge_dir_[j].allFinite() ||
          !line_point_[j].allFinite() || std::abs(edge_dir_[j].dot(l)) < cos_angle)
        continue;
      const Eigen::Vector3d d = start_[j] + line_point_[j] - x;
      if ((d - d.dot(l) * l).norm() <= band)
        ++agree;
    }
    out[i] = agree >= support ? 1 : 0;
  }
  return out;
}

void
NormalDenoisingEnergy::positions(const double* x,
                                 std::vector<Eigen::Vector3d>& out) const
{
  out = start_;
  for (std::size_t v = 0; v < free_points_.size(); ++v)
    out[free_points_[v]] += displacement(x, v);
}

bool
NormalDenoisingEnergy::evaluate(const double* x, double* cost, double* gradient) const
{
  const auto nv = static_cast<std::ptrdiff_t>(free_points_.size());
  const auto nc = static_cast<std::ptrdiff_t>(centres_.size());
  const double eps2 = epsilon_ * epsilon_;
  const bool want_gradient = gradient != nullptr;
  bool ok = true;
#pragma omp parallel num_threads(threads_) reduction(&& : ok)
  {
#pragma omp for schedule(static)
    for (std::ptrdiff_t v = 0; v < nv; ++v) {
      const auto u = static_cast<std::size_t>(v);
      current_[free_points_[u]] = start_[free_points_[u]] + displacement(x, u);
    }
#pragma omp for schedule(dynamic, 256)
    for (std::ptrdiff_t ci = 0; ci < nc; ++ci) {
      const auto c = static_cast<std::size_t>(ci);
      const std::size_t s0 = slot_offsets_[c];
      const std::size_t ns = slot_offsets_[c + 1] - s0;
      double* g = slot_gradient_.data() + 3 * s0;
      if (want_gradient)
        std::fill(g, g + 3 * ns, 0.0);
      const Eigen::Vector3d& p = current_[slots_[s0]];
      const double area_scale = area_scale_[c];
      double energy = 0.0;
      for (std::size_t t = tri_offsets_[c]; t < tri_offsets_[c + 1]; ++t) {
        const DenoisingTriangle& tri = triangles_[t];
        const Eigen::Vector3d& n = transport_ ? tri_normals_[t]
                                   : tri.face ? second_normals_[c]
                                              : normals_[c];
        const Eigen::Vector3d a = current_[slots_[s0 + tri.j]] - p;
        const Eigen::Vector3d b = current_[slots_[s0 + tri.k]] - p;
        const Eigen::Vector3d cr = a.cross(b);
        const double len = cr.norm();
        // A collapsed triangle has weight 0 and (ramp'(0) = 0) no gradient.
        if (!(len > 0.0)) {
          if (!std::isfinite(len))
            ok = false;
          continue;
        }
        const Eigen::Vector3d tn = cr / len;
        const double s = tri.sign;
        const double d = n.dot(tn);
        // phi = (|n - s t|^2 + eps^2)^(1/4) - sqrt(eps), |n - s t|^2 = 2 - 2 s d.
        const double q = std::max(2.0 - 2.0 * s * d, 0.0) + eps2;
        const double root = std::sqrt(std::sqrt(q));
        const double f = root - sqrt_epsilon_;
        // Smooth area ramp: w = 3 r^2 - 2 r^3, r = area / area_scale, on [0, 1].
        const double r = 0.5 * len / area_scale;
        const double fixed_weight = tri.weight;
        double w = fixed_weight, dw_dlen = 0.0;
        if (r < 1.0) {
          w = fixed_weight * r * r * (3.0 - 2.0 * r);
          dw_dlen = fixed_weight * 6.0 * r * (1.0 - r) * 0.5 / area_scale;
        }
        energy += w * f;
        if (!want_gradient)
          continue;
        // dE/dd = w dphi/dd = -w s / (2 q^(3/4)); d(unit c)/dc = (I - t t^T)/|c|.
        const double de_dd = -w * s / (2.0 * root * root * root);
        const Eigen::Vector3d gc = (de_dd / len) * (n - d * tn) + (f * dw_dlen) * tn;
        // c = a x b: dE/da = b x gc, dE/db = gc x a, dE/dp = -(dE/da + dE/db).
        const Eigen::Vector3d ga = b.cross(gc);
        const Eigen::Vector3d gb = gc.cross(a);
        double* gj = g + 3 * tri.j;
        double* gk = g + 3 * tri.k;
        for (int e = 0; e < 3; ++e) {
          gj[e] += ga[e];
          gk[e] += gb[e];
          g[e] -= ga[e] + gb[e];
        }
      }
      centre_energy_[c] = energy;
    }
    if (want_gradient) {
#pragma omp for schedule(static)
      for (std::ptrdiff_t v = 0; v < nv; ++v) {
        const auto u = static_cast<std::size_t>(v);
        double sum[3] = {0.0, 0.0, 0.0};
        for (std::uint64_t k = gather_offsets_[u]; k < gather_offsets_[u + 1]; ++k) {
          const double* gs = slot_gradient_.data() + 3 * gather_[k];
          sum[0] += gs[0];
          sum[1] += gs[1];
          sum[2] += gs[2];
        }
        // Variables are displacements in units of h: dq/dx = h (times the
        // direction when moving along the normal).
        if (dims_ == 1) {
          const Eigen::Vector3d& dir = directions_[u];
          gradient[u] =
              spacing_ * (sum[0] * dir.x() + sum[1] * dir.y() + sum[2] * dir.z());
        } else if (bounded_) {
          // d/dx (b tanh(x / b)) = 1 - tanh^2(x / b).
          const Eigen::Vector3d g(sum[0], sum[1], sum[2]);
          for (std::size_t e = 0; e < 3; ++e) {
            const double b = boundOf(u, e);
            const double t = std::tanh(x[3 * u + e] / b);
            gradient[3 * u + e] =
                spacing_ * (1.0 - t * t) * g.dot(directions_[3 * u + e]);
          }
        } else
          for (int e = 0; e < 3; ++e)
            gradient[3 * u + static_cast<std::size_t>(e)] = spacing_ * sum[e];
      }
    }
  }
  double total = 0.0;
  for (double e : centre_energy_)
    total += e;
  if (cost)
    *cost = total;
  return ok && std::isfinite(total);
}

NormalDenoisingSolveResult
solveNormalDenoising(const NormalDenoisingEnergy& energy,
                     const NormalDenoisingOptions& options,
                     std::vector<double>& x,
                     const std::function<bool(double)>& progress)
{
  return minimizeEnergy(energy, options, true, x, progress);
}

} // namespace detail
} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>


// clang-format off
PCL_INSTANTIATE(NormalDrivenDenoising,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif
