/// \file robust_curvature_core.cpp
/// \brief Per-point mathematics of the robust curvature estimator
/// (Kalogerakis et al. 2009, section 3; ALGORITHM.md stage 1).
#include <locus/features/robust_curvature_core.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace locus {
namespace detail {

void
alignedTangentBasis(const Eigen::Vector3d& w,
                    const std::vector<Neighbour>& candidates,
                    Eigen::Vector3d& u,
                    Eigen::Vector3d& v)
{
  for (const auto& c : candidates) { // sorted by distance: the nearest first
    const Eigen::Vector3d t = c.p - c.p.dot(w) * w;
    const double len = t.norm();
    if (len > 1e-9 * c.p.norm() && len > 0.0) {
      u = t / len;
      v = w.cross(u);
      return;
    }
  }
  tangentBasis(w, u, v);
}

bool
minimumNeighbourhood(const std::vector<Neighbour>& candidates,
                     const Eigen::Vector3d& u,
                     const Eigen::Vector3d& v,
                     double threshold,
                     std::vector<int>& chosen)
{
  // The closest candidate (in the tangent plane) of each sector, at any
  // distance; a sector is empty for the boundary test when it has no candidate
  // within `threshold`.
  std::array<int, 6> best;
  std::array<double, 6> best_d2;
  best.fill(-1);
  best_d2.fill(std::numeric_limits<double>::infinity());
  const double t2 = threshold * threshold;
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const double x = candidates[c].p.dot(u), y = candidates[c].p.dot(v);
    const double d2 = x * x + y * y;
    if (!(d2 > 0.0)) // coincident with the centre in projection
      continue;
    // Sectors centred on multiples of 60 degrees from u (the nearest
    // candidate's direction sits mid-sector, so a flipped normal, which
    // mirrors the angles, gives the same partition).
    double angle = std::atan2(y, x) + kPi / 6.0; // (-5pi/6, 7pi/6]
    if (angle < 0)
      angle += 2.0 * kPi;
    int sector = static_cast<int>(angle / (kPi / 3.0));
    sector = std::min(std::max(sector, 0), 5);
    if (d2 < best_d2[static_cast<std::size_t>(sector)]) {
      best_d2[static_cast<std::size_t>(sector)] = d2;
      best[static_cast<std::size_t>(sector)] = static_cast<int>(c);
    }
  }
  chosen.clear();
  for (int s = 0; s < 6; ++s)
    if (best[static_cast<std::size_t>(s)] >= 0)
      chosen.push_back(best[static_cast<std::size_t>(s)]);
  // Boundary: two or more contiguous sectors (circularly) empty within the
  // threshold.
  auto empty = [&](int s) { return !(best_d2[static_cast<std::size_t>(s % 6)] <= t2); };
  for (int s = 0; s < 6; ++s)
    if (empty(s) && empty(s + 1))
      return true;
  return false;
}

double
medianNear(const double* values,
           std::size_t n,
           double hint,
           double band,
           std::vector<double>& buffer)
{
  if (n == 0)
    return 0.0;
  const std::size_t hi_rank = n / 2, lo_rank = n % 2 ? n / 2 : n / 2 - 1;
  buffer.resize(n);
  if (hint > 0.0 && band > 0.0) {
    // One branch-free sweep: count the values below the band and keep those
    // inside it; when the middle ranks fall in the band, select there only.
    const double lo = hint * (1.0 - band), hi = hint * (1.0 + band);
    std::size_t below = 0, kept = 0;
    double* b = buffer.data();
    for (std::size_t i = 0; i < n; ++i) {
      const double x = values[i];
      b[kept] = x;
      kept += static_cast<std::size_t>((x >= lo) & (x <= hi));
      below += static_cast<std::size_t>(x < lo);
    }
    if (below <= lo_rank && hi_rank < below + kept) {
      const std::size_t k = hi_rank - below;
      std::nth_element(b, b + k, b + kept);
      const double upper = b[k];
      if (lo_rank == hi_rank)
        return upper;
      // Both middle ranks are in the band (below <= lo_rank), so k >= 1.
      const double lower = *std::max_element(b, b + k);
      return 0.5 * (lower + upper);
    }
  }
  std::copy(values, values + n, buffer.begin());
  return median(buffer);
}

void
CurvatureWorkspace::clearSamples()
{
  ax.clear();
  ay.clear();
  bx.clear();
  by.clear();
  bz.clear();
  geo.clear();
  pj.clear();
  pk.clear();
}

void
buildSamples(const std::vector<Neighbour>& points,
             std::size_t count,
             const Eigen::Vector3d& u,
             const Eigen::Vector3d& v,
             const Eigen::Vector3d& w,
             double h_i,
             double geometric_floor,
             std::size_t max_pairs,
             CurvatureWorkspace& ws)
{
  const std::size_t m = std::min(count, points.size());
  // Every point once in the frame: the pair loop is then differences only.
  ws.qx.resize(m);
  ws.qy.resize(m);
  ws.qd2.resize(m);
  ws.mx.resize(m);
  ws.my.resize(m);
  ws.mz.resize(m);
  for (std::size_t j = 0; j < m; ++j) {
    const auto& q = points[j];
    ws.qx[j] = q.p.dot(u);
    ws.qy[j] = q.p.dot(v);
    ws.qd2[j] = q.p.squaredNorm();
    ws.mx[j] = q.n.dot(u);
    ws.my[j] = q.n.dot(v);
    ws.mz[j] = q.n.dot(w);
  }
  const std::size_t total = m * (m - (m > 0 ? 1 : 0)) / 2;
  const std::size_t stride =
      (max_pairs > 0 && total > max_pairs) ? (total + max_pairs - 1) / max_pairs : 1;
  const std::size_t capacity = (total + stride - 1) / stride;
  for (auto* a : {&ws.ax, &ws.ay, &ws.bx, &ws.by, &ws.bz, &ws.geo})
    a->resize(capacity);
  ws.pj.resize(capacity);
  ws.pk.resize(capacity);
  const double floor2 = (geometric_floor * h_i) * (geometric_floor * h_i);
  const double tiny2 = 1e-24 * h_i * h_i;
  // Evenly strided over the pair list (j-major): a deterministic subset.
  std::size_t skip = 0, n = 0;
  for (std::size_t j = 0; j < m; ++j) {
    for (std::size_t k = j + 1; k < m; ++k) {
      if (skip) {
        --skip;
        continue;
      }
      skip = stride - 1;
      const double x = ws.qx[k] - ws.qx[j], y = ws.qy[k] - ws.qy[j];
      if (!(x * x + y * y > tiny2) || n == capacity)
        continue;
      ws.ax[n] = x;
      ws.ay[n] = y;
      ws.bx[n] = ws.mx[k] - ws.mx[j];
      ws.by[n] = ws.my[k] - ws.my[j];
      ws.bz[n] = ws.mz[k] - ws.mz[j];
      ws.geo[n] = 1.0 / (0.5 * (ws.qd2[j] + ws.qd2[k]) + floor2);
      ws.pj[n] = static_cast<std::uint16_t>(j);
      ws.pk[n] = static_cast<std::uint16_t>(k);
      ++n;
    }
  }
  for (auto* a : {&ws.ax, &ws.ay, &ws.bx, &ws.by, &ws.bz, &ws.geo})
    a->resize(n);
  ws.pj.resize(n);
  ws.pk.resize(n);
}

namespace {

/// Weighted normal equations of the sample equation, accumulated sample by
/// sample (sums of w a a^T and w a b^T).
struct NormalEquations
{
  double m00{0}, m01{0}, m11{0};
  double r0x{0}, r0y{0}, r0z{0}, r1x{0}, r1y{0}, r1z{0};
  std::size_t count{0};

  void add(double w, double x, double y, double bx, double by, double bz)
  {
    const double wx = w * x, wy = w * y;
    m00 += wx * x;
    m01 += wx * y;
    m11 += wy * y;
    r0x += wx * bx;
    r0y += wx * by;
    r0z += wx * bz;
    r1x += wy * bx;
    r1y += wy * by;
    r1z += wy * bz;
  }

  /// Solves for G; false when the system is degenerate.
  bool solve(SampleEquation equation, Eigen::Matrix<double, 3, 2>& G) const
  {
    const double half_tr = 0.5 * (m00 + m11);
    const double disc = std::sqrt(0.25 * (m00 - m11) * (m00 - m11) + m01 * m01);
    const double lmax = half_tr + disc, lmin = half_tr - disc;
    if (!(lmax > 0.0) || !(lmin > 1e-8 * lmax))
      return false;
    if (equation == SampleEquation::ThreeRow) {
      // G^T = M^-1 R, closed form.
      const double det = m00 * m11 - m01 * m01;
      const double i00 = m11 / det, i01 = -m01 / det, i11 = m00 / det;
      G(0, 0) = i00 * r0x + i01 * r1x;
      G(0, 1) = i01 * r0x + i11 * r1x;
      G(1, 0) = i00 * r0y + i01 * r1y;
      G(1, 1) = i01 * r0y + i11 * r1y;
      G(2, 0) = i00 * r0z + i01 * r1z;
      G(2, 1) = i01 * r0z + i11 * r1z;
      return G.allFinite();
    }
    // Symmetric two-row form: unknowns (e, f, g), rows [x y 0] -> dn_u and
    // [0 x y] -> dn_v.
    Eigen::Matrix3d M;
    M << m00, m01, 0.0, m01, m00 + m11, m01, 0.0, m01, m11;
    const Eigen::Vector3d r(r0x, r1x + r0y, r1y);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
    if (!(es.eigenvalues()(2) > 0.0) ||
        !(es.eigenvalues()(0) > 1e-8 * es.eigenvalues()(2)))
      return false;
    const Eigen::Vector3d efg =
        es.eigenvectors() * (es.eigenvalues().cwiseInverse().asDiagonal() *
                             (es.eigenvectors().transpose() * r));
    G.setZero();
    G(0, 0) = efg(0);
    G(0, 1) = efg(1);
    G(1, 0) = efg(1);
    G(1, 1) = efg(2);
    return G.allFinite();
  }
};

inline Eigen::Matrix2d
shapeOperator(const Eigen::Matrix<double, 3, 2>& G)
{
  Eigen::Matrix2d S = G.topRows<2>();
  return 0.5 * (S + S.transpose());
}

/// Residual norms |b - G a| of every sample into `r` (the normal component
/// only in the three-row form).
void
residuals(const Eigen::Matrix<double, 3, 2>& G,
          SampleEquation equation,
          const CurvatureWorkspace& ws,
          double* r)
{
  const double g00 = G(0, 0), g01 = G(0, 1), g10 = G(1, 0), g11 = G(1, 1),
               g20 = G(2, 0), g21 = G(2, 1);
  const double zc = equation == SampleEquation::ThreeRow ? 1.0 : 0.0;
  const double* ax = ws.ax.data();
  const double* ay = ws.ay.data();
  const double* bx = ws.bx.data();
  const double* by = ws.by.data();
  const double* bz = ws.bz.data();
  const std::size_t n = ws.size();
  for (std::size_t s = 0; s < n; ++s) {
    const double ex = bx[s] - (g00 * ax[s] + g01 * ay[s]);
    const double ey = by[s] - (g10 * ax[s] + g11 * ay[s]);
    const double ez = zc * (bz[s] - (g20 * ax[s] + g21 * ay[s]));
    r[s] = std::sqrt(ex * ex + ey * ey + ez * ez);
  }
}

} // namespace

bool
solveSampleEquation(const CurvatureWorkspace& ws,
                    const double* w,
                    SampleEquation equation,
                    Eigen::Matrix<double, 3, 2>& G)
{
  NormalEquations ne;
  for (std::size_t s = 0; s < ws.size(); ++s) {
    const double ws_ = w ? w[s] : 1.0;
    if (ws_ > 0.0) {
      ne.add(ws_, ws.ax[s], ws.ay[s], ws.bx[s], ws.by[s], ws.bz[s]);
      ++ne.count;
    }
  }
  return ne.solve(equation, G);
}

FitResult
robustFit(const Eigen::Matrix<double, 3, 2>& initial,
          const RobustCurvatureOptions& opt,
          CurvatureWorkspace& ws)
{
  FitResult fit;
  const std::size_t n = ws.size();
  fit.G = initial;
  ws.r.resize(n);
  ws.w.resize(n);
  ws.gm.resize(n);
  ws.scratch.resize(n);
  const bool three = opt.sample_equation == SampleEquation::ThreeRow;
  // Scale floor: relative to the typical (mean) normal variation of the
  // samples.
  double mean_dn = 0.0;
  for (std::size_t s = 0; s < n; ++s)
    mean_dn += std::sqrt(ws.bx[s] * ws.bx[s] + ws.by[s] * ws.by[s] +
                         (three ? ws.bz[s] * ws.bz[s] : 0.0));
  mean_dn /= static_cast<double>(std::max<std::size_t>(n, 1));
  const double sigma_floor =
      std::max(opt.sigma_floor * mean_dn, std::numeric_limits<double>::min());
  Eigen::Matrix2d S_old = shapeOperator(fit.G);
  bool have_weights = false;
  double previous_median = 0.0;
  const double* ax = ws.ax.data();
  const double* ay = ws.ay.data();
  const double* bx = ws.bx.data();
  const double* by = ws.by.data();
  const double* bz = ws.bz.data();
  const double* r = ws.r.data();
  for (int it = 0; it < std::max(opt.max_iterations, 1); ++it) {
    residuals(fit.G, opt.sample_equation, ws, ws.r.data());
    // The median by selection; from the second iteration on, within a band
    // around the previous one (exact either way, just fewer values to select
    // from).
    previous_median = medianNear(r, n, previous_median, 0.2, ws.scratch);
    const double sigma = std::max(1.4826 * previous_median, sigma_floor);
    // Weights and the normal equations in one sweep.
    const double inv = 1.0 / sigma, cut = opt.trim * sigma;
    NormalEquations ne;
    for (std::size_t s = 0; s < n; ++s) {
      double gm = 0.0;
      if (!(r[s] > cut)) {
        const double x = r[s] * inv;
        const double d = 1.0 + x * x;
        gm = 2.0 / (d * d);
      }
      ws.gm[s] = gm;
      const double wt = ws.geo[s] * gm;
      ws.w[s] = wt;
      ne.add(wt, ax[s], ay[s], bx[s], by[s], bz[s]); // w = 0 adds nothing
      ne.count += wt > 0.0;
    }
    Eigen::Matrix<double, 3, 2> G_new;
    if (ne.count < 2 || !ne.solve(opt.sample_equation, G_new)) {
      if (!have_weights)
        fit.sigma = sigma; // keep the initial guess
      break;
    }
    have_weights = true;
    fit.sigma = sigma;
    fit.iterations = it + 1;
    fit.G = G_new;
    const Eigen::Matrix2d S_new = shapeOperator(G_new);
    const double change = (S_new - S_old).norm() / std::max(S_old.norm(), 1e-300);
    S_old = S_new;
    if (change < opt.tolerance)
      break;
  }
  fit.ok = have_weights;
  double gm_sum = 0.0;
  for (std::size_t s = 0; s < n; ++s)
    gm_sum += ws.gm[s];
  fit.confidence = n ? gm_sum / (2.0 * static_cast<double>(n)) : 0.0;
  return fit;
}

bool
localFrame(const Eigen::Vector3d& normal,
           const std::vector<Neighbour>& candidates,
           double boundary_threshold,
           Eigen::Vector3d& w,
           Eigen::Vector3d& u,
           Eigen::Vector3d& v,
           std::vector<int>& chosen,
           bool& boundary,
           double& h_i)
{
  chosen.clear();
  boundary = false;
  h_i = 0.0;
  const double nn = normal.norm();
  if (!(nn > 1e-12) || !normal.allFinite())
    return false;
  w = normal / nn;
  alignedTangentBasis(w, candidates, u, v);
  boundary = minimumNeighbourhood(candidates, u, v, boundary_threshold, chosen);
  if (chosen.size() < 2)
    return false;
  for (int c : chosen)
    h_i += candidates[static_cast<std::size_t>(c)].p.norm();
  h_i /= static_cast<double>(chosen.size());
  return h_i > 0.0;
}

namespace {

/// The starting tensor of a fit: the previous pass's tensor `prior` in the
/// frame (u, v, w), or least squares over every pair of the minimum
/// neighbourhood `chosen` of `candidates`, the centre included (zero, the
/// plane, when that is degenerate).
Eigen::Matrix<double, 3, 2>
initialTensor(const Eigen::Vector3d& w,
              const Eigen::Vector3d& u,
              const Eigen::Vector3d& v,
              std::uint32_t centre_index,
              const std::vector<Neighbour>& candidates,
              const std::vector<int>& chosen,
              const Eigen::Matrix3d* prior,
              double h_i,
              const RobustCurvatureOptions& opt,
              CurvatureWorkspace& ws)
{
  Eigen::Matrix<double, 3, 2> G0;
  if (prior && prior->allFinite()) {
    // A later pass: start from the previous pass's tensor in this frame.
    Eigen::Matrix3d F;
    F.col(0) = u;
    F.col(1) = v;
    F.col(2) = w;
    G0 = F.transpose() * (*prior) * F.leftCols<2>();
  } else {
    // Initial guess: least squares over every pair of the minimum
    // neighbourhood, the centre included.
    ws.minimum.clear();
    ws.minimum.push_back(Neighbour{Eigen::Vector3d::Zero(), w, centre_index});
    for (int c : chosen)
      ws.minimum.push_back(candidates[static_cast<std::size_t>(c)]);
    buildSamples(
        ws.minimum, ws.minimum.size(), u, v, w, h_i, opt.geometric_floor, 0, ws);
    if (!solveSampleEquation(ws, nullptr, opt.sample_equation, G0))
      G0.setZero(); // degenerate minimum neighbourhood: start from the plane
  }
  return G0;
}

/// The region of radius `radius` is a prefix of `region` (sorted by
/// distance): its length.
std::size_t
regionPrefix(const std::vector<Neighbour>& region, double radius)
{
  const double r2 = radius * radius;
  std::size_t m = 0;
  while (m < region.size() && region[m].p.squaredNorm() <= r2)
    ++m;
  return m;
}

/// \brief Data-driven operating region (an extension; docs/algorithm.md):
/// grows the ball (`radius`, its prefix `m` of `region`, its `fit`, the
/// samples in `ws`) while the residuals say noise dominates. Noise in the
/// normals gives residuals of the same scale at any distance; the model's bias
/// (the curvature varying over the region) grows with the distance from p_i.
/// So the larger fit is accepted while the median residual of its new samples
/// (those reaching a point beyond the accepted radius) stays within
/// (1 + adaptive_threshold) of the median residual of the samples inside.
void
growRegion(const std::vector<Neighbour>& region,
           const Eigen::Vector3d& w,
           const Eigen::Vector3d& u,
           const Eigen::Vector3d& v,
           double h_i,
           const RobustCurvatureOptions& opt,
           CurvatureWorkspace& ws,
           FitResult& fit,
           std::size_t& m,
           double& radius)
{
  const double max_radius = maxRegionFactor(opt) * h_i;
  while (radius < max_radius * (1.0 - 1e-12)) {
    const double next_radius = std::min(radius * opt.adaptive_growth, max_radius);
    const std::size_t next_m = regionPrefix(region, next_radius);
    if (next_m == m) {
      radius = next_radius;
      continue;
    }
    std::swap(ws.w, ws.keep_w);
    std::swap(ws.gm, ws.keep_gm);
    std::swap(ws.pj, ws.keep_pj);
    std::swap(ws.pk, ws.keep_pk);
    buildSamples(region, next_m, u, v, w, h_i, opt.geometric_floor, opt.max_pairs, ws);
    const FitResult next = ws.size() >= 3 ? robustFit(fit.G, opt, ws) : FitResult();
    bool accept = false;
    if (next.ok) {
      // Residuals of the larger fit, split by whether the sample reaches
      // beyond the accepted region (region positions are sorted by
      // distance, so "beyond" is pk >= m).
      residuals(next.G, opt.sample_equation, ws, ws.r.data());
      ws.scratch.clear();
      ws.acc.clear();
      for (std::size_t s = 0; s < ws.size(); ++s)
        (ws.pk[s] >= m ? ws.acc : ws.scratch).push_back(ws.r[s]);
      if (ws.scratch.size() >= 3 && ws.acc.size() >= 3) {
        const double inner = median(ws.scratch), outer = median(ws.acc);
        accept = outer <= (1.0 + opt.adaptive_threshold) * inner;
      }
    }
    if (!accept) {
      // Back to the accepted fit's weights and pairs.
      std::swap(ws.w, ws.keep_w);
      std::swap(ws.gm, ws.keep_gm);
      std::swap(ws.pj, ws.keep_pj);
      std::swap(ws.pk, ws.keep_pk);
      break;
    }
    fit = next;
    m = next_m;
    radius = next_radius;
  }
}

/// \brief The final weights w_i[p_j] of the region's first `m` points
/// (`region_weights`, normalised to sum 1) and the corrected normal n_i' =
/// unit(sum_j W_j (n_j + G (p_i - p_j))), never flipped against `w`.
Eigen::Vector3d
correctedNormal(const std::vector<Neighbour>& region,
                std::size_t m,
                const Eigen::Vector3d& w,
                const Eigen::Vector3d& u,
                const Eigen::Vector3d& v,
                const Eigen::Matrix<double, 3, 2>& G,
                CurvatureWorkspace& ws,
                std::vector<float>& region_weights)
{
  const std::size_t samples = ws.pj.size();
  // Final weights w_i[p_j] = sum_k w^i_jk, normalised to sum 1.
  double total = 0.0;
  ws.acc.assign(m, 0.0);
  for (std::size_t s = 0; s < samples; ++s) {
    ws.acc[ws.pj[s]] += ws.w[s];
    ws.acc[ws.pk[s]] += ws.w[s];
    total += 2.0 * ws.w[s];
  }
  // Corrected normal: n_i' = unit(sum_j W_j (n_j + G (p_i - p_j))).
  region_weights.assign(m, 0.f);
  Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < m; ++j) {
    const double W = total > 0 ? ws.acc[j] / total : 0.0;
    region_weights[j] = static_cast<float>(W);
    if (W <= 0.0)
      continue;
    const Eigen::Vector3d dp = -region[j].p; // p_i - p_j
    const Eigen::Vector3d pred = G * Eigen::Vector2d(dp.dot(u), dp.dot(v));
    nsum += W * (region[j].n + pred.x() * u + pred.y() * v + pred.z() * w);
  }
  Eigen::Vector3d corrected = nsum.norm() > 0 ? nsum.normalized() : w;
  if (corrected.dot(w) < 0) // never flip the orientation
    corrected = w;
  return corrected;
}

/// The record of a fit: its frame, shape operator (S = shapeOperator(G)) and
/// principal curvatures and directions, corrected normal, spacing, fit
/// statistics and flags (boundary, umbilic).
void
writeRecord(const FitResult& fit,
            const Eigen::Vector3d& w,
            const Eigen::Vector3d& u,
            const Eigen::Vector3d& v,
            const Eigen::Vector3d& corrected,
            bool boundary,
            double h_i,
            double spacing,
            const RobustCurvatureOptions& opt,
            CurvatureRecord& record)
{
  const Eigen::Matrix2d S = shapeOperator(fit.G);
  // Closed-form eigen-decomposition of the symmetric 2x2 S.
  const double e = S(0, 0), f = S(0, 1), g = S(1, 1);
  const double mean = 0.5 * (e + g);
  const double rad = std::sqrt(0.25 * (e - g) * (e - g) + f * f);
  const double k1 = mean + rad, k2 = mean - rad;
  const double theta = 0.5 * std::atan2(2.0 * f, e - g);
  const Eigen::Vector3d d1 = (std::cos(theta) * u + std::sin(theta) * v).normalized();
  const Eigen::Vector3d d2 = w.cross(d1);

  record.u = u.cast<float>();
  record.v = v.cast<float>();
  record.w = w.cast<float>();
  record.s_uu = static_cast<float>(e);
  record.s_uv = static_cast<float>(f);
  record.s_vv = static_cast<float>(g);
  record.k1 = static_cast<float>(k1);
  record.k2 = static_cast<float>(k2);
  record.d1 = d1.cast<float>();
  record.d2 = d2.cast<float>();
  record.corrected_normal = corrected.cast<float>();
  record.h = static_cast<float>(h_i);
  record.confidence = static_cast<float>(fit.confidence);
  record.sigma = static_cast<float>(fit.sigma);
  record.iterations = static_cast<std::uint16_t>(fit.iterations);
  std::uint32_t flags = 0;
  if (boundary)
    flags |= FLAG_BOUNDARY;
  const double amax = std::max(std::abs(k1), std::abs(k2));
  const double amin = std::min(std::abs(k1), std::abs(k2));
  const bool flat = amax < opt.flat_curvature / spacing;
  const bool round = k1 * k2 > 0.0 && amin > opt.umbilic_ratio * amax;
  if (flat || round)
    flags |= FLAG_UMBILIC;
  record.flags = flags;
}

} // namespace

bool
estimateFromRegion(const Eigen::Vector3d& w,
                   const Eigen::Vector3d& u,
                   const Eigen::Vector3d& v,
                   std::uint32_t centre_index,
                   const std::vector<Neighbour>& candidates,
                   const std::vector<int>& chosen,
                   const Eigen::Matrix3d* prior,
                   bool boundary,
                   double h_i,
                   const std::vector<Neighbour>& region,
                   double spacing,
                   const RobustCurvatureOptions& opt,
                   CurvatureWorkspace& ws,
                   CurvatureRecord& record,
                   std::size_t& used,
                   std::vector<float>& region_weights)
{
  used = 0;
  region_weights.clear();
  const Eigen::Matrix<double, 3, 2> G0 =
      initialTensor(w, u, v, centre_index, candidates, chosen, prior, h_i, opt, ws);

  double radius = opt.region_factor * h_i;
  std::size_t m = regionPrefix(region, radius);
  buildSamples(region, m, u, v, w, h_i, opt.geometric_floor, opt.max_pairs, ws);
  if (ws.size() < 3)
    return false;
  FitResult fit = robustFit(G0, opt, ws);
  if (!fit.ok)
    return false;
  if (opt.adaptive_region && opt.adaptive_growth > 1.0)
    growRegion(region, w, u, v, h_i, opt, ws, fit, m, radius);
  used = m;
  const Eigen::Vector3d corrected =
      correctedNormal(region, m, w, u, v, fit.G, ws, region_weights);
  writeRecord(fit, w, u, v, corrected, boundary, h_i, spacing, opt, record);
  return true;
}

} // namespace detail
} // namespace locus
