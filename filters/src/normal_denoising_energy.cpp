/// \file normal_denoising_energy.cpp
/// \brief The denoising energy of NormalDrivenDenoising: its construction
/// (targets, crease zone, variables, fans, gather lists), its evaluation and
/// gradient, and the Ceres solve. The crease-aware targets are in
/// crease_targets.cpp.
#include "denoising_detail.h"

#include <locus/common/lbfgs.h>
#include <locus/common/local_frame.h>
#include <locus/common/morton_order.h>
#include <locus/common/robust_statistics.h>
#include <locus/filters/normal_denoising_energy.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {
namespace detail {

/// \brief One centre's fan under construction: slot 0 is the centre itself,
/// the further slots its neighbours, with their directions from the centre,
/// their fixed weights (fit weights, normal gate) and their face bits (bit 1
/// the first face, bit 2 the second). `fan`, `near` are scratch.
struct NormalDenoisingEnergy::Fan
{
  std::vector<std::uint32_t> slots;
  std::vector<Eigen::Vector3d> dirs;
  std::vector<float> conf;
  std::vector<std::uint8_t> faces;
  std::vector<std::uint32_t> fan;
  std::vector<std::pair<double, std::uint32_t>> near;
};

/// \brief The fans of consecutive points in Morton order, built by one thread
/// and appended in order (buildFans).
struct NormalDenoisingEnergy::FanChunk
{
  std::vector<std::uint32_t> centres;
  std::vector<Eigen::Vector3d> normals, second_normals;
  std::vector<TransportFrame> frames;
  std::vector<double> area_scale;
  std::vector<std::uint32_t> slot_counts, tri_counts, slots;
  std::vector<DenoisingTriangle> triangles;
};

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
  for (std::size_t p : mortonOrder(positions))
    order_.push_back(static_cast<std::uint32_t>(p));
  const std::vector<std::uint8_t> centre = initialTargets(positions, model, centre_ok);
  noise_neighbours_ = options.noise_neighbours > 0
                          ? static_cast<std::size_t>(options.noise_neighbours)
                          : 0;
  if (options.noise_scale > 0 && std::isfinite(options.noise_scale))
    noise_scale_ = options.noise_scale;
  if (options.crease_options.zones && crease_seeds.size() == n)
    growCreaseZone(model, crease_seeds, options.crease_options.zone_hops);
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
  // The support band of the crease-aware fans, before makeVariables (which may
  // estimate the noise scale for the normal bound).
  const double support = options.crease_options.support_scales * noise_scale_;
  makeVariables(positions, free, model, centre, options);
  transport_ = options.transport_targets;
  buildFans(positions, model, centre, offset, crease_centre, support, options);
  buildGatherLists();
  // The fans' arrays grew by doubling: the solve holds them at their size.
  centres_.shrink_to_fit();
  normals_.shrink_to_fit();
  second_normals_.shrink_to_fit();
  frames_.shrink_to_fit();
  area_scale_.shrink_to_fit();
  slot_offsets_.shrink_to_fit();
  slots_.shrink_to_fit();
  tri_offsets_.shrink_to_fit();
  triangles_.shrink_to_fit();
  slot_gradient_.assign(3 * slots_.size(), 0.0);
  centre_energy_.assign(centres_.size(), 0.0);
  current_ = start_;
  if (bounded_ && dims_ == 3)
    tanh_.assign(3 * free_points_.size(), 0.0);
}

std::vector<std::uint8_t>
NormalDenoisingEnergy::initialTargets(const std::vector<Eigen::Vector3d>& positions,
                                      const CurvatureModel& model,
                                      const std::vector<std::uint8_t>& centre_ok)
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
  return centre;
}

void
NormalDenoisingEnergy::growCreaseZone(const CurvatureModel& model,
                                      const std::vector<std::uint8_t>& crease_seeds,
                                      int hops)
{
  // The crease zone: the seeds (coherent edge points of the previous outer
  // iteration), grown `crease_zone_hops` times by the operating regions.
  const std::size_t n = crease_seeds.size();
  zone_.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    zone_[i] = crease_seeds[i] ? 1 : 0;
  for (int hop = 0; hop < hops; ++hop) {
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

void
NormalDenoisingEnergy::makeVariables(const std::vector<Eigen::Vector3d>& positions,
                                     const std::vector<std::uint8_t>& free,
                                     const CurvatureModel& model,
                                     const std::vector<std::uint8_t>& centre,
                                     const NormalDenoisingOptions& options)
{
  const std::size_t n = positions.size();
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
}

void
NormalDenoisingEnergy::buildFans(const std::vector<Eigen::Vector3d>& positions,
                                 const CurvatureModel& model,
                                 const std::vector<std::uint8_t>& centre,
                                 const std::vector<double>& offset,
                                 const std::vector<std::uint8_t>& crease_centre,
                                 double support,
                                 const NormalDenoisingOptions& options)
{
  const std::size_t n = std::min(positions.size(), model.size());
  // Fans: the centre is slot 0, its minimum neighbourhood the further slots.
  // Centres in Morton order, in chunks of consecutive points built in
  // parallel and appended in order (a fan depends on its centre alone).
  slot_offsets_.assign(1, 0);
  tri_offsets_.assign(1, 0);
  constexpr std::size_t kChunk = 2048;
  const auto chunks =
      static_cast<std::ptrdiff_t>((order_.size() + kChunk - 1) / kChunk);
#pragma omp parallel num_threads(threads_)
  {
    Fan fan;
    FanChunk out;
#pragma omp for ordered schedule(dynamic, 1)
    for (std::ptrdiff_t ck = 0; ck < chunks; ++ck) {
      out = FanChunk();
      const std::size_t begin = static_cast<std::size_t>(ck) * kChunk;
      for (std::size_t k = begin; k < std::min(begin + kChunk, order_.size()); ++k) {
        const std::size_t i = order_[k];
        if (i >= n || !centre[i])
          continue;
        collectFan(i, positions, model, offset, crease_centre, support, options, fan);
        const std::size_t tri_begin = out.triangles.size();
        addFanTriangles(i, options, fan, out.triangles);
        if (out.triangles.size() == tri_begin)
          continue;
        const CurvatureRecord& rec = model[i];
        if (options.transport_targets)
          out.frames.push_back(transportFrame(i, rec, crease_centre[i] != 0, options));
        out.centres.push_back(static_cast<std::uint32_t>(i));
        out.normals.push_back(targets_[i]);
        out.second_normals.push_back(twoFace(i) ? second_[i] : targets_[i]);
        const double hi = std::isfinite(rec.h) && rec.h > 0 ? rec.h : 2.0 * spacing_;
        out.area_scale.push_back(std::max(options.degenerate_area, 1e-12) * hi * hi);
        out.slots.insert(out.slots.end(), fan.slots.begin(), fan.slots.end());
        out.slot_counts.push_back(static_cast<std::uint32_t>(fan.slots.size()));
        out.tri_counts.push_back(
            static_cast<std::uint32_t>(out.triangles.size() - tri_begin));
      }
#pragma omp ordered
      appendFans(out);
    }
  }
  // The sum order: centres by point.
  centre_order_.resize(centres_.size());
  std::iota(centre_order_.begin(), centre_order_.end(), 0u);
  std::sort(
      centre_order_.begin(),
      centre_order_.end(),
      [&](std::uint32_t a, std::uint32_t b) { return centres_[a] < centres_[b]; });
}

void
NormalDenoisingEnergy::appendFans(const FanChunk& out)
{
  auto append = [](auto& to, const auto& from) {
    to.insert(to.end(), from.begin(), from.end());
  };
  append(centres_, out.centres);
  append(normals_, out.normals);
  append(second_normals_, out.second_normals);
  append(area_scale_, out.area_scale);
  append(slots_, out.slots);
  append(triangles_, out.triangles);
  append(frames_, out.frames);
  for (std::size_t c = 0; c < out.centres.size(); ++c) {
    slot_offsets_.push_back(slot_offsets_.back() + out.slot_counts[c]);
    tri_offsets_.push_back(tri_offsets_.back() + out.tri_counts[c]);
  }
}

std::size_t
NormalDenoisingEnergy::creaseFanSize(const NormalDenoisingOptions& options) const
{
  const CreaseTargetOptions& c = options.crease_options;
  double ratio = 1.0;
  if (c.fan_grows && c.points_noise > 0 && noise_scale_ > 0)
    ratio = std::max(1.0, noise_scale_ / (c.points_noise * spacing_));
  double grown = std::round(c.fan_points * ratio * ratio);
  if (c.fan_points_max > 0)
    grown =
        std::min(grown, static_cast<double>(std::max(c.fan_points_max, c.fan_points)));
  return static_cast<std::size_t>(grown);
}

void
NormalDenoisingEnergy::collectFan(std::size_t i,
                                  const std::vector<Eigen::Vector3d>& positions,
                                  const CurvatureModel& model,
                                  const std::vector<double>& offset,
                                  const std::vector<std::uint8_t>& crease_centre,
                                  double support,
                                  const NormalDenoisingOptions& options,
                                  Fan& fan) const
{
  const std::size_t n = positions.size();
  const Eigen::Vector3d ni = targets_[i];
  fan.slots.assign(1, static_cast<std::uint32_t>(i));
  fan.dirs.assign(1, Eigen::Vector3d::Zero());
  fan.conf.assign(1, 1.f);
  double mean_weight = 0.0;
  if (options.use_fit_weights) {
    const auto rw = model.regionWeights(i);
    for (float w : rw)
      mean_weight += w;
    mean_weight = rw.empty() ? 0.0 : mean_weight / static_cast<double>(rw.size());
  }
  const bool edge = twoFace(i);
  const Eigen::Vector3d nb = edge ? second_[i] : ni;
  fan.faces.assign(1, 3);
  // Crease-aware centres: the `fan_points (s / (points_noise h))^2` nearest
  // region points (at least fan_points; ties by index), others the minimum
  // neighbourhood.
  fan.fan.clear();
  if (crease_centre[i] && options.crease_options.fan_points > 0) {
    fan.near.clear();
    for (std::uint32_t j : model.regionIndices(i))
      if (j != i && j < n && finite(positions[j]))
        fan.near.emplace_back((positions[j] - positions[i]).squaredNorm(), j);
    const std::size_t keep = std::min(fan.near.size(), creaseFanSize(options));
    std::partial_sort(fan.near.begin(),
                      fan.near.begin() + static_cast<std::ptrdiff_t>(keep),
                      fan.near.end());
    for (std::size_t q = 0; q < keep; ++q)
      fan.fan.push_back(fan.near[q].second);
  } else
    for (std::uint32_t j : model.minimumNeighbourhood(i))
      fan.fan.push_back(j);
  for (std::uint32_t j : fan.fan) {
    if (j == i || j >= n || !finite(positions[j]) ||
        std::find(fan.slots.begin(), fan.slots.end(), j) != fan.slots.end())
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
    fan.slots.push_back(j);
    fan.dirs.push_back(d);
    fan.faces.push_back(face);
    float c = 1.f;
    if (options.use_fit_weights && mean_weight > 0)
      c = static_cast<float>(std::min(1.0, model.weight(i, j) / (0.25 * mean_weight)));
    if (options.normal_gate > 0 && model[j].estimated()) {
      const Eigen::Vector3d nj = model[j].corrected_normal.cast<double>().normalized();
      const double angle = std::acos(std::clamp(nj.dot(ni), -1.0, 1.0));
      const double lo = 0.5 * options.normal_gate * kPi / 180.0;
      const double hi = options.normal_gate * kPi / 180.0;
      const double r = std::clamp((hi - angle) / (hi - lo), 0.0, 1.0);
      c *= static_cast<float>(r * r * (3.0 - 2.0 * r));
    }
    fan.conf.push_back(c);
  }
}

NormalDenoisingEnergy::TransportFrame
NormalDenoisingEnergy::transportFrame(std::size_t i,
                                      const CurvatureRecord& rec,
                                      bool crease_centre,
                                      const NormalDenoisingOptions& options) const
{
  TransportFrame frame;
  const double cos_turn = std::cos(options.crease_options.min_turn * kPi / 180.0);
  const Eigen::Vector3d ni = targets_[i];
  const bool edge = twoFace(i);
  // Transport by the tensor only where the target is (near) the corrected
  // normal: a retargeted centre's target is a face's plane (flat), and an
  // edge point's are two.
  const Eigen::Vector3d own = rec.corrected_normal.cast<double>().normalized();
  const bool near_own = !crease_centre || (!edge && ni.dot(own) > cos_turn);
  frame.curved = near_own && rec.u.allFinite() && rec.v.allFinite() &&
                 std::isfinite(rec.s_uu) && std::isfinite(rec.s_uv) &&
                 std::isfinite(rec.s_vv);
  if (frame.curved) {
    frame.fu = rec.u.cast<double>();
    frame.fv = rec.v.cast<double>();
    // The tensor belongs to the frame (u, v, w); with the target oriented
    // against w, dn flips with it.
    const double sgn =
        rec.w.allFinite() && rec.w.cast<double>().dot(ni) < 0 ? -1.0 : 1.0;
    frame.s_uu = sgn * rec.s_uu;
    frame.s_uv = sgn * rec.s_uv;
    frame.s_vv = sgn * rec.s_vv;
  }
  return frame;
}

void
NormalDenoisingEnergy::addFanTriangles(std::size_t i,
                                       const NormalDenoisingOptions& options,
                                       const Fan& fan,
                                       std::vector<DenoisingTriangle>& triangles) const
{
  const double min_angle = options.min_angle * kPi / 180.0;
  const double max_angle = options.max_angle * kPi / 180.0;
  const Eigen::Vector3d ni = targets_[i];
  const bool edge = twoFace(i);
  const Eigen::Vector3d nb = edge ? second_[i] : ni;
  const std::vector<Eigen::Vector3d>& dirs = fan.dirs;
  for (std::uint8_t f = 0; f < (edge ? 2 : 1); ++f)
    for (std::size_t a = 1; a < fan.slots.size(); ++a)
      for (std::size_t b = a + 1; b < fan.slots.size(); ++b) {
        // Both neighbours on face f; directions in that face's plane.
        const std::uint8_t bit = static_cast<std::uint8_t>(1u << f);
        if (!(fan.faces[a] & fan.faces[b] & bit))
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
        t.weight = fan.conf[a] * fan.conf[b];
        if (!(t.weight > 0.f))
          continue;
        triangles.push_back(t);
      }
}

void
NormalDenoisingEnergy::buildGatherLists()
{
  // Gather lists: the slots of each variable, its centres by point (a fixed
  // order, the same for any layout of the centres).
  gather_offsets_.assign(free_points_.size() + 1, 0);
  for (std::uint32_t p : slots_)
    if (variable_[p] >= 0)
      ++gather_offsets_[static_cast<std::size_t>(variable_[p]) + 1];
  for (std::size_t v = 0; v < free_points_.size(); ++v)
    gather_offsets_[v + 1] += gather_offsets_[v];
  gather_.resize(gather_offsets_.back());
  std::vector<std::uint64_t> fill(gather_offsets_.begin(), gather_offsets_.end() - 1);
  for (std::uint32_t c : centre_order_)
    for (std::uint64_t s = slot_offsets_[c]; s < slot_offsets_[c + 1]; ++s) {
      const std::int32_t v = variable_[slots_[s]];
      if (v >= 0)
        gather_[fill[static_cast<std::size_t>(v)]++] = s;
    }
  // The variables' loop order: Morton order of their points.
  variable_order_.clear();
  for (std::uint32_t p : order_)
    if (variable_[p] >= 0)
      variable_order_.push_back(static_cast<std::uint32_t>(variable_[p]));
}

void
NormalDenoisingEnergy::positions(const double* x,
                                 std::vector<Eigen::Vector3d>& out) const
{
  out = start_;
  for (std::size_t v = 0; v < free_points_.size(); ++v)
    out[free_points_[v]] += displacement(x, v);
}

/// One centre's triangles in columns (evaluate): the edge vectors `a = q_j -
/// p`, `b = q_k - p`, the target normal, the sign and fixed weight in; the
/// term's energy and the gradients by `a` and `b` out. With a carried target
/// (transport_targets), the edge vectors at the starting positions `sa`, `sb`
/// in too.
struct TriangleColumns
{
  std::vector<double> ax, ay, az, bx, by, bz, nx, ny, nz, sign, weight;
  std::vector<double> len, energy, gax, gay, gaz, gbx, gby, gbz;
  std::vector<double> sax, say, saz, sbx, sby, sbz;
  /// Per slot: its point relative to the centre, now and at the start.
  std::vector<Eigen::Vector3d> rel, start_rel;
  void resize(std::size_t m)
  {
    for (auto* v : {&sax,    &say, &saz, &sbx, &sby, &sbz, &ax,   &ay,     &az,
                    &bx,     &by,  &bz,  &nx,  &ny,  &nz,  &sign, &weight, &len,
                    &energy, &gax, &gay, &gaz, &gbx, &gby, &gbz})
      if (v->size() < m)
        v->resize(m);
  }
};

namespace {

/// The targets of `m` triangles (TriangleColumns `n`, in and out) carried
/// from their centre to their centroids by the centre's fitted tensor `s` =
/// (s_uu, s_uv, s_vv) in the frame `fu`, `fv` (dn = S c, stage 1's model; c = (sa + sb)
/// / 3 at the starting positions), so that a triangle inscribed in a curved surface is
/// not asked to be parallel to the tangent plane at the centre (which flattens it); a
/// target stays where the carried one is not finite or shorter than 1/2. In Eigen's
/// operations and order for the same expressions (a dot product and a
/// squared norm summed as (x + y) + z; m / sqrt(|m|^2)), so the digits are
/// those of the per-triangle targets once stored.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void
carryTargets(std::size_t m,
             const Eigen::Vector3d& fu,
             const Eigen::Vector3d& fv,
             const Eigen::Vector3d& s,
             TriangleColumns& col)
{
  const double fux = fu.x(), fuy = fu.y(), fuz = fu.z();
  const double fvx = fv.x(), fvy = fv.y(), fvz = fv.z();
  const double s_uu = s.x(), s_uv = s.y(), s_vv = s.z();
  const double* __restrict sax = col.sax.data();
  const double* __restrict say = col.say.data();
  const double* __restrict saz = col.saz.data();
  const double* __restrict sbx = col.sbx.data();
  const double* __restrict sby = col.sby.data();
  const double* __restrict sbz = col.sbz.data();
  double* __restrict nx = col.nx.data();
  double* __restrict ny = col.ny.data();
  double* __restrict nz = col.nz.data();
#pragma omp simd
  for (std::size_t t = 0; t < m; ++t) {
    const double cx = (sax[t] + sbx[t]) / 3.0;
    const double cy = (say[t] + sby[t]) / 3.0;
    const double cz = (saz[t] + sbz[t]) / 3.0;
    const double cu = (cx * fux + cy * fuy) + cz * fuz;
    const double cv = (cx * fvx + cy * fvy) + cz * fvz;
    const double a = s_uu * cu + s_uv * cv;
    const double b = s_uv * cu + s_vv * cv;
    const double mx = nx[t] + (a * fux + b * fvx);
    const double my = ny[t] + (a * fuy + b * fvy);
    const double mz = nz[t] + (a * fuz + b * fvz);
    const double norm = std::sqrt((mx * mx + my * my) + mz * mz);
    // x - x is 0 for a finite x, NaN otherwise.
    const bool keep =
        (mx - mx) == 0.0 && (my - my) == 0.0 && (mz - mz) == 0.0 && norm > 0.5;
    nx[t] = keep ? mx / norm : nx[t];
    ny[t] = keep ? my / norm : ny[t];
    nz[t] = keep ? mz / norm : nz[t];
  }
}

/// The terms of `m` triangles (TriangleColumns), each on its own: a loop the
/// compiler vectorises, in the scalar code's operations and order (the same
/// digits). phi = (|n - s t|^2 + eps^2)^(1/4) - sqrt(eps), |n - s t|^2 = 2 -
/// 2 s d, t the unit normal of c = a x b, times the smooth area ramp w = 3 r^2
/// - 2 r^3, r = area / area_scale on [0, 1]. A collapsed triangle (len not
/// above 0) is skipped by the caller.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void
triangleTerms(std::size_t m,
              double eps2,
              double sqrt_epsilon,
              double area_scale,
              TriangleColumns& col)
{
  const double* __restrict ax = col.ax.data();
  const double* __restrict ay = col.ay.data();
  const double* __restrict az = col.az.data();
  const double* __restrict bx = col.bx.data();
  const double* __restrict by = col.by.data();
  const double* __restrict bz = col.bz.data();
  const double* __restrict nx = col.nx.data();
  const double* __restrict ny = col.ny.data();
  const double* __restrict nz = col.nz.data();
  const double* __restrict sg = col.sign.data();
  const double* __restrict fw = col.weight.data();
  double* __restrict len_out = col.len.data();
  double* __restrict e_out = col.energy.data();
  double* __restrict gax = col.gax.data();
  double* __restrict gay = col.gay.data();
  double* __restrict gaz = col.gaz.data();
  double* __restrict gbx = col.gbx.data();
  double* __restrict gby = col.gby.data();
  double* __restrict gbz = col.gbz.data();
#pragma omp simd
  for (std::size_t t = 0; t < m; ++t) {
    // c = a x b and its length (Eigen's cross and norm: (x^2 + y^2) + z^2).
    const double cx = ay[t] * bz[t] - az[t] * by[t];
    const double cy = az[t] * bx[t] - ax[t] * bz[t];
    const double cz = ax[t] * by[t] - ay[t] * bx[t];
    const double len = std::sqrt((cx * cx + cy * cy) + cz * cz);
    const double tx = cx / len, ty = cy / len, tz = cz / len;
    const double s = sg[t];
    const double d = (nx[t] * tx + ny[t] * ty) + nz[t] * tz;
    const double q = std::max(2.0 - 2.0 * s * d, 0.0) + eps2;
    const double root = std::sqrt(std::sqrt(q));
    const double f = root - sqrt_epsilon;
    const double r = 0.5 * len / area_scale;
    // Both ramp branches computed, then selected (no branch in the loop).
    const double w_ramp = fw[t] * r * r * (3.0 - 2.0 * r);
    const double dw_ramp = fw[t] * 6.0 * r * (1.0 - r) * 0.5 / area_scale;
    const bool ramp = r < 1.0;
    const double w = ramp ? w_ramp : fw[t];
    const double dw_dlen = ramp ? dw_ramp : 0.0;
    len_out[t] = len;
    e_out[t] = w * f;
    // dE/dd = w dphi/dd = -w s / (2 q^(3/4)); d(unit c)/dc = (I - t t^T)/|c|.
    const double de_dd = -w * s / (2.0 * root * root * root);
    const double k1 = de_dd / len, k2 = f * dw_dlen;
    const double gx = k1 * (nx[t] - d * tx) + k2 * tx;
    const double gy = k1 * (ny[t] - d * ty) + k2 * ty;
    const double gz = k1 * (nz[t] - d * tz) + k2 * tz;
    // c = a x b: dE/da = b x gc, dE/db = gc x a.
    gax[t] = by[t] * gz - bz[t] * gy;
    gay[t] = bz[t] * gx - bx[t] * gz;
    gaz[t] = bx[t] * gy - by[t] * gx;
    gbx[t] = gy * az[t] - gz * ay[t];
    gby[t] = gz * ax[t] - gx * az[t];
    gbz[t] = gx * ay[t] - gy * ax[t];
  }
}

} // namespace

bool
NormalDenoisingEnergy::centreTerms(std::size_t c,
                                   bool want_gradient,
                                   TriangleBatch& batch) const
{
  TriangleColumns& col = *batch.columns;
  const std::size_t s0 = slot_offsets_[c];
  const std::size_t ns = slot_offsets_[c + 1] - s0;
  const std::size_t t0 = tri_offsets_[c];
  const std::size_t m = tri_offsets_[c + 1] - t0;
  double* g = slot_gradient_.data() + 3 * s0;
  if (want_gradient)
    std::fill(g, g + 3 * ns, 0.0);
  const Eigen::Vector3d& p = current_[slots_[s0]];
  const Eigen::Vector3d& p0 = start_[slots_[s0]];
  const bool carry = transport_ && frames_[c].curved;
  col.resize(m);
  // Each slot's point relative to the centre once (a slot is a corner of
  // several triangles); carried targets from the starting positions, as the
  // fan's directions were taken.
  col.rel.resize(ns);
  col.start_rel.resize(carry ? ns : 0);
  for (std::size_t k = 0; k < ns; ++k) {
    col.rel[k] = current_[slots_[s0 + k]] - p;
    if (carry)
      col.start_rel[k] = start_[slots_[s0 + k]] - p0;
  }
  for (std::size_t k = 0; k < m; ++k) {
    const DenoisingTriangle& tri = triangles_[t0 + k];
    const Eigen::Vector3d& n = tri.face ? second_normals_[c] : normals_[c];
    if (carry) {
      const Eigen::Vector3d& sa = col.start_rel[tri.j];
      const Eigen::Vector3d& sb = col.start_rel[tri.k];
      col.sax[k] = sa.x(), col.say[k] = sa.y(), col.saz[k] = sa.z();
      col.sbx[k] = sb.x(), col.sby[k] = sb.y(), col.sbz[k] = sb.z();
    }
    const Eigen::Vector3d& a = col.rel[tri.j];
    const Eigen::Vector3d& b = col.rel[tri.k];
    col.ax[k] = a.x(), col.ay[k] = a.y(), col.az[k] = a.z();
    col.bx[k] = b.x(), col.by[k] = b.y(), col.bz[k] = b.z();
    col.nx[k] = n.x(), col.ny[k] = n.y(), col.nz[k] = n.z();
    col.sign[k] = tri.sign;
    col.weight[k] = tri.weight;
  }
  if (carry) {
    const TransportFrame& f = frames_[c];
    carryTargets(m, f.fu, f.fv, Eigen::Vector3d(f.s_uu, f.s_uv, f.s_vv), col);
  }
  triangleTerms(m, epsilon_ * epsilon_, sqrt_epsilon_, area_scale_[c], col);
  // The sums in the triangles' order.
  bool ok = true;
  double energy = 0.0;
  for (std::size_t k = 0; k < m; ++k) {
    // A collapsed triangle has weight 0 and (ramp'(0) = 0) no gradient.
    if (!(col.len[k] > 0.0)) {
      if (!std::isfinite(col.len[k]))
        ok = false;
      continue;
    }
    energy += col.energy[k];
    if (!want_gradient)
      continue;
    const DenoisingTriangle& tri = triangles_[t0 + k];
    double* gj = g + 3 * tri.j;
    double* gk = g + 3 * tri.k;
    const double ga[3] = {col.gax[k], col.gay[k], col.gaz[k]};
    const double gb[3] = {col.gbx[k], col.gby[k], col.gbz[k]};
    // dE/dp = -(dE/da + dE/db).
    for (int e = 0; e < 3; ++e) {
      gj[e] += ga[e];
      gk[e] += gb[e];
      g[e] -= ga[e] + gb[e];
    }
  }
  centre_energy_[c] = energy;
  return ok;
}

NormalDenoisingEnergy::TriangleBatch::TriangleBatch() :
    columns(std::make_unique<TriangleColumns>())
{}

NormalDenoisingEnergy::TriangleBatch::~TriangleBatch() = default;

bool
NormalDenoisingEnergy::evaluate(const double* x, double* cost, double* gradient) const
{
  const auto nv = static_cast<std::ptrdiff_t>(free_points_.size());
  const auto nc = static_cast<std::ptrdiff_t>(centres_.size());
  const bool want_gradient = gradient != nullptr;
  bool ok = true;
#pragma omp parallel num_threads(threads_) reduction(&& : ok)
  {
    TriangleBatch batch;
#pragma omp for schedule(static)
    for (std::ptrdiff_t vi = 0; vi < nv; ++vi) {
      const std::size_t u = variable_order_[static_cast<std::size_t>(vi)];
      if (bounded_ && dims_ == 3) {
        // displacement(x, u) with its three tanh kept for the gradient.
        double* t = tanh_.data() + 3 * u;
        boundedTanh(x, u, t);
        current_[free_points_[u]] = start_[free_points_[u]] + boundedDisplacement(u, t);
      } else
        current_[free_points_[u]] = start_[free_points_[u]] + displacement(x, u);
    }
#pragma omp for schedule(dynamic, 256)
    for (std::ptrdiff_t ci = 0; ci < nc; ++ci) {
      const auto c = static_cast<std::size_t>(ci);
      ok = centreTerms(c, want_gradient, batch) && ok;
    }
    if (want_gradient) {
#pragma omp for schedule(static)
      for (std::ptrdiff_t vi = 0; vi < nv; ++vi) {
        const std::size_t u = variable_order_[static_cast<std::size_t>(vi)];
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
            const double t = tanh_[3 * u + e];
            gradient[3 * u + e] =
                spacing_ * (1.0 - t * t) * g.dot(directions_[3 * u + e]);
          }
        } else
          for (int e = 0; e < 3; ++e)
            gradient[3 * u + static_cast<std::size_t>(e)] = spacing_ * sum[e];
      }
    }
  }
  double total = 0.0; // centres by point: a fixed order
  for (std::uint32_t c : centre_order_)
    total += centre_energy_[c];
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
