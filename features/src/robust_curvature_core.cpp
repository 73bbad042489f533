/// \file robust_curvature_core.cpp
/// \brief Per-point mathematics of the robust curvature estimator
/// (Kalogerakis et al. 2009, section 3; ALGORITHM.md stage 1).
#include <locus/features/robust_curvature_core.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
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

namespace {
/// The sector by the formula (tangentSector's reference and its fallback).
int
sectorByAngle(double x, double y)
{
  double angle = std::atan2(y, x) + kPi / 6.0; // (-5pi/6, 7pi/6]
  if (angle < 0)
    angle += 2.0 * kPi;
  const int sector = static_cast<int>(angle / (kPi / 3.0));
  return std::min(std::max(sector, 0), 5);
}
} // namespace

int
tangentSector(double x, double y)
{
  // r sin(phi - theta) for the boundary angles theta = pi/6, pi/2, 5pi/6 (the
  // lines through -5pi/6, -pi/2, -pi/6 too): each sector is one pattern of
  // their signs.
  constexpr double kCos30 = 0.86602540378443864676;
  const double a = kCos30 * y - 0.5 * x;  // > 0: phi in (pi/6, 7pi/6)
  const double c = -kCos30 * y - 0.5 * x; // > 0: phi in (5pi/6, 11pi/6)
  const double size = std::abs(x) + std::abs(y);
  const double margin = 1e-9 * size;
  if (!(size > 1e-280) || !(std::abs(a) > margin) || !(std::abs(x) > margin) ||
      !(std::abs(c) > margin))
    return sectorByAngle(x, y);
  // Index (a > 0, x > 0, c > 0) as bits 4, 2, 1; patterns 0 and 7 cannot occur.
  static constexpr int kSector[8] = {0, 4, 0, 5, 2, 3, 1, 0};
  return kSector[(a > 0.0) * 4 + (x > 0.0) * 2 + (c > 0.0)];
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
    const int sector = tangentSector(x, y);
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

void
sortByDistance(std::vector<DistanceKey>& keys,
               std::vector<DistanceKey>& spare,
               std::vector<std::uint32_t>& counts)
{
  const auto before = [](const DistanceKey& a, const DistanceKey& b) {
    return a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index);
  };
  const std::size_t n = keys.size();
  double top = 0.0;
  for (const DistanceKey& k : keys)
    top = std::max(top, k.d2);
  // Small sets, and distances that are not all finite and positive, take the
  // plain sort.
  constexpr std::size_t kPerBucket = 4;
  if (n < 64 || !(top > 0.0) || !std::isfinite(top)) {
    std::sort(keys.begin(), keys.end(), before);
    return;
  }
  const std::size_t buckets = n / kPerBucket;
  // Monotone in d2 (a rounded product and a truncation), so a bucket never
  // holds a key that sorts after one of the next bucket's.
  const double scale = static_cast<double>(buckets) / top;
  const auto bucket = [&](double d2) {
    return std::min(static_cast<std::size_t>(d2 * scale), buckets - 1);
  };
  counts.assign(buckets + 1, 0);
  for (const DistanceKey& k : keys) {
    if (!(k.d2 >= 0.0)) { // NaN or negative: not a distance
      std::sort(keys.begin(), keys.end(), before);
      return;
    }
    ++counts[bucket(k.d2) + 1];
  }
  for (std::size_t b = 1; b <= buckets; ++b)
    counts[b] += counts[b - 1];
  spare.resize(n);
  for (const DistanceKey& k : keys)
    spare[counts[bucket(k.d2)]++] = k;
  // counts[b] is now the end of bucket b.
  std::size_t start = 0;
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t end = counts[b];
    if (end - start > 32) { // clustered distances: no quadratic insertion
      std::sort(spare.begin() + static_cast<std::ptrdiff_t>(start),
                spare.begin() + static_cast<std::ptrdiff_t>(end),
                before);
      start = end;
      continue;
    }
    for (std::size_t i = start + 1; i < end; ++i) { // insertion sort
      const DistanceKey k = spare[i];
      std::size_t j = i;
      for (; j > start && before(k, spare[j - 1]); --j)
        spare[j] = spare[j - 1];
      spare[j] = k;
    }
    start = end;
  }
  keys.swap(spare);
}

namespace {

/// Places the value of rank `k` of `a[0, n)` at `a[k]`, the smaller ones
/// before it (as std::nth_element): quickselect with a median-of-three pivot
/// and a branch-free partition (a residual vector of a few hundred values is
/// selected several times per fit); std::nth_element takes over a range that
/// does not shrink fast enough (many equal values), so it stays O(n log n).
void
selectRank(double* a, std::size_t n, std::size_t k)
{
  std::size_t lo = 0, hi = n;
  int rounds = 0;
  while (hi - lo > 16) {
    if (++rounds > 64) {
      std::nth_element(a + lo, a + k, a + hi);
      return;
    }
    const std::size_t mid = lo + (hi - lo) / 2, last = hi - 1;
    // Median of three to the end.
    if (a[mid] < a[lo])
      std::swap(a[mid], a[lo]);
    if (a[last] < a[lo])
      std::swap(a[last], a[lo]);
    if (a[mid] < a[last])
      std::swap(a[mid], a[last]);
    const double pivot = a[last];
    std::size_t i = lo;
    for (std::size_t j = lo; j < last; ++j) {
      const double x = a[j];
      a[j] = a[i];
      a[i] = x;
      i += static_cast<std::size_t>(x < pivot);
    }
    std::swap(a[i], a[last]);
    if (k == i)
      return;
    if (k < i)
      hi = i;
    else
      lo = i + 1;
  }
  // Insertion sort of the last few.
  for (std::size_t j = lo + 1; j < hi; ++j) {
    const double x = a[j];
    std::size_t t = j;
    for (; t > lo && x < a[t - 1]; --t)
      a[t] = a[t - 1];
    a[t] = x;
  }
}

/// The middle order statistics of `values` (ranks (n - 1) / 2 and n / 2; the
/// same value when n is odd), n > 0. With a band `lo < hi` one branch-free
/// sweep splits the values into those below, inside and above it, and the
/// selection runs on the part that holds each rank; without, on all of them.
void
middleValues(const double* values,
             std::size_t n,
             double lo,
             double hi,
             std::vector<double>& buffer,
             double& lower,
             double& upper)
{
  const std::size_t hi_rank = n / 2, lo_rank = (n - 1) / 2;
  if (!(lo > 0.0 && hi > lo)) {
    buffer.assign(values, values + n);
    double* b = buffer.data();
    selectRank(b, n, hi_rank);
    upper = b[hi_rank];
    lower = lo_rank == hi_rank ? upper : *std::max_element(b, b + hi_rank);
    return;
  }
  buffer.resize(3 * n);
  double* part[3] = {buffer.data(), buffer.data() + n, buffer.data() + 2 * n};
  std::size_t count[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const double x = values[i];
    part[0][count[0]] = x;
    part[1][count[1]] = x;
    part[2][count[2]] = x;
    const auto below = static_cast<std::size_t>(x < lo);
    const auto above = static_cast<std::size_t>(x > hi);
    count[0] += below;
    count[2] += above;
    count[1] += 1 - below - above;
  }
  // Rank r of the whole: the part that holds it and the rank within it.
  const auto locate = [&](std::size_t r, std::size_t& g) {
    g = 0;
    while (r >= count[g]) // the ranks are < n, so a part holds each
      r -= count[g++];
    return r;
  };
  std::size_t g_hi = 0, g_lo = 0;
  const std::size_t k = locate(hi_rank, g_hi);
  double* b = part[g_hi];
  selectRank(b, count[g_hi], k);
  upper = b[k];
  if (lo_rank == hi_rank) {
    lower = upper;
    return;
  }
  locate(lo_rank, g_lo);
  // The rank just below: in the same part before `k`, or the largest of the
  // nearest non-empty part below.
  lower = g_lo == g_hi ? *std::max_element(b, b + k)
                       : *std::max_element(part[g_lo], part[g_lo] + count[g_lo]);
}

} // namespace

double
medianNear(const double* values,
           std::size_t n,
           double hint,
           double band,
           std::vector<double>& buffer)
{
  if (n == 0)
    return 0.0;
  double lower = 0.0, upper = 0.0;
  middleValues(
      values, n, hint * (1.0 - band), hint * (1.0 + band), buffer, lower, upper);
  return 0.5 * (lower + upper);
}

double
medianRootNear(const double* squares,
               std::size_t n,
               double hint,
               double band,
               std::vector<double>& buffer)
{
  if (n == 0)
    return 0.0;
  const double lo = hint * (1.0 - band), hi = hint * (1.0 + band);
  double lower = 0.0, upper = 0.0;
  middleValues(squares, n, lo * std::abs(lo), hi * hi, buffer, lower, upper);
  return 0.5 * (std::sqrt(lower) + std::sqrt(upper));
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

namespace {

/// Fixed uniform 32-bit keys A, B of the region ranks 0..8191 (splitmix64
/// of the rank, two streams): the hashed pair subsets of buildSamples.
struct RankKeys
{
  std::vector<std::uint32_t> a, b;
};

const RankKeys&
rankKeys()
{
  static const RankKeys keys = [] {
    RankKeys k;
    const auto mix = [](std::uint64_t x) {
      x += 0x9e3779b97f4a7c15ull;
      x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
      x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
      return x ^ (x >> 31);
    };
    for (std::uint64_t r = 0; r < 8192; ++r) {
      k.a.push_back(static_cast<std::uint32_t>(mix(2 * r) >> 32));
      k.b.push_back(static_cast<std::uint32_t>(mix(2 * r + 1) >> 32));
    }
    return k;
  }();
  return keys;
}

/// The pairs (j < k) of the first `m` points into `ws.pj`, `ws.pk`: every
/// `stride`-th of the j-major pair list.
void
stridedPairs(std::size_t m, std::size_t max_pairs, CurvatureWorkspace& ws)
{
  const std::size_t total = m * (m - (m > 0 ? 1 : 0)) / 2;
  const std::size_t stride =
      (max_pairs > 0 && total > max_pairs) ? (total + max_pairs - 1) / max_pairs : 1;
  ws.pj.reserve((total + stride - 1) / stride);
  ws.pk.reserve(ws.pj.capacity());
  std::size_t skip = 0;
  for (std::size_t j = 0; j < m; ++j) {
    for (std::size_t k = j + 1; k < m; ++k) {
      if (skip) {
        // Jump over the skipped pairs of this row at once.
        const std::size_t jump = std::min(skip, m - k);
        skip -= jump;
        k += jump - 1;
        continue;
      }
      skip = stride - 1;
      ws.pj.push_back(static_cast<std::uint16_t>(j));
      ws.pk.push_back(static_cast<std::uint16_t>(k));
    }
  }
}

/// The pairs (j < k < m) whose key `(A_j + B_k) mod 2^32` is at most `cut`,
/// row by row: the keep mask of a row in one vectorisable sweep, then the kept
/// pairs from the mask eight at a time (k-major, j ascending).
void
maskedPairs(std::size_t m, std::uint32_t cut, CurvatureWorkspace& ws)
{
  const auto& keys = rankKeys();
  thread_local std::vector<std::uint8_t> mask;
  mask.assign(m + 8, 0);
  const std::uint32_t* a = keys.a.data();
  std::uint8_t* keep = mask.data();
  for (std::size_t k = 1; k < m; ++k) {
    const std::uint32_t bk = keys.b[k];
    for (std::size_t j = 0; j < k; ++j)
      keep[j] = static_cast<std::uint32_t>(a[j] + bk) <= cut;
    for (std::size_t j0 = 0; j0 < k; j0 += 8) {
      std::uint64_t word;
      std::memcpy(&word, keep + j0, sizeof(word));
      if (!word)
        continue;
      for (std::size_t j = j0; j < std::min(j0 + 8, k); ++j)
        if (keep[j]) {
          ws.pj.push_back(static_cast<std::uint16_t>(j));
          ws.pk.push_back(static_cast<std::uint16_t>(k));
        }
    }
  }
}

/// The pairs (j < k) of the first `m` points into `ws.pj`, `ws.pk` whose key
/// `(A_j + B_k) mod 2^32`, as a fraction of 2^32, is below `max_pairs / all
/// pairs`: a uniform subset, nested across rates, at one addition per pair
/// (maskedPairs), and once per thread for each region size.
void
hashedPairs(std::size_t m, std::size_t max_pairs, CurvatureWorkspace& ws)
{
  const std::size_t total = m * (m - (m > 0 ? 1 : 0)) / 2;
  const double rate = (max_pairs == 0 || total <= max_pairs)
                          ? 1.0
                          : static_cast<double>(max_pairs) / static_cast<double>(total);
  const auto& keys = rankKeys();
  // Every pair when there are few; also past the key table (8192 points),
  // which the ladder's regions (at most kMaxRegionPoints) never reach.
  if (rate >= 1.0 || m > keys.a.size()) {
    ws.pj.reserve(total);
    ws.pk.reserve(total);
    for (std::size_t k = 1; k < m; ++k)
      for (std::size_t j = 0; j < k; ++j) {
        ws.pj.push_back(static_cast<std::uint16_t>(j));
        ws.pk.push_back(static_cast<std::uint16_t>(k));
      }
    return;
  }
  // The subset depends on (m, max_pairs) alone and recurs for every point:
  // kept per thread for regions up to kMemoPoints points (a few hundred pairs
  // each).
  constexpr std::size_t kMemoPoints = 2048;
  struct Memo
  {
    std::size_t max_pairs{0};
    std::vector<std::vector<std::uint16_t>> pj, pk;
  };
  thread_local Memo memo_tls;
  Memo& memo = memo_tls;
  if (memo.max_pairs != max_pairs) {
    memo.max_pairs = max_pairs;
    memo.pj.assign(kMemoPoints + 1, {});
    memo.pk.assign(kMemoPoints + 1, {});
  }
  if (m <= kMemoPoints && !memo.pj[m].empty()) {
    ws.pj = memo.pj[m];
    ws.pk = memo.pk[m];
    return;
  }
  const auto cut = static_cast<std::uint32_t>(rate * 4294967295.0);
  ws.pj.reserve(
      std::min(total, static_cast<std::size_t>(1.5 * rate * double(total)) + 64));
  ws.pk.reserve(ws.pj.capacity());
  maskedPairs(m, cut, ws);
  if (m <= kMemoPoints) {
    memo.pj[m] = ws.pj;
    memo.pk[m] = ws.pk;
  }
}

} // namespace

void
buildSamples(const std::vector<Neighbour>& points,
             std::size_t count,
             const Eigen::Vector3d& u,
             const Eigen::Vector3d& v,
             const Eigen::Vector3d& w,
             double h_i,
             double geometric_floor,
             std::size_t max_pairs,
             CurvatureWorkspace& ws,
             PairSubset subset)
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
  ws.pj.clear();
  ws.pk.clear();
  if (subset == PairSubset::Hashed)
    hashedPairs(m, max_pairs, ws);
  else
    stridedPairs(m, max_pairs, ws);
  // The samples of the chosen pairs (coincident projections dropped).
  const double floor2 = (geometric_floor * h_i) * (geometric_floor * h_i);
  const double tiny2 = 1e-24 * h_i * h_i;
  const std::size_t kept = ws.pj.size();
  for (auto* a : {&ws.ax, &ws.ay, &ws.bx, &ws.by, &ws.bz, &ws.geo})
    a->resize(kept);
  std::size_t n = 0;
  for (std::size_t t = 0; t < kept; ++t) {
    const std::size_t j = ws.pj[t], k = ws.pk[t];
    const double x = ws.qx[k] - ws.qx[j], y = ws.qy[k] - ws.qy[j];
    if (!(x * x + y * y > tiny2))
      continue;
    ws.ax[n] = x;
    ws.ay[n] = y;
    ws.bx[n] = ws.mx[k] - ws.mx[j];
    ws.by[n] = ws.my[k] - ws.my[j];
    ws.bz[n] = ws.mz[k] - ws.mz[j];
    ws.geo[n] = 1.0 / (0.5 * (ws.qd2[j] + ws.qd2[k]) + floor2);
    ws.pj[n] = ws.pj[t];
    ws.pk[n] = ws.pk[t];
    ++n;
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

  /// These sums without those of `o` (a replicate without some samples).
  void subtract(const NormalEquations& o)
  {
    m00 -= o.m00;
    m01 -= o.m01;
    m11 -= o.m11;
    r0x -= o.r0x;
    r0y -= o.r0y;
    r0z -= o.r0z;
    r1x -= o.r1x;
    r1y -= o.r1y;
    r1z -= o.r1z;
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

/// Squared residual norms |b - G a|^2 of every sample into `r2` (the normal
/// component only in the three-row form).
void
squaredResiduals(const Eigen::Matrix<double, 3, 2>& G,
                 SampleEquation equation,
                 const CurvatureWorkspace& ws,
                 double* r2)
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
    r2[s] = ex * ex + ey * ey + ez * ez;
  }
}

/// \brief The delete-one-point jackknife covariance of `s = (s_uu, s_uv,
/// s_vv)` of the weighted fit held in `ws` (its final weights `ws.w` over the
/// pairs `ws.pj`, `ws.pk` of the region's first `m` points), the weights held
/// fixed: each replicate drops every pair that uses one point (a normal enters
/// all its pairs, so the point is the unit the samples share). False when
/// fewer than three replicates solve or one that should does not.
bool
jackknifeShapeCovariance(const CurvatureWorkspace& ws,
                         std::size_t m,
                         SampleEquation equation,
                         std::vector<NormalEquations>& per_point,
                         Eigen::Matrix3d& cov)
{
  NormalEquations total;
  per_point.assign(m, NormalEquations());
  // Each sample into the sums of both its points (ws.pj, ws.pk).
  for (std::size_t s = 0; s < ws.size(); ++s) {
    const double w = ws.w[s];
    if (!(w > 0.0))
      continue;
    const std::size_t j = ws.pj[s], k = ws.pk[s];
    const double x = ws.ax[s], y = ws.ay[s], bx = ws.bx[s], by = ws.by[s],
                 bz = ws.bz[s];
    total.add(w, x, y, bx, by, bz);
    for (const std::size_t p : {j, k}) {
      per_point[p].add(w, x, y, bx, by, bz);
      ++per_point[p].count;
    }
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
  std::size_t n = 0;
  for (std::size_t p = 0; p < m; ++p) {
    if (per_point[p].count == 0)
      continue; // the point is in no pair the fit kept: no replicate
    NormalEquations replicate = total;
    replicate.subtract(per_point[p]);
    Eigen::Matrix<double, 3, 2> G;
    if (!replicate.solve(equation, G))
      return false; // the fit hangs on one point: its variance is not known
    const Eigen::Vector3d sp(G(0, 0), 0.5 * (G(0, 1) + G(1, 0)), G(1, 1));
    sum += sp;
    outer += sp * sp.transpose();
    ++n;
  }
  if (n < 3)
    return false;
  const double dn = static_cast<double>(n);
  const Eigen::Vector3d mean = sum / dn;
  // (n - 1) / n * sum (s_p - mean)(s_p - mean)^T
  cov = (dn - 1.0) / dn * (outer - dn * mean * mean.transpose());
  return cov.allFinite();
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

namespace {

/// The Geman-McClure weights of the squared residuals `r2` at scale `sigma`
/// (0 beyond `trim` sigma) into `ws.gm`, and times the geometric weights into
/// `ws.w` (robustFit's and firstOrderFit's IRLS).
void
gemanMcClureWeights(
    const double* r2, std::size_t n, double sigma, double trim, CurvatureWorkspace& ws)
{
  const double inv = 1.0 / sigma, trim2 = trim * trim;
  const double* geo = ws.geo.data();
  double* gms = ws.gm.data();
  double* wts = ws.w.data();
  for (std::size_t s = 0; s < n; ++s) {
    const double x2 = r2[s] * inv * inv;
    const double d = 1.0 + x2;
    const double q = 2.0 / (d * d);
    const double gm = x2 > trim2 ? 0.0 : q;
    gms[s] = gm;
    wts[s] = geo[s] * gm;
  }
}

/// The floor of the IRLS scale: `sigma_floor` times the samples' mean |dn|
/// (the normal component only in the three-row form; on clean data the
/// median residual tends to zero).
double
scaleFloor(const RobustCurvatureOptions& opt, const CurvatureWorkspace& ws, bool three)
{
  const std::size_t n = ws.size();
  double mean_dn = 0.0;
  for (std::size_t s = 0; s < n; ++s)
    mean_dn += std::sqrt(ws.bx[s] * ws.bx[s] + ws.by[s] * ws.by[s] +
                         (three ? ws.bz[s] * ws.bz[s] : 0.0));
  mean_dn /= static_cast<double>(std::max<std::size_t>(n, 1));
  return std::max(opt.sigma_floor * mean_dn, std::numeric_limits<double>::min());
}

/// One IRLS sweep: the Geman-McClure weights of the squared residuals `r2`
/// at scale `sigma` (0 beyond `trim` sigma), times the geometric weights,
/// into `ws.gm`, `ws.w`, and the weighted normal equations. `(r2 / sigma) /
/// sigma` rather than `r2 / sigma^2`: sigma may be as small as the smallest
/// normal double (a plane), whose square is 0.
void
weighNormalEquations(const double* r2,
                     std::size_t n,
                     double sigma,
                     double trim,
                     CurvatureWorkspace& ws,
                     NormalEquations& ne)
{
  const double* ax = ws.ax.data();
  const double* ay = ws.ay.data();
  const double* bx = ws.bx.data();
  const double* by = ws.by.data();
  const double* bz = ws.bz.data();
  const double* wts = ws.w.data();
  // The weights first, in a loop of their own (no sums to carry).
  gemanMcClureWeights(r2, n, sigma, trim, ws);
  // Then the sums, two samples at a time in two fixed lanes (so the same for
  // any thread count), the odd last one after.
  using A2 = Eigen::Array2d;
  using M2 = Eigen::Map<const A2>;
  A2 m00 = A2::Zero(), m01 = m00, m11 = m00, r0x = m00, r0y = m00, r0z = m00, r1x = m00,
     r1y = m00, r1z = m00;
  std::size_t count = 0, s = 0;
  for (; s + 1 < n; s += 2) {
    const A2 wt = M2(wts + s), x = M2(ax + s), y = M2(ay + s);
    const A2 wx = wt * x, wy = wt * y;
    m00 += wx * x;
    m01 += wx * y;
    m11 += wy * y;
    r0x += wx * M2(bx + s);
    r0y += wx * M2(by + s);
    r0z += wx * M2(bz + s);
    r1x += wy * M2(bx + s);
    r1y += wy * M2(by + s);
    r1z += wy * M2(bz + s);
    count += static_cast<std::size_t>((wt > 0.0).count());
  }
  ne = NormalEquations();
  ne.m00 = m00.sum();
  ne.m01 = m01.sum();
  ne.m11 = m11.sum();
  ne.r0x = r0x.sum();
  ne.r0y = r0y.sum();
  ne.r0z = r0z.sum();
  ne.r1x = r1x.sum();
  ne.r1y = r1y.sum();
  ne.r1z = r1z.sum();
  if (s < n) {
    ne.add(wts[s], ax[s], ay[s], bx[s], by[s], bz[s]);
    count += wts[s] > 0.0;
  }
  ne.count = count;
}

} // namespace

FitResult
robustFit(const Eigen::Matrix<double, 3, 2>& initial,
          const RobustCurvatureOptions& opt,
          CurvatureWorkspace& ws,
          double fixed_sigma,
          double median_hint)
{
  FitResult fit;
  const std::size_t n = ws.size();
  fit.G = initial;
  ws.r.resize(n);
  ws.w.resize(n);
  ws.gm.resize(n);
  ws.scratch.resize(n);
  const bool three = opt.sample_equation == SampleEquation::ThreeRow;
  const double sigma_floor = scaleFloor(opt, ws, three);
  Eigen::Matrix2d S_old = shapeOperator(fit.G);
  bool have_weights = false;
  double previous_median = median_hint;
  const double* r2 = ws.r.data(); // squared residual norms
  for (int it = 0; it < std::max(opt.max_iterations, 1); ++it) {
    squaredResiduals(fit.G, opt.sample_equation, ws, ws.r.data());
    // The median by selection; from the second iteration on, within a band
    // around the previous one (exact either way, just fewer values to select
    // from).
    if (!(fixed_sigma > 0.0))
      previous_median = medianRootNear(r2, n, previous_median, 0.2, ws.scratch);
    const double sigma = fixed_sigma > 0.0
                             ? std::max(fixed_sigma, sigma_floor)
                             : std::max(1.4826 * previous_median, sigma_floor);
    NormalEquations ne;
    weighNormalEquations(r2, n, sigma, opt.trim, ws, ne);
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

namespace {

/// The weighted normal equations of the first-order model over the samples
/// (weights `ws.w`): `M = sum w phi phi'`, `R = sum w phi b'`; the samples'
/// midpoints in `ws.cu`, `ws.cv`.
void
firstOrderEquations(const CurvatureWorkspace& ws,
                    Eigen::Matrix<double, 6, 6>& M,
                    Eigen::Matrix<double, 6, 3>& R)
{
  // Plain sums of the 21 lower entries and the 18 right-hand sides (Eigen's
  // rank update does not unroll at this size).
  double m[21] = {}, r[18] = {};
  for (std::size_t s = 0; s < ws.size(); ++s) {
    const double wt = ws.w[s];
    if (!(wt > 0.0))
      continue;
    const double x = ws.ax[s], y = ws.ay[s], mu = ws.cu[s], mv = ws.cv[s];
    const double phi[6] = {x, y, mu * x, mu * y, mv * x, mv * y};
    const double b[3] = {ws.bx[s], ws.by[s], ws.bz[s]};
    int e = 0;
    for (int i = 0; i < 6; ++i) {
      const double wp = wt * phi[i];
      for (int j = 0; j <= i; ++j)
        m[e++] += wp * phi[j];
      for (int c = 0; c < 3; ++c)
        r[3 * i + c] += wp * b[c];
    }
  }
  int e = 0;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j <= i; ++j, ++e)
      M(i, j) = M(j, i) = m[e];
    for (int c = 0; c < 3; ++c)
      R(i, c) = r[3 * i + c];
  }
}

/// Squared residual norms |b - C phi|^2 of every sample into `r2`, over the
/// first `rows` rows (3: the IRLS's three-row norm; 2: the tangent part).
void
firstOrderResiduals(const FirstOrderTensor& C,
                    const CurvatureWorkspace& ws,
                    int rows,
                    double* r2)
{
  // Per row: the tensor's two columns at the midpoint, (g0 + mu gu + mv gv).
  double c[3][6];
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 6; ++k)
      c[i][k] = C(i, k);
  for (std::size_t s = 0; s < ws.size(); ++s) {
    const double x = ws.ax[s], y = ws.ay[s], mu = ws.cu[s], mv = ws.cv[s];
    const double b[3] = {ws.bx[s], ws.by[s], ws.bz[s]};
    double sum = 0.0;
    for (int i = 0; i < rows; ++i) {
      const double a = c[i][0] + mu * c[i][2] + mv * c[i][4];
      const double d = c[i][1] + mu * c[i][3] + mv * c[i][5];
      const double e = b[i] - (a * x + d * y);
      sum += e * e;
    }
    r2[s] = sum;
  }
}

/// Solves the first-order normal equations; false when degenerate (a pivot of
/// the Jacobi-scaled system below 1e-10).
bool
solveFirstOrder(const Eigen::Matrix<double, 6, 6>& M,
                const Eigen::Matrix<double, 6, 3>& R,
                FirstOrderTensor& C)
{
  // Jacobi scaling: the midpoint columns are smaller by the region's radius.
  const Eigen::Matrix<double, 6, 1> d = M.diagonal();
  if (!(d.minCoeff() > 0.0) || !d.allFinite())
    return false;
  const Eigen::Matrix<double, 6, 1> inv = d.cwiseSqrt().cwiseInverse();
  const Eigen::Matrix<double, 6, 6> Ms = inv.asDiagonal() * M * inv.asDiagonal();
  // The scaled system's diagonal is 1: a pivot below 1e-10 means the
  // midpoints (or the dp) do not span the plane.
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> l(Ms);
  if (l.info() != Eigen::Success || !(l.vectorD().minCoeff() > 1e-10))
    return false;
  const Eigen::Matrix<double, 6, 3> X = l.solve(inv.asDiagonal() * R);
  C = (inv.asDiagonal() * X).transpose();
  return C.allFinite();
}

} // namespace

bool
firstOrderFit(const RobustCurvatureOptions& opt,
              CurvatureWorkspace& ws,
              FitResult& fit,
              FirstOrderTensor& C,
              Eigen::Matrix<double, 6, 6>* normal_matrix)
{
  const std::size_t n = ws.size();
  if (n < 12)
    return false;
  ws.cu.resize(n);
  ws.cv.resize(n);
  for (auto* a : {&ws.r, &ws.scratch, &ws.w, &ws.gm})
    a->resize(n);
  for (std::size_t s = 0; s < n; ++s) {
    ws.cu[s] = 0.5 * (ws.qx[ws.pj[s]] + ws.qx[ws.pk[s]]);
    ws.cv[s] = 0.5 * (ws.qy[ws.pj[s]] + ws.qy[ws.pk[s]]);
  }
  const double sigma_floor = scaleFloor(opt, ws, true);
  FirstOrderTensor cur = FirstOrderTensor::Zero();
  cur.leftCols<2>() = fit.G;
  // The constant fit's weights, then those of the last solve that succeeded.
  thread_local std::vector<double> w_kept, gm_kept;
  w_kept.assign(ws.w.begin(), ws.w.end());
  gm_kept.assign(ws.gm.begin(), ws.gm.end());
  Eigen::Matrix2d S_old = shapeOperator(fit.G);
  double median = fit.sigma / 1.4826, sigma = fit.sigma;
  int iterations = 0;
  bool solved = false;
  for (int it = 0; it < std::max(opt.max_iterations, 1); ++it) {
    firstOrderResiduals(cur, ws, 3, ws.r.data());
    median = medianRootNear(ws.r.data(), n, median, 0.2, ws.scratch);
    const double sigma_it = std::max(1.4826 * median, sigma_floor);
    gemanMcClureWeights(ws.r.data(), n, sigma_it, opt.trim, ws);
    Eigen::Matrix<double, 6, 6> M;
    Eigen::Matrix<double, 6, 3> R;
    firstOrderEquations(ws, M, R);
    FirstOrderTensor next;
    if (!solveFirstOrder(M, R, next))
      break;
    solved = true;
    cur = next;
    sigma = sigma_it;
    if (normal_matrix)
      *normal_matrix = M;
    iterations = it + 1;
    w_kept.assign(ws.w.begin(), ws.w.end());
    gm_kept.assign(ws.gm.begin(), ws.gm.end());
    const Eigen::Matrix2d S_new = shapeOperator(cur.leftCols<2>());
    const double change = (S_new - S_old).norm() / std::max(S_old.norm(), 1e-300);
    S_old = S_new;
    if (change < opt.tolerance)
      break;
  }
  // The weights that made the kept tensor (the constant fit's when no solve
  // succeeded), whatever a later failed iteration left.
  std::copy(w_kept.begin(), w_kept.end(), ws.w.begin());
  std::copy(gm_kept.begin(), gm_kept.end(), ws.gm.begin());
  if (!solved)
    return false;
  C = cur;
  fit.G = cur.leftCols<2>();
  fit.sigma = sigma;
  fit.iterations += iterations;
  double gm_sum = 0.0;
  for (std::size_t s = 0; s < n; ++s)
    gm_sum += ws.gm[s];
  fit.confidence = gm_sum / (2.0 * static_cast<double>(n));
  return true;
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
                const FirstOrderTensor* C,
                CurvatureWorkspace& ws,
                std::vector<float>& region_weights)
{
  const std::size_t samples = ws.size();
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
    const Eigen::Vector2d a(dp.dot(u), dp.dot(v));
    Eigen::Vector3d pred;
    if (C) {
      // The tensor at the midpoint p_j / 2 (first_order).
      const double mu = -0.5 * a.x(), mv = -0.5 * a.y();
      Eigen::Matrix<double, 6, 1> phi;
      phi << a.x(), a.y(), mu * a.x(), mu * a.y(), mv * a.x(), mv * a.y();
      pred = *C * phi;
    } else
      pred = G * a;
    nsum += W * (region[j].n + pred.x() * u + pred.y() * v + pred.z() * w);
  }
  Eigen::Vector3d corrected = nsum.norm() > 0 ? nsum.normalized() : w;
  if (corrected.dot(w) < 0) // never flip the orientation
    corrected = w;
  return corrected;
}

/// The chi-square quantile of probability p, cached per thread (a handful of
/// (p, dof) pairs recur for every point).
double
cachedQuantile(double p, int dof)
{
  struct Entry
  {
    double p{-1.0};
    int dof{0};
    double q{0.0};
  };
  thread_local Entry cache[8];
  thread_local std::size_t next = 0;
  for (const Entry& e : cache)
    if (e.p == p && e.dof == dof)
      return e.q;
  Entry& e = cache[next++ % 8];
  e = Entry{p, dof, chiSquareQuantile(p, dof)};
  return e.q;
}

} // namespace

int
significanceScales(const RobustCurvatureOptions& opt)
{
  if (!(opt.umbilic_max_factor > opt.region_factor) || !(opt.umbilic_growth > 1.0))
    return 1;
  const double steps = std::log(opt.umbilic_max_factor / opt.region_factor) /
                       std::log(opt.umbilic_growth);
  return 1 + static_cast<int>(std::ceil(std::min(steps, 64.0) - 1e-9));
}

std::uint32_t
shapeFlags(const CurvatureRecord& r, double spacing, const RobustCurvatureOptions& opt)
{
  const double k1 = r.k1, k2 = r.k2;
  if (!std::isfinite(k1) || !std::isfinite(k2))
    return 0u;
  if (opt.umbilic_rule == UmbilicRule::None)
    return 0u;
  const double amax = std::max(std::abs(k1), std::abs(k2));
  if (opt.umbilic_rule == UmbilicRule::Ratio) {
    const double amin = std::min(std::abs(k1), std::abs(k2));
    const bool flat = amax < opt.flat_curvature / spacing;
    const bool round = k1 * k2 > 0.0 && amin > opt.umbilic_ratio * amax;
    return (flat ? FLAG_FLAT | FLAG_UMBILIC : 0u) | (round ? FLAG_UMBILIC : 0u);
  }
  const Eigen::Matrix3d cs = r.shapeCovariance();
  const Eigen::Matrix2d ct = r.anisotropyCovariance();
  if (!cs.allFinite())
    return FLAG_UMBILIC; // the anisotropy is not known: no direction to trust
  // Each scale is tested at the Bonferroni level, so that the confidence
  // holds for the whole test across scales.
  const double scales = significanceScales(opt);
  const double p_umbilic = 1.0 - (1.0 - opt.umbilic_confidence) / scales;
  const double p_flat = 1.0 - (1.0 - opt.flat_confidence) / scales;
  std::uint32_t flags = 0u;
  const Eigen::Vector2d T = r.anisotropy();
  const Eigen::LDLT<Eigen::Matrix2d> lt(ct);
  const double wald_t = lt.info() == Eigen::Success && lt.isPositive()
                            ? T.dot(lt.solve(T))
                            : std::numeric_limits<double>::quiet_NaN();
  if (!(wald_t >= cachedQuantile(p_umbilic, 2)) || k1 - k2 <= opt.umbilic_floor * amax)
    flags |= FLAG_UMBILIC;
  const Eigen::Vector3d s(r.s_uu, r.s_uv, r.s_vv);
  const Eigen::LDLT<Eigen::Matrix3d> ls(cs);
  const double wald_s = ls.info() == Eigen::Success && ls.isPositive()
                            ? s.dot(ls.solve(s))
                            : std::numeric_limits<double>::quiet_NaN();
  if (!(wald_s >= cachedQuantile(p_flat, 3)))
    flags |= FLAG_FLAT | FLAG_UMBILIC;
  return flags;
}

namespace {

/// The frame, shape operator S = shapeOperator(G) and principal curvatures
/// and directions of a record.
void
setShape(const Eigen::Matrix<double, 3, 2>& G,
         const Eigen::Vector3d& w,
         const Eigen::Vector3d& u,
         const Eigen::Vector3d& v,
         CurvatureRecord& record)
{
  const Eigen::Matrix2d S = shapeOperator(G);
  // Closed-form eigen-decomposition of the symmetric 2x2 S.
  const double e = S(0, 0), f = S(0, 1), g = S(1, 1);
  const double mean = 0.5 * (e + g);
  const double rad = std::sqrt(0.25 * (e - g) * (e - g) + f * f);
  const double theta = 0.5 * std::atan2(2.0 * f, e - g);
  const Eigen::Vector3d d1 = (std::cos(theta) * u + std::sin(theta) * v).normalized();
  record.u = u.cast<float>();
  record.v = v.cast<float>();
  record.w = w.cast<float>();
  record.s_uu = static_cast<float>(e);
  record.s_uv = static_cast<float>(f);
  record.s_vv = static_cast<float>(g);
  record.k1 = static_cast<float>(mean + rad);
  record.k2 = static_cast<float>(mean - rad);
  record.d1 = d1.cast<float>();
  record.d2 = w.cross(d1).cast<float>();
}

/// The record's covariance of s: the jackknife's `cov`, calibrated, and
/// floored at float precision (normals carry about 1e-7 relative error, so s
/// is never known better than about 1e-7 / h_i).
void
setCovariance(const Eigen::Matrix3d& cov,
              double h_i,
              const RobustCurvatureOptions& opt,
              CurvatureRecord& record)
{
  const double floor = 1e-6 / h_i;
  const Eigen::Matrix3d c =
      opt.covariance_inflation * cov + floor * floor * Eigen::Matrix3d::Identity();
  record.s_cov = {{static_cast<float>(c(0, 0)),
                   static_cast<float>(c(0, 1)),
                   static_cast<float>(c(0, 2)),
                   static_cast<float>(c(1, 1)),
                   static_cast<float>(c(1, 2)),
                   static_cast<float>(c(2, 2))}};
}

/// The record of a fit: its frame, shape operator (S = shapeOperator(G)) and
/// principal curvatures and directions, corrected normal, spacing, fit
/// statistics, the covariance of S (`cov`, the jackknife's; null when not
/// known) and flags (boundary, umbilic, flat).
void
writeRecord(const FitResult& fit,
            const Eigen::Vector3d& w,
            const Eigen::Vector3d& u,
            const Eigen::Vector3d& v,
            const Eigen::Vector3d& corrected,
            const Eigen::Matrix3d* cov,
            bool boundary,
            double h_i,
            double spacing,
            const RobustCurvatureOptions& opt,
            CurvatureRecord& record)
{
  setShape(fit.G, w, u, v, record);
  record.corrected_normal = corrected.cast<float>();
  record.h = static_cast<float>(h_i);
  record.confidence = static_cast<float>(fit.confidence);
  record.sigma = static_cast<float>(fit.sigma);
  record.iterations = static_cast<std::uint16_t>(fit.iterations);
  if (cov)
    setCovariance(*cov, h_i, opt, record);
  record.flags = (boundary ? FLAG_BOUNDARY : 0u) | shapeFlags(record, spacing, opt);
}

} // namespace

namespace {

/// At most this many rungs on the scale ladder (RobustCurvatureOptions::
/// scale_count is validated against it).
constexpr std::size_t kMaxScales = 16;

/// A rung's samples (and their pairs) held outside the workspace.
struct SampleSet
{
  std::vector<double> ax, ay, bx, by, bz, geo;
  std::vector<std::uint16_t> pj, pk;
  /// Exchanges these with the workspace's samples.
  void swap(CurvatureWorkspace& ws)
  {
    ws.ax.swap(ax);
    ws.ay.swap(ay);
    ws.bx.swap(bx);
    ws.by.swap(by);
    ws.bz.swap(bz);
    ws.geo.swap(geo);
    ws.pj.swap(pj);
    ws.pk.swap(pk);
  }
};

/// One rung of the scale ladder: the fit over the first `m` region points
/// (its `n` hashed samples), its shape operator `s`, the inverse of its
/// weighted normal matrix `Minv` (2x2, final weights), the weighted residual
/// variance per component at unit weight `unit_var`, and where its final
/// weights are kept.
struct Rung
{
  FitResult fit;
  Eigen::Vector3d s{Eigen::Vector3d::Zero()};
  Eigen::Matrix2d Minv{Eigen::Matrix2d::Zero()};
  double unit_var{0.0};
  std::size_t m{0}, n{0}, offset{0};
  double radius{0.0};
  bool tried{false};
  bool ok{false};
};

/// \brief The covariance of s of a rung under pure noise of variance `var`
/// per component at unit weight: the weighted least-squares covariance
/// `var Minv` of each row of G mapped onto s = (G00, (G01 + G10) / 2, G11),
/// times the samples per point (each normal enters about n / m samples, so
/// the samples are that much less independent than they look).
Eigen::Matrix3d
shapeNoiseCovariance(const Eigen::Matrix2d& Minv, double var, double per_point)
{
  const double a = Minv(0, 0), b = Minv(0, 1), c = Minv(1, 1);
  Eigen::Matrix3d V;
  V << a, 0.5 * b, 0.0, 0.5 * b, 0.25 * (a + c), 0.5 * b, 0.0, 0.5 * b, c;
  return var * per_point * V;
}

Eigen::Matrix3d
noiseCovariance(const Rung& r, double var)
{
  return shapeNoiseCovariance(
      r.Minv, var, double(r.n) / double(std::max<std::size_t>(r.m, 1)));
}

/// \brief RobustCurvatureOptions::first_order_threshold: the first-order fit
/// `C` (its final weights in `ws`, its normal matrix at them `M`) is kept when its
/// centre tensor moved from the constant fit `G` by more than the threshold allows, as
/// a Wald statistic against the variance of the difference of the two nested estimates
/// under noise alone. At the first-order fit's weights that is `V_first - V_constant`
/// exactly (the constant model's columns are the first two of the first-order one: the
/// inverse of the whole normal matrix against the inverse of its leading block), plus a
/// share `scale_difference_floor` of `V_first`; the noise is pooled from the
/// first-order residuals (the less biased of the two). False (the constant
/// estimate stays) when there is no variance to test against.
bool
firstOrderSignificant(const Eigen::Matrix<double, 3, 2>& G,
                      const FirstOrderTensor& C,
                      const Eigen::Matrix<double, 6, 6>& M,
                      CurvatureWorkspace& ws,
                      std::size_t m,
                      double h_i,
                      const RobustCurvatureOptions& opt)
{
  const std::size_t n = ws.size();
  firstOrderResiduals(C, ws, 2, ws.scratch.data()); // the tangent rows' misfit
  double e2 = 0.0;
  std::size_t used = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (ws.w[k] > 0.0) {
      e2 += ws.w[k] * ws.scratch[k];
      ++used;
    }
  if (used < 12)
    return false; // too few samples for a variance of 12 unknowns
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> l6(M);
  const Eigen::Matrix2d M2 = M.topLeftCorner<2, 2>();
  const double det = M2.determinant();
  if (l6.info() != Eigen::Success || !l6.isPositive() ||
      !(det > 1e-12 * M2.trace() * M2.trace()))
    return false;
  const Eigen::Matrix2d Minv_first =
      l6.solve(Eigen::Matrix<double, 6, 6>::Identity()).topLeftCorner<2, 2>();
  const double var = e2 / (2.0 * double(used) - 12.0);
  const double per_point = double(n) / double(std::max<std::size_t>(m, 1));
  const Eigen::Matrix3d Vf = shapeNoiseCovariance(Minv_first, var, per_point);
  const Eigen::Matrix3d Vc = shapeNoiseCovariance(M2.inverse(), var, per_point);
  const double floor = 1e-6 / h_i;
  const Eigen::Matrix3d D = (1.0 + opt.scale_difference_floor) * Vf - Vc +
                            floor * floor * Eigen::Matrix3d::Identity();
  const Eigen::LDLT<Eigen::Matrix3d> l(D);
  if (l.info() != Eigen::Success || !l.isPositive())
    return false;
  const Eigen::Vector3d d(C(0, 0) - G(0, 0),
                          0.5 * (C(0, 1) + C(1, 0) - G(0, 1) - G(1, 0)),
                          C(1, 1) - G(1, 1));
  return d.dot(l.solve(d)) > opt.first_order_threshold;
}

/// \brief Lepski's test of a larger rung against a smaller one: the change
/// of s is within the confidence set of the difference of the two nested
/// estimates under noise alone. The larger one reuses the smaller one's
/// samples, so the variance of the difference is about `V_small - V_large`
/// (not their sum); a share `scale_difference_floor` of `V_small` keeps it
/// positive when the two are nearly the same fit. The noise variance `var`
/// is pooled from the smallest rung, whose residuals hold the least bias: a
/// within-rung variance (the jackknife, or each rung's own residuals) grows
/// with the rung's own misfit and would hide the very bias the test is for.
bool
withinConfidence(const Rung& small,
                 const Rung& large,
                 double var,
                 double h_i,
                 const RobustCurvatureOptions& opt)
{
  const Eigen::Vector3d d = large.s - small.s;
  const double floor = 1e-6 / h_i;
  const Eigen::Matrix3d eps = floor * floor * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Vs = noiseCovariance(small, var);
  Eigen::Matrix3d D =
      (1.0 + opt.scale_difference_floor) * Vs - noiseCovariance(large, var) + eps;
  Eigen::LDLT<Eigen::Matrix3d> l(D);
  if (l.info() != Eigen::Success || !l.isPositive()) {
    D = opt.scale_difference_floor * Vs + eps;
    l.compute(D);
    if (l.info() != Eigen::Success || !l.isPositive())
      return false;
  }
  return d.dot(l.solve(d)) <= opt.scale_threshold;
}

/// The samples of the scale ladder over the first `m` region points: the
/// hashed subset of at most `max_pairs` pairs (nested across radii).
void
rungSamples(const std::vector<Neighbour>& region,
            std::size_t m,
            const Eigen::Vector3d& w,
            const Eigen::Vector3d& u,
            const Eigen::Vector3d& v,
            double h_i,
            const RobustCurvatureOptions& opt,
            CurvatureWorkspace& ws)
{
  buildSamples(region,
               m,
               u,
               v,
               w,
               h_i,
               opt.geometric_floor,
               opt.max_pairs,
               ws,
               PairSubset::Hashed);
}

/// \brief Builds one rung's samples and fits it from `start` (with the
/// pooled residual scale `sigma` when positive): its `Minv` and `unit_var`;
/// keeps its final weights in `ws.keep_w`, `ws.keep_gm`.
void
fitRung(Rung& r,
        const std::vector<Neighbour>& region,
        const Eigen::Vector3d& w,
        const Eigen::Vector3d& u,
        const Eigen::Vector3d& v,
        double h_i,
        const Eigen::Matrix<double, 3, 2>& start,
        double sigma,
        double hint,
        const RobustCurvatureOptions& opt,
        CurvatureWorkspace& ws)
{
  r.tried = true;
  rungSamples(region, r.m, w, u, v, h_i, opt, ws);
  r.n = ws.size();
  if (r.n < 3)
    return;
  r.fit = robustFit(start, opt, ws, sigma, hint);
  if (!r.fit.ok)
    return;
  const Eigen::Matrix<double, 3, 2>& G = r.fit.G;
  r.s = Eigen::Vector3d(G(0, 0), 0.5 * (G(0, 1) + G(1, 0)), G(1, 1));
  double m00 = 0.0, m01 = 0.0, m11 = 0.0, e2 = 0.0;
  std::size_t used = 0;
  for (std::size_t k = 0; k < r.n; ++k) {
    const double w = ws.w[k];
    if (!(w > 0.0))
      continue;
    const double x = ws.ax[k], y = ws.ay[k];
    const double ex = ws.bx[k] - (G(0, 0) * x + G(0, 1) * y);
    const double ey = ws.by[k] - (G(1, 0) * x + G(1, 1) * y);
    m00 += w * x * x;
    m01 += w * x * y;
    m11 += w * y * y;
    e2 += w * (ex * ex + ey * ey);
    ++used;
  }
  const double det = m00 * m11 - m01 * m01;
  if (used < 4 || !(det > 1e-12 * (m00 + m11) * (m00 + m11)))
    return;
  r.Minv << m11 / det, -m01 / det, -m01 / det, m00 / det;
  r.unit_var = e2 / (2.0 * double(used) - 4.0);
  r.ok = std::isfinite(r.unit_var);
  r.offset = ws.keep_w.size();
  ws.keep_w.insert(ws.keep_w.end(), ws.w.begin(), ws.w.begin() + r.n);
  ws.keep_gm.insert(ws.keep_gm.end(), ws.gm.begin(), ws.gm.begin() + r.n);
}

/// \brief Per-point scale selection (RobustCurvatureOptions::select_scale;
/// docs/algorithm.md, "Per-point scale"): fits over nested regions from
/// `scale_min_factor` to `scale_max_factor` h_i (one neighbourhood, hashed
/// pair subsets nested across radii, each fit warm-started from the previous
/// one) and keeps
/// the largest whose estimate stays within the confidence sets of all the
/// smaller ones (Lepski's rule; the movement between nested estimates is the
/// bias signal). The rungs below the reference radius (the one nearest
/// `region_factor`) use the reference fit's residual scale: with about ten
/// points their own median residual is too noisy. Larger rungs are fitted
/// only while they are accepted. On success `ws` holds the chosen rung's
/// samples and final weights.
bool
selectScale(const std::vector<Neighbour>& region,
            const Eigen::Vector3d& w,
            const Eigen::Vector3d& u,
            const Eigen::Vector3d& v,
            double h_i,
            const Eigen::Matrix<double, 3, 2>& G0,
            const RobustCurvatureOptions& opt,
            CurvatureWorkspace& ws,
            Rung& chosen)
{
  std::array<double, kMaxScales> factors;
  const std::size_t S = std::min<std::size_t>(std::max(opt.scale_count, 1), kMaxScales);
  {
    const double lo = opt.scale_min_factor, hi = std::max(opt.scale_max_factor, lo);
    for (std::size_t s = 0; s < S; ++s)
      factors[s] = S == 1 ? hi : lo * std::pow(hi / lo, double(s) / double(S - 1));
  }
  std::array<Rung, kMaxScales> rungs;
  ws.keep_w.clear();
  ws.keep_gm.clear();
  // Samples swapped out of `ws` while other rungs are built: the reference
  // rung's (fitted first, tested in its turn) and the last accepted rung's
  // (the chosen one at the end). No rung is built twice.
  thread_local SampleSet kept_tls, reference_tls;
  SampleSet& kept = kept_tls;
  SampleSet& reference = reference_tls;
  std::size_t ref = 0;
  for (std::size_t s = 0; s < S; ++s) {
    Rung& r = rungs[s];
    r.radius = factors[s] * h_i;
    r.m = regionPrefix(region, r.radius);
    if (std::abs(std::log(factors[s] / opt.region_factor)) <
        std::abs(std::log(factors[ref] / opt.region_factor)))
      ref = s;
  }
  fitRung(rungs[ref], region, w, u, v, h_i, G0, 0.0, 0.0, opt, ws);
  if (!rungs[ref].fit.ok)
    return false;
  reference.swap(ws);
  const double pooled = rungs[ref].fit.sigma;
  std::array<std::size_t, kMaxScales> accepted;
  std::size_t n_accepted = 0;
  double var = 0.0; // the noise variance, from the smallest accepted rung
  for (std::size_t s = 0; s < S; ++s) {
    Rung& r = rungs[s];
    if (!r.tried) {
      const Eigen::Matrix<double, 3, 2>& start =
          n_accepted ? rungs[accepted[n_accepted - 1]].fit.G : rungs[ref].fit.G;
      fitRung(r,
              region,
              w,
              u,
              v,
              h_i,
              start,
              s < ref ? pooled : 0.0,
              pooled / 1.4826,
              opt,
              ws);
    }
    if (!r.ok) {
      if (n_accepted == 0)
        continue; // too small a region to fit: start from the next
      break;
    }
    if (n_accepted == 0)
      var = r.unit_var;
    bool ok = true;
    for (std::size_t a = 0; a < n_accepted && ok; ++a)
      ok = rungs[accepted[a]].m == r.m ||
           withinConfidence(rungs[accepted[a]], r, var, h_i, opt);
    if (!ok)
      break;
    accepted[n_accepted++] = s;
    if (s == ref)
      reference.swap(ws); // its samples back, from where they waited
    kept.swap(ws);        // keep this rung's samples; the next build refills ws
  }
  if (n_accepted == 0)
    return false;
  chosen = rungs[accepted[n_accepted - 1]];
  kept.swap(ws); // the chosen (last accepted) rung's samples back into ws
  ws.w.assign(ws.keep_w.begin() + chosen.offset,
              ws.keep_w.begin() + chosen.offset + chosen.n);
  ws.gm.assign(ws.keep_gm.begin() + chosen.offset,
               ws.keep_gm.begin() + chosen.offset + chosen.n);
  return true;
}

/// The first-order fit of RobustCurvatureOptions::first_order after the
/// constant fit `fit` of the `m` region points (samples and final weights in
/// `ws`): true when `fit`, `ws.w`, `ws.gm` and `C` hold it, false when they
/// still hold the constant fit (degenerate, or, with first_order_threshold,
/// not significantly different).
bool
firstOrderTensor(std::size_t m,
                 double h_i,
                 const RobustCurvatureOptions& opt,
                 CurvatureWorkspace& ws,
                 FitResult& fit,
                 FirstOrderTensor& C)
{
  thread_local std::vector<double> w_constant, gm_constant;
  const FitResult constant = fit;
  if (opt.first_order_threshold > 0.0) {
    w_constant.assign(ws.w.begin(), ws.w.end());
    gm_constant.assign(ws.gm.begin(), ws.gm.end());
  }
  Eigen::Matrix<double, 6, 6> M;
  if (!firstOrderFit(opt, ws, fit, C, &M))
    return false;
  if (!(opt.first_order_threshold > 0.0) ||
      firstOrderSignificant(constant.G, C, M, ws, m, h_i, opt))
    return true;
  fit = constant;
  std::copy(w_constant.begin(), w_constant.end(), ws.w.begin());
  std::copy(gm_constant.begin(), gm_constant.end(), ws.gm.begin());
  return false;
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
                   std::vector<float>& region_weights,
                   bool final_pass)
{
  used = 0;
  region_weights.clear();
  const Eigen::Matrix<double, 3, 2> G0 =
      initialTensor(w, u, v, centre_index, candidates, chosen, prior, h_i, opt, ws);
  const double hint = ws.sigma_hint / 1.4826;
  FitResult fit;
  std::size_t m = 0;
  double radius = opt.region_factor * h_i;
  Eigen::Matrix3d cov;
  bool have_cov = false;
  // The covariance decides the flags only (and only the last pass's are read).
  const bool want_cov = final_pass && opt.umbilic_rule != UmbilicRule::None;
  FirstOrderTensor first;
  bool have_first = false;
  Rung rung;
  if (opt.select_scale && ws.fixed_factor > 0.0) {
    // An earlier pass chose this point's scale: the same hashed pairs.
    radius = ws.fixed_factor * h_i;
    m = regionPrefix(region, radius);
    rungSamples(region, m, w, u, v, h_i, opt, ws);
    if (ws.size() < 3)
      return false;
    fit = robustFit(G0, opt, ws, 0.0, hint);
    if (!fit.ok)
      return false;
    thread_local std::vector<NormalEquations> per_point;
    have_cov = want_cov &&
               jackknifeShapeCovariance(ws, m, opt.sample_equation, per_point, cov);
  } else if (opt.select_scale && selectScale(region, w, u, v, h_i, G0, opt, ws, rung)) {
    fit = rung.fit;
    m = rung.m;
    radius = rung.radius;
    thread_local std::vector<NormalEquations> per_point;
    have_cov = want_cov &&
               jackknifeShapeCovariance(ws, m, opt.sample_equation, per_point, cov);
  } else {
    // The paper's operating region: region_factor h_i.
    m = regionPrefix(region, radius);
    buildSamples(region, m, u, v, w, h_i, opt.geometric_floor, opt.max_pairs, ws);
    if (ws.size() < 3)
      return false;
    fit = robustFit(G0, opt, ws);
    if (!fit.ok)
      return false;
    have_first = opt.first_order && firstOrderTensor(m, h_i, opt, ws, fit, first);
    thread_local std::vector<NormalEquations> per_point;
    have_cov = want_cov &&
               jackknifeShapeCovariance(ws, m, opt.sample_equation, per_point, cov);
  }
  used = m;
  const Eigen::Vector3d corrected = correctedNormal(
      region, m, w, u, v, fit.G, have_first ? &first : nullptr, ws, region_weights);
  writeRecord(fit,
              w,
              u,
              v,
              corrected,
              have_cov ? &cov : nullptr,
              boundary,
              h_i,
              spacing,
              opt,
              record);
  record.scale = static_cast<float>(radius);
  return true;
}

namespace {
/// \brief A wider fit agrees with the narrower one it grew from: the change
/// of s is within the narrower fit's error (the wider one's is smaller, and
/// the two share their inner samples), at the chi-square(3) quantile of
/// `flat_confidence`. A bias the larger region brings in (the curvature
/// changing across it) shows as a significant change.
bool
consistent(const CurvatureRecord& narrow,
           const CurvatureRecord& wide,
           const RobustCurvatureOptions& opt)
{
  const Eigen::Vector3d d(
      wide.s_uu - narrow.s_uu, wide.s_uv - narrow.s_uv, wide.s_vv - narrow.s_vv);
  const Eigen::LDLT<Eigen::Matrix3d> l(narrow.shapeCovariance());
  if (l.info() != Eigen::Success || !l.isPositive())
    return false;
  return d.dot(l.solve(d)) < cachedQuantile(opt.flat_confidence, 3);
}
} // namespace

void
widenShapeTest(std::vector<Neighbour>& region,
               const WideRegionSearch& search,
               std::size_t used,
               double h_i,
               double spacing,
               const RobustCurvatureOptions& opt,
               CurvatureWorkspace& ws,
               CurvatureRecord& record)
{
  constexpr std::uint32_t kShape = FLAG_UMBILIC | FLAG_FLAT;
  std::uint32_t keep = record.flags & kShape;
  if (!keep || used == 0 || used > region.size() || !(opt.umbilic_growth > 1.0))
    return;
  const Eigen::Vector3d u = record.u.cast<double>(), v = record.v.cast<double>(),
                        w = record.w.cast<double>();
  Eigen::Matrix<double, 3, 2> G = Eigen::Matrix<double, 3, 2>::Zero();
  G(0, 0) = record.s_uu;
  G(0, 1) = G(1, 0) = record.s_uv;
  G(1, 1) = record.s_vv;
  const double max_radius = opt.umbilic_max_factor * h_i;
  double radius = std::max(opt.region_factor * h_i, region[used - 1].p.norm());
  std::size_t m = used;
  // The radius `region` is complete to (the widest unless it is searched
  // here, scale by scale), and whether it holds the search's most points.
  double covered = search ? 0.0 : max_radius;
  bool full = !search;
  thread_local std::vector<NormalEquations> per_point;
  CurvatureRecord previous = record;
  double last_sigma = std::isfinite(record.sigma) ? double(record.sigma) : 0.0;
  while (keep && radius < max_radius * (1.0 - 1e-12)) {
    const double next_radius = std::min(radius * opt.umbilic_growth, max_radius);
    if (!full && next_radius > covered) {
      // A little beyond the radius, so that every point within it in double
      // is found by the float search; the prefix below cuts it exactly. A
      // search that holds its most points holds the nearest, which every
      // wider search finds again.
      covered = next_radius < max_radius ? std::min(1.01 * next_radius, max_radius)
                                         : max_radius;
      full = search(covered, region);
    }
    const std::size_t next_m = regionPrefix(region, next_radius);
    radius = next_radius;
    if (next_m <= m)
      continue;
    // Pairs in proportion to the radius: the larger fit's error shrinks with
    // the region, and so must the pair subset's.
    const auto pairs = static_cast<std::size_t>(static_cast<double>(opt.max_pairs) *
                                                radius / (opt.region_factor * h_i));
    buildSamples(region, next_m, u, v, w, h_i, opt.geometric_floor, pairs, ws);
    // The narrower fit's residual scale speeds the first median (the same
    // median either way).
    const FitResult next =
        ws.size() >= 3 ? robustFit(G, opt, ws, 0.0, last_sigma / 1.4826) : FitResult();
    Eigen::Matrix3d cov;
    if (!next.ok ||
        !jackknifeShapeCovariance(ws, next_m, opt.sample_equation, per_point, cov))
      break; // the fit or its error is not known at this scale
    CurvatureRecord wider;
    setShape(next.G, w, u, v, wider);
    setCovariance(cov, h_i, opt, wider);
    if (!consistent(previous, wider, opt))
      break; // the larger region brings in a significant change: bias
    previous = wider;
    keep &= shapeFlags(wider, spacing, opt);
    G = next.G;
    last_sigma = next.sigma;
    m = next_m;
  }
  record.flags = (record.flags & ~kShape) | keep;
}

} // namespace detail
} // namespace locus
