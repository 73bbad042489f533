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
tangentBasis(const Eigen::Vector3d& w, Eigen::Vector3d& u, Eigen::Vector3d& v)
{
  // The axis least aligned with w, projected: deterministic and well conditioned.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  if (std::abs(w.y()) < std::abs(w.x()) && std::abs(w.y()) <= std::abs(w.z()))
    axis = Eigen::Vector3d::UnitY();
  else if (std::abs(w.z()) < std::abs(w.x()) && std::abs(w.z()) < std::abs(w.y()))
    axis = Eigen::Vector3d::UnitZ();
  u = (axis - axis.dot(w) * w).normalized();
  v = w.cross(u);
}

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
    double angle = std::atan2(y, x) + M_PI / 6.0; // (-5pi/6, 7pi/6]
    if (angle < 0)
      angle += 2.0 * M_PI;
    int sector = static_cast<int>(angle / (M_PI / 3.0));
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
median(std::vector<double>& values)
{
  if (values.empty())
    return 0.0;
  const std::size_t mid = values.size() / 2;
  std::nth_element(
      values.begin(), values.begin() + static_cast<long>(mid), values.end());
  const double hi = values[mid];
  if (values.size() % 2)
    return hi;
  const double lo =
      *std::max_element(values.begin(), values.begin() + static_cast<long>(mid));
  return 0.5 * (lo + hi);
}

void
buildSamples(const std::vector<Neighbour>& points,
             const Eigen::Vector3d& u,
             const Eigen::Vector3d& v,
             const Eigen::Vector3d& w,
             double h_i,
             const RobustCurvatureOptions& opt,
             CurvatureWorkspace& ws)
{
  ws.a.clear();
  ws.b.clear();
  ws.geo.clear();
  ws.pj.clear();
  ws.pk.clear();
  const std::size_t m = points.size();
  const std::size_t total = m * (m - (m > 0 ? 1 : 0)) / 2;
  const std::size_t stride = (opt.max_pairs > 0 && total > opt.max_pairs)
                                 ? (total + opt.max_pairs - 1) / opt.max_pairs
                                 : 1;
  const double floor2 = (opt.geometric_floor * h_i) * (opt.geometric_floor * h_i);
  const double tiny2 = 1e-24 * h_i * h_i;
  std::size_t pair = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const double dj2 = points[j].p.squaredNorm();
    for (std::size_t k = j + 1; k < m; ++k, ++pair) {
      if (stride > 1 && pair % stride)
        continue;
      const Eigen::Vector3d dp = points[k].p - points[j].p;
      const Eigen::Vector2d a(dp.dot(u), dp.dot(v));
      if (!(a.squaredNorm() > tiny2))
        continue;
      const Eigen::Vector3d dn = points[k].n - points[j].n;
      ws.a.push_back(a);
      ws.b.emplace_back(dn.dot(u), dn.dot(v), dn.dot(w));
      const double mean_d2 = 0.5 * (dj2 + points[k].p.squaredNorm());
      ws.geo.push_back(1.0 / (mean_d2 + floor2));
      ws.pj.push_back(static_cast<std::uint16_t>(j));
      ws.pk.push_back(static_cast<std::uint16_t>(k));
    }
  }
}

bool
solveSampleEquation(const CurvatureWorkspace& ws,
                    const std::vector<double>& w,
                    SampleEquation equation,
                    Eigen::Matrix<double, 3, 2>& G)
{
  const std::size_t n = ws.a.size();
  if (equation == SampleEquation::ThreeRow) {
    Eigen::Matrix2d M = Eigen::Matrix2d::Zero();
    Eigen::Matrix<double, 2, 3> R = Eigen::Matrix<double, 2, 3>::Zero();
    for (std::size_t s = 0; s < n; ++s) {
      const double ws_ = w.empty() ? 1.0 : w[s];
      if (ws_ <= 0.0)
        continue;
      M.noalias() += ws_ * ws.a[s] * ws.a[s].transpose();
      R.noalias() += ws_ * ws.a[s] * ws.b[s].transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(M);
    const double lmax = es.eigenvalues()(1), lmin = es.eigenvalues()(0);
    if (!(lmax > 0.0) || !(lmin > 1e-8 * lmax))
      return false;
    G = (M.inverse() * R).transpose();
    return G.allFinite();
  }
  // Symmetric two-row form: unknowns (e, f, g), rows [x y 0] -> dn_u,
  // [0 x y] -> dn_v.
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (std::size_t s = 0; s < n; ++s) {
    const double ws_ = w.empty() ? 1.0 : w[s];
    if (ws_ <= 0.0)
      continue;
    const double x = ws.a[s].x(), y = ws.a[s].y();
    const Eigen::Vector3d r1(x, y, 0.0), r2(0.0, x, y);
    M.noalias() += ws_ * (r1 * r1.transpose() + r2 * r2.transpose());
    r.noalias() += ws_ * (r1 * ws.b[s].x() + r2 * ws.b[s].y());
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
  const double lmax = es.eigenvalues()(2), lmin = es.eigenvalues()(0);
  if (!(lmax > 0.0) || !(lmin > 1e-8 * lmax))
    return false;
  const Eigen::Vector3d efg = M.ldlt().solve(r);
  G.setZero();
  G(0, 0) = efg(0);
  G(0, 1) = efg(1);
  G(1, 0) = efg(1);
  G(1, 1) = efg(2);
  return G.allFinite();
}

namespace {

inline Eigen::Matrix2d
shapeOperator(const Eigen::Matrix<double, 3, 2>& G)
{
  Eigen::Matrix2d S = G.topRows<2>();
  return 0.5 * (S + S.transpose());
}

inline double
residual(const Eigen::Matrix<double, 3, 2>& G,
         const Eigen::Vector2d& a,
         const Eigen::Vector3d& b,
         SampleEquation equation)
{
  const Eigen::Vector3d pred = G * a;
  if (equation == SampleEquation::ThreeRow)
    return (b - pred).norm();
  return (b.head<2>() - pred.head<2>()).norm();
}

} // namespace

FitResult
robustFit(const Eigen::Matrix<double, 3, 2>& initial,
          const RobustCurvatureOptions& opt,
          CurvatureWorkspace& ws)
{
  FitResult fit;
  const std::size_t n = ws.a.size();
  fit.G = initial;
  ws.r.resize(n);
  ws.w.resize(n);
  ws.gm.resize(n);
  // Scale floor: relative to the typical normal variation of the samples.
  ws.scratch.resize(n);
  for (std::size_t s = 0; s < n; ++s)
    ws.scratch[s] = opt.equation == SampleEquation::ThreeRow ? ws.b[s].norm()
                                                             : ws.b[s].head<2>().norm();
  const double sigma_floor = std::max(opt.sigma_floor * median(ws.scratch),
                                      std::numeric_limits<double>::min());
  Eigen::Matrix2d S_old = shapeOperator(fit.G);
  bool have_weights = false;
  for (int it = 0; it < std::max(opt.max_iterations, 1); ++it) {
    for (std::size_t s = 0; s < n; ++s)
      ws.r[s] = residual(fit.G, ws.a[s], ws.b[s], opt.equation);
    ws.scratch.assign(ws.r.begin(), ws.r.end());
    const double sigma = std::max(1.4826 * median(ws.scratch), sigma_floor);
    std::size_t kept = 0;
    for (std::size_t s = 0; s < n; ++s) {
      const double x = ws.r[s] / sigma;
      if (ws.r[s] > opt.trim * sigma) {
        ws.gm[s] = 0.0;
      } else {
        const double d = 1.0 + x * x;
        ws.gm[s] = 2.0 / (d * d);
        ++kept;
      }
      ws.w[s] = ws.geo[s] * ws.gm[s];
    }
    Eigen::Matrix<double, 3, 2> G_new;
    if (kept < 2 || !solveSampleEquation(ws, ws.w, opt.equation, G_new)) {
      if (!have_weights) {
        // Keep the initial guess; weights from its residuals.
        fit.sigma = sigma;
      }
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
estimateFromRegion(const Eigen::Vector3d& w,
                   const Eigen::Vector3d& u,
                   const Eigen::Vector3d& v,
                   std::uint32_t centre_index,
                   const std::vector<Neighbour>& candidates,
                   const std::vector<int>& chosen,
                   bool boundary,
                   double h_i,
                   const std::vector<Neighbour>& region,
                   double spacing,
                   const RobustCurvatureOptions& opt,
                   CurvatureWorkspace& ws,
                   CurvatureRecord& record,
                   std::vector<float>& region_weights)
{
  region_weights.assign(region.size(), 0.f);
  // Initial guess: least squares over every pair of the minimum neighbourhood,
  // the centre included.
  std::vector<Neighbour> minimum;
  minimum.reserve(chosen.size() + 1);
  minimum.push_back(Neighbour{Eigen::Vector3d::Zero(), w, centre_index});
  for (int c : chosen)
    minimum.push_back(candidates[static_cast<std::size_t>(c)]);
  RobustCurvatureOptions all_pairs = opt;
  all_pairs.max_pairs = 0;
  buildSamples(minimum, u, v, w, h_i, all_pairs, ws);
  Eigen::Matrix<double, 3, 2> G0;
  if (!solveSampleEquation(ws, {}, opt.equation, G0))
    G0.setZero(); // degenerate minimum neighbourhood: start from the plane
  // Operating region samples and IRLS.
  buildSamples(region, u, v, w, h_i, opt, ws);
  if (ws.a.size() < 3)
    return false;
  const FitResult fit = robustFit(G0, opt, ws);
  if (!fit.ok)
    return false;

  const Eigen::Matrix2d S = shapeOperator(fit.G);
  // Closed-form eigen-decomposition of the symmetric 2x2 S.
  const double e = S(0, 0), f = S(0, 1), g = S(1, 1);
  const double mean = 0.5 * (e + g);
  const double rad = std::sqrt(0.25 * (e - g) * (e - g) + f * f);
  const double k1 = mean + rad, k2 = mean - rad;
  const double theta = 0.5 * std::atan2(2.0 * f, e - g);
  const Eigen::Vector3d d1 = (std::cos(theta) * u + std::sin(theta) * v).normalized();
  const Eigen::Vector3d d2 = w.cross(d1);

  // Final weights w_i[p_j] = sum_k w^i_jk, normalised to sum 1.
  double total = 0.0;
  std::vector<double> acc(region.size(), 0.0);
  for (std::size_t s = 0; s < ws.a.size(); ++s) {
    acc[ws.pj[s]] += ws.w[s];
    acc[ws.pk[s]] += ws.w[s];
    total += 2.0 * ws.w[s];
  }
  // Corrected normal: n_i' = unit(sum_j W_j (n_j + G (p_i - p_j))).
  Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < region.size(); ++j) {
    const double W = total > 0 ? acc[j] / total : 0.0;
    region_weights[j] = static_cast<float>(W);
    if (W <= 0.0)
      continue;
    const Eigen::Vector3d dp = -region[j].p; // p_i - p_j
    const Eigen::Vector3d pred = fit.G * Eigen::Vector2d(dp.dot(u), dp.dot(v));
    nsum += W * (region[j].n + pred.x() * u + pred.y() * v + pred.z() * w);
  }
  Eigen::Vector3d corrected = nsum.norm() > 0 ? nsum.normalized() : w;
  if (corrected.dot(w) < 0) // never flip the orientation
    corrected = w;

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
  return true;
}

} // namespace detail
} // namespace locus
