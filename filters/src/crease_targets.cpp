/// \file crease_targets.cpp
/// \brief The crease-aware targets of the denoising energy
/// (NormalDenoisingEnergy): the robust noise scale, the choice of each
/// centre's plane (and an edge point's second face), the snap of edge points
/// to their faces' line and the coherent edge points of the crease zones.
#include "denoising_detail.h"

#include <locus/common/local_frame.h>
#include <locus/common/robust_statistics.h>
#include <locus/filters/normal_denoising_energy.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {
namespace detail {
namespace {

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

/// `out[i] = rho(max(|h[i]| - two_s, 0))` with rho(e) = e^2 / (s^2 + e^2)
/// (`inv_s2` = 1 / s^2): a lower bound of each height's misfit about any
/// offset within two_s of 0 (candidateScore). Element by element, so the
/// loop vectorises (an AVX2 clone chosen at run time): the divisions, the
/// bound's cost, four at a time.
__attribute__((target_clones("avx2", "default"))) void
excessMisfits(const double* h, std::size_t n, double two_s, double inv_s2, double* out)
{
#pragma omp simd
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h[i] < 0.0 ? -h[i] : h[i];
    const double e = a - two_s > 0.0 ? a - two_s : 0.0;
    const double e2 = e * e * inv_s2;
    out[i] = e2 / (1.0 + e2);
  }
}

/// Heights of `rel` (positions relative to the centre) over the quadric of
/// `rec` (stage 1's tensor) on the unit normal `normal` (detail::quadricHeight;
/// S flipped with the normal). False without a finite tensor.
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
  for (std::size_t k = 0; k < rel.size(); ++k)
    r[k] = quadricHeight<double>(
        rel[k], normal, fu, fv, rec.s_uu, rec.s_uv, rec.s_vv, sgn);
  return true;
}

/// \brief An edge point's two faces (the two-plane test of
/// CreaseChoice::wedgeSide): the point of their line nearest the centre
/// (relative to it), the second face's unit normal and offset, and the line's
/// direction.
struct EdgeLine
{
  Eigen::Vector3d point;
  Eigen::Vector3d normal;
  double offset{0.0};
  Eigen::Vector3d dir;
};

/// \brief The scales, bands and per-centre steps of the crease-aware choice
/// (NormalDenoisingEnergy::chooseCreaseTargets) at the robust noise scale `s`:
/// robust plane offsets and scores, the robust refit, the best candidate plane
/// of a centre and the two-plane (wedge) side test.
struct CreaseChoice
{
  CreaseChoice(const CreaseTargetOptions& o, double scale, double spacing) :
      s(scale),
      inv_s2(1.0 / (scale * scale)),
      inv_r2(inv_s2 / (o.refine_scale * o.refine_scale)),
      anchor(o.anchor),
      refine(o.refine),
      two_face(o.wedge && o.two_face),
      cos_apart(std::cos(25.0 * kPi / 180.0)),
      cos_turn(std::cos(o.min_turn * kPi / 180.0)),
      band(o.support_scales * scale),
      wedge_band(o.wedge_band * scale),
      wedge_share(o.wedge_share),
      line_band(std::max(o.line_band * scale, spacing)),
      line_share(o.line_share)
  {}

  /// Two Geman-McClure weighted mean steps of the heights from `c` (weights
  /// w(x) = 1 / (1 + x^2)^2, x = (h - c) / s), bounded to [lo, hi].
  double
  robustOffset(const std::vector<double>& heights, double c, double lo, double hi) const
  {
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
  }

  /// sum_k rho((h_k - c) / s), rho(x) = x^2 / (1 + x^2).
  double misfit(const std::vector<double>& heights, double c) const
  {
    double score = 0.0;
    for (double x : heights) {
      const double e2 = (x - c) * (x - c) * inv_s2;
      score += e2 / (1.0 + e2);
    }
    return score;
  }

  /// misfit, stopped (returning the partial sum) once it reaches `limit`: the
  /// terms are non-negative, so a stopped sum is at least `limit` and at most
  /// the full one.
  double misfitBelow(const std::vector<double>& heights, double c, double limit) const
  {
    double score = 0.0;
    for (std::size_t k = 0; k < heights.size(); ++k) {
      const double e2 = (heights[k] - c) * (heights[k] - c) * inv_s2;
      score += e2 / (1.0 + e2);
      if ((k & 7) == 7 && score >= limit)
        return score;
    }
    return score;
  }

  /// The score of candidate `t` if it can beat `best` (else at least `best`):
  /// planeScore, with a lower bound of its anchored misfit first (the heights
  /// `r` filled as it goes) and the misfit stopped at `best`. The offset lies
  /// in [-2 s, 2 s], so each height is at least max(|h| - 2 s, 0) from it and
  /// rho grows with that distance. The bound is trusted only when it exceeds
  /// `best` by a relative 1e-9, far above its rounding, so that a candidate
  /// that would win is never dropped: the same choice as with full scores.
  double candidateScore(const std::vector<Eigen::Vector3d>& rel,
                        const Eigen::Vector3d& t,
                        double best,
                        std::vector<double>& r,
                        std::vector<double>& sorted,
                        double& c) const
  {
    if (!anchor || !std::isfinite(best))
      return planeScore(rel, t, r, sorted, c);
    const double limit = best * (1.0 + 1e-9);
    // The farthest points first (the local set is nearest first): a tilted
    // plane's heights are largest there, so a poor candidate is out soonest.
    // In blocks of 8 from the far end: the heights, their terms (vectorised),
    // then the block's sum added. Any order of summing gives a lower bound
    // within rounding, far below the 1e-9 margin.
    const std::size_t m = rel.size();
    r.resize(m);
    double bound = 0.0;
    constexpr std::size_t kBlock = 8;
    double terms[kBlock];
    for (std::size_t end = m; end > 0;) {
      const std::size_t begin = end > kBlock ? end - kBlock : 0;
      for (std::size_t k = begin; k < end; ++k)
        r[k] = rel[k].dot(t);
      const std::size_t nb = end - begin;
      excessMisfits(r.data() + begin, nb, 2.0 * s, inv_s2, terms);
      std::fill(terms + nb, terms + kBlock, 0.0);
      bound += ((terms[0] + terms[1]) + (terms[2] + terms[3])) +
               ((terms[4] + terms[5]) + (terms[6] + terms[7]));
      if (bound > limit)
        return bound;
      end = begin;
    }
    c = robustOffset(r, 0.0, -2.0 * s, 2.0 * s);
    return misfitBelow(r, c, best);
  }

  /// The misfit of the plane of normal `t` through `rel` (positions relative
  /// to the centre; heights into `r`), its offset `c` anchored at the centre
  /// or the median height.
  double planeScore(const std::vector<Eigen::Vector3d>& rel,
                    const Eigen::Vector3d& t,
                    std::vector<double>& r,
                    std::vector<double>& sorted,
                    double& c) const
  {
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
  }

  /// A robust plane fit from a candidate: Geman-McClure weights of the heights
  /// over the current plane (scale s), the weighted centroid and covariance,
  /// the normal its least eigenvector; three steps.
  void refinePlane(const std::vector<Eigen::Vector3d>& rel,
                   Eigen::Vector3d& normal,
                   double& c) const
  {
    thread_local std::vector<double> w; // no allocation per centre
    w.resize(rel.size());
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
  }

  /// \brief The index in `normals` of the best-fitting plane through the
  /// centre over `rel` (its offset into `offset`, its misfit into `score`):
  /// `normals[0]`, the centre's own, unless another fits better by the
  /// fraction `margin`; the first of equal scores wins. `bounded`: each later
  /// candidate scored with the bound and the stopped misfit (candidateScore),
  /// as the filter runs; otherwise in full (planeScore). Both pick the same.
  std::size_t pickPlane(const std::vector<Eigen::Vector3d>& rel,
                        const std::vector<Eigen::Vector3d>& normals,
                        double margin,
                        bool bounded,
                        std::vector<double>& r,
                        std::vector<double>& sorted,
                        double& offset,
                        double& score) const
  {
    double best_score = std::numeric_limits<double>::infinity();
    std::size_t pick = 0;
    offset = 0.0;
    score = best_score;
    for (std::size_t k = 0; k < normals.size(); ++k) {
      double c = 0.0;
      const double sc = bounded
                            ? candidateScore(rel, normals[k], best_score, r, sorted, c)
                            : planeScore(rel, normals[k], r, sorted, c);
      if (sc < best_score) {
        best_score = sc;
        offset = c;
        pick = k;
        score = sc;
      }
      // Another normal must fit clearly better than the centre's own.
      if (k == 0)
        best_score *= 1.0 - margin;
    }
    return pick;
  }

  /// \brief The best-fitting plane of centre `i` over its local set `rel`
  /// (into `best`, `best_offset`): the candidate normal (its own target first,
  /// then those of its region and its extra candidates turned by at least
  /// `min_turn` from it) of the lowest score; another normal must fit better
  /// by the fraction `margin`. Then refined (refine).
  void bestPlane(std::size_t i,
                 const std::vector<Eigen::Vector3d>& rel,
                 const CurvatureModel& model,
                 const std::vector<Eigen::Vector3d>& targets,
                 const std::vector<Eigen::Vector3d>& corrected,
                 const std::vector<Eigen::Vector3d>& candidates,
                 double margin,
                 std::vector<double>& r,
                 std::vector<double>& sorted,
                 Eigen::Vector3d& best,
                 double& best_offset) const
  {
    const std::size_t n = targets.size();
    const Eigen::Vector3d& own = targets[i];
    thread_local std::vector<Eigen::Vector3d> normals; // no allocation per centre
    normals.assign(1, own);
    // Candidates turned by at least `min_turn` from the centre's own: near
    // a crease the faces are far apart, while on a smooth patch a slightly
    // tilted neighbour's plane can fit a little better by chance (a clean
    // 4k sphere: 339 points retargeted without this, 0.052 h RMS motion;
    // with 10 degrees 0.049 h).
    for (std::uint32_t j : model.regionIndices(i))
      if (j != i && j < n && targets[j].allFinite() &&
          targets[j].dot(corrected[i]) > 0 && targets[j].dot(own) <= cos_turn)
        normals.push_back(targets[j]);
    if (candidates.size() == n)
      for (std::uint32_t j : model.regionIndices(i))
        if (j < n && candidates[j].allFinite()) {
          const Eigen::Vector3d t = candidates[j].dot(corrected[i]) < 0
                                        ? Eigen::Vector3d(-candidates[j])
                                        : candidates[j];
          if (t.dot(own) <= cos_turn)
            normals.push_back(t);
        }
    double score = 0.0;
    best =
        normals[pickPlane(rel, normals, margin, true, r, sorted, best_offset, score)];
    if (refine)
      refinePlane(rel, best, best_offset);
  }

  /// \brief The two-plane (wedge) side test of centre `i` (the origin of
  /// `rel`). The chosen plane A (`na`, `ca`) explains the region but for its
  /// outliers; the best candidate tilted by more than 25 degrees from A,
  /// fitted to those outliers, is the other face B (if it explains at least 5
  /// of them). The faces are the half-planes of A and B bounded by their line
  /// of intersection, on the side of their own inliers; the centre takes the
  /// face it is nearer to (`na`, `ca` become B's when it is B). Near an edge
  /// the majority of the region decides which plane fits best, while the
  /// nearer face is the one the centre's closest true surface point lies on.
  /// True, with the other face in `edge`, when the centre is an edge point
  /// (two_face: within the noise band of a sharp edge's line).
  bool wedgeSide(const std::vector<Eigen::Vector3d>& rel,
                 const CurvatureModel& model,
                 const std::vector<Eigen::Vector3d>& targets,
                 std::size_t i,
                 Eigen::Vector3d& na,
                 double& ca,
                 std::vector<Eigen::Vector3d>& outl,
                 std::vector<double>& hs,
                 std::vector<double>& sorted,
                 EdgeLine& edge) const
  {
    const std::size_t n = targets.size();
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
      return false;
    mean_a /= static_cast<double>(count_a);
    double best_b = std::numeric_limits<double>::infinity(), cb = 0.0;
    Eigen::Vector3d nb = Eigen::Vector3d::Zero();
    auto tryB = [&](const Eigen::Vector3d& t) {
      if (!t.allFinite() || std::abs(t.dot(na)) > cos_apart)
        return;
      hs.resize(outl.size());
      for (std::size_t k = 0; k < outl.size(); ++k)
        hs[k] = outl[k].dot(t);
      sorted.assign(hs.begin(), hs.end());
      const double inf = std::numeric_limits<double>::infinity();
      const double c = robustOffset(hs, median(sorted), -inf, inf);
      const double score = misfit(hs, c);
      if (score < best_b) {
        best_b = score;
        nb = t;
        cb = c;
      }
    };
    for (std::uint32_t j : model.regionIndices(i))
      if (j != i && j < n)
        tryB(targets[j]);
    if (!std::isfinite(best_b))
      return false;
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
      return false;
    mean_b /= static_cast<double>(count_b);
    const double g = na.dot(nb);
    const double det = 1.0 - g * g;
    if (!(det > 1e-6))
      return false;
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
    if (!(two_face && to_line <= band && on_line))
      return false;
    edge.point = x0;
    edge.normal = nb;
    edge.offset = cb;
    edge.dir = l;
    return true;
  }

  const double s;
  const double inv_s2;
  const double inv_r2; ///< with the refine scale
  const bool anchor;
  const bool refine;
  const bool two_face;
  const double cos_apart; ///< the faces of a wedge: over 25 degrees apart
  const double cos_turn;
  const double band; ///< the support band
  const double wedge_band;
  const double wedge_share;
  const double line_band;
  const double line_share;
};

/// \brief The own-plane gate of the crease-aware choice: per centre the misfit
/// of its own plane over its region (its offset into `offset`) and of the
/// fitted quadric (quadric_gate). Only centres whose own plane fits poorly
/// (mean rho above `gate` times the lower quartile over centres; every centre
/// in a crease zone) and whose quadric leaves more than noise unexplained are
/// flagged in `crease_centre`. False (nothing flagged) without any fit.
/// Centres are visited in `order` (a permutation of the points; the results
/// do not depend on it).
bool
gateCreaseCentres(const CreaseChoice& choice,
                  const std::vector<Eigen::Vector3d>& positions,
                  const CurvatureModel& model,
                  const std::vector<std::uint8_t>& centre,
                  const std::vector<Eigen::Vector3d>& targets,
                  const std::vector<std::uint8_t>& zone,
                  const CreaseTargetOptions& o,
                  unsigned int threads,
                  const std::vector<std::uint32_t>& order,
                  std::vector<double>& offset,
                  std::vector<std::uint8_t>& crease_centre)
{
  const std::size_t n = positions.size();
  const auto nn = static_cast<std::ptrdiff_t>(n);
  const double gate = o.gate;
  const double s = choice.s;
  // Only centres whose own plane fits poorly (mean rho above `gate` times the
  // lower quartile over centres) look for another normal: on smooth shapes the own
  // plane's misfit is curvature, alike everywhere, and a tilted neighbour's
  // plane could fit a flank better.
  std::vector<double> own_fit(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<double> quadric_fit(n, std::numeric_limits<double>::quiet_NaN());
  const double quadric_gate = o.quadric_gate;
#pragma omp parallel num_threads(threads)
  {
    std::vector<double> r, sorted;
    std::vector<Eigen::Vector3d> rel;
#pragma omp for schedule(dynamic, 128)
    for (std::ptrdiff_t ii = 0; ii < nn; ++ii) {
      const std::size_t i = order[static_cast<std::size_t>(ii)];
      if (!centre[i])
        continue;
      rel.clear();
      for (std::uint32_t j : model.regionIndices(i))
        if (j < n && finite(positions[j]))
          rel.push_back(positions[j] - positions[i]);
      if (rel.size() < 3)
        continue;
      double c = 0.0;
      own_fit[i] = choice.planeScore(rel, targets[i], r, sorted, c) /
                   static_cast<double>(rel.size());
      offset[i] = c;
      // The misfit of the fitted quadric (stage 1's tensor on the centre's
      // normal): what the smooth model leaves unexplained.
      if (quadric_gate > 0 && quadricHeights(model[i], targets[i], rel, r)) {
        const double cq = choice.robustOffset(r, 0.0, -2.0 * s, 2.0 * s);
        quadric_fit[i] = choice.misfit(r, cq) / static_cast<double>(rel.size());
      }
    }
  }
  std::vector<double> fits;
  for (double f : own_fit)
    if (std::isfinite(f))
      fits.push_back(f);
  if (fits.empty())
    return false;
  // The lower quartile: where a third of the points are near creases (CAD
  // parts), the median is already a crease's misfit.
  const double fit_limit = gate * quantile(fits, 0.25);
  // Pure Gaussian noise of scale s leaves E[x^2 / (1 + x^2)] = 0.344 per
  // point (x = N(0, 1)): the quadric gate's unit.
  constexpr double kNoiseMisfit = 0.3443;
  const bool zones = zone.size() == n;
  for (std::size_t i = 0; i < n; ++i) {
    crease_centre[i] = gate > 0 && !(zones && zone[i]) ? own_fit[i] > fit_limit
                                                       : std::isfinite(own_fit[i]);
    if (quadric_gate > 0 && std::isfinite(quadric_fit[i]))
      crease_centre[i] =
          crease_centre[i] && quadric_fit[i] > quadric_gate * kNoiseMisfit;
  }
  return true;
}

/// \brief The local set of centre `i` into `rel`: its region's finite points
/// relative to it, cut to the nearest `local_points` (a stable sort: ties keep
/// the region's order; 0: the whole region).
void
localSet(std::size_t i,
         const std::vector<Eigen::Vector3d>& positions,
         const CurvatureModel& model,
         std::size_t local_points,
         std::vector<Eigen::Vector3d>& rel)
{
  const std::size_t n = positions.size();
  rel.clear();
  for (std::uint32_t j : model.regionIndices(i))
    if (j < n && finite(positions[j]))
      rel.push_back(positions[j] - positions[i]);
  // The nearest `local_points` (a stable sort: ties keep the region's
  // order).
  if (local_points > 0 && rel.size() > local_points) {
    std::stable_sort(
        rel.begin(), rel.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
          return a.squaredNorm() < b.squaredNorm();
        });
    rel.resize(local_points);
  }
}

} // namespace

double
regionHeightMad(const std::vector<Eigen::Vector3d>& positions,
                const Eigen::Vector3d& centre,
                const Eigen::Vector3d& normal,
                CurvatureModel::Span<std::uint32_t> region,
                std::size_t keep,
                std::vector<std::pair<double, double>>& near,
                std::vector<double>& r)
{
  const std::size_t n = positions.size();
  near.clear();
  r.clear();
  for (std::uint32_t j : region)
    if (j < n && finite(positions[j]))
      near.emplace_back((positions[j] - centre).squaredNorm(),
                        (positions[j] - centre).dot(normal));
  if (keep > 0 && near.size() > keep) {
    std::nth_element(near.begin(), near.begin() + keep, near.end());
    near.resize(keep);
  }
  for (const auto& q : near)
    r.push_back(q.second);
  if (r.size() < 3)
    return std::numeric_limits<double>::quiet_NaN();
  const double c = median(r);
  for (double& x : r)
    x = std::abs(x - c);
  return median(r);
}

void
NormalDenoisingEnergy::estimateNoiseScale(const std::vector<Eigen::Vector3d>& positions,
                                          const CurvatureModel& model,
                                          const std::vector<std::uint8_t>& centre)
{
  const std::size_t n = positions.size();
  const auto nn = static_cast<std::ptrdiff_t>(n);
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
      const std::size_t i = order_[static_cast<std::size_t>(ii)];
      if (centre[i])
        mad[i] = regionHeightMad(positions,
                                 positions[i],
                                 targets_[i],
                                 model.regionIndices(i),
                                 noise_neighbours_,
                                 near,
                                 r);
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

std::size_t
pickCreasePlane(const std::vector<Eigen::Vector3d>& rel,
                const std::vector<Eigen::Vector3d>& normals,
                double s,
                double margin,
                bool bounded,
                double& score)
{
  score = std::numeric_limits<double>::infinity();
  if (normals.empty() || !(s > 0))
    return 0;
  const CreaseChoice choice(CreaseTargetOptions{}, s, s);
  std::vector<double> r, sorted;
  double offset = 0.0;
  return choice.pickPlane(rel, normals, margin, bounded, r, sorted, offset, score);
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
  const bool wedge = options.crease_options.wedge;
  const bool two_face = options.crease_options.wedge && options.crease_options.two_face;
  const std::size_t n = positions.size();
  const auto nn = static_cast<std::ptrdiff_t>(n);
  if (!(noise_scale_ > 0))
    estimateNoiseScale(positions, model, centre);
  if (!(noise_scale_ > 0))
    return;
  const CreaseChoice choice(options.crease_options, noise_scale_, spacing_);

  // Per centre: the candidate normal (its own target first, then those of its
  // region within 90 degrees of it) of the best-fitting plane, score sum_j
  // rho((h_j - c) / s), rho(x) = x^2 / (1 + x^2), c the median height; the
  // first best candidate wins ties. Repeated `rounds` times, each round's
  // candidates the previous round's choices, so that face normals from beyond
  // the smeared band reach the points at the crease.
  const std::vector<Eigen::Vector3d> corrected(targets_);
  std::vector<Eigen::Vector3d> chosen(targets_);
  const double s = noise_scale_;
  if (!gateCreaseCentres(choice,
                         positions,
                         model,
                         centre,
                         targets_,
                         zone_,
                         options.crease_options,
                         threads_,
                         order_,
                         offset,
                         crease_centre))
    return;
  const bool zones = zone_.size() == n;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (two_face) {
    second_.assign(n, Eigen::Vector3d::Constant(nan));
    second_offset_.assign(n, 0.0);
    edge_dir_.assign(n, Eigen::Vector3d::Constant(nan));
    line_point_.assign(n, Eigen::Vector3d::Constant(nan));
  }
  // The local set of the choice: it grows as (s / (crease_points_noise h))^2.
  std::size_t local_points = 0;
  if (options.crease_options.points > 0) {
    const double ratio = options.crease_options.points_noise > 0
                             ? s / (options.crease_options.points_noise * spacing_)
                             : 1.0;
    local_points = static_cast<std::size_t>(options.crease_options.points *
                                            std::max(1.0, ratio * ratio));
  }
  for (int round = 0; round < rounds; ++round) {
#pragma omp parallel num_threads(threads_)
    {
      std::vector<double> r, sorted, hs;
      std::vector<Eigen::Vector3d> rel, outl;
#pragma omp for schedule(dynamic, 128)
      for (std::ptrdiff_t ii = 0; ii < nn; ++ii) {
        const std::size_t i = order_[static_cast<std::size_t>(ii)];
        if (!centre[i] || !crease_centre[i])
          continue;
        localSet(i, positions, model, local_points, rel);
        if (rel.size() < 3)
          continue;
        Eigen::Vector3d best;
        double best_offset = 0.0;
        choice.bestPlane(i,
                         rel,
                         model,
                         targets_,
                         corrected,
                         candidates_,
                         zones && zone_[i] ? options.crease_options.zone_margin
                                           : margin,
                         r,
                         sorted,
                         best,
                         best_offset);
        if (two_face) {
          second_[i] = Eigen::Vector3d::Constant(nan);
          edge_dir_[i] = Eigen::Vector3d::Constant(nan);
          line_point_[i] = Eigen::Vector3d::Constant(nan);
        }
        EdgeLine edge;
        if (wedge &&
            choice.wedgeSide(
                rel, model, targets_, i, best, best_offset, outl, hs, sorted, edge)) {
          line_point_[i] = edge.point;
          second_[i] = edge.normal;
          second_offset_[i] = edge.offset;
          edge_dir_[i] = edge.dir;
        }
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
      const std::size_t i = order_[static_cast<std::size_t>(ii)];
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

} // namespace detail
} // namespace locus
