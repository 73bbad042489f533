/// \file irls_outlier_removal.cpp
/// \brief The vote rounds of IRLSOutlierRemoval (Kalogerakis et al. 2009,
/// section 4.1; ALGORITHM.md stage 2) and the explicit instantiations.
#include <locus/common/local_frame.h>
#include <locus/common/morton_order.h>
#include <locus/common/robust_statistics.h>
#include <locus/common/threads.h>
#include <locus/filters/impl/irls_outlier_removal.hpp>

#include <locus/common/fast_kd_tree.h>
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {
namespace detail {

namespace {

/// w_j[p_i] and whether p_i is in p_j's operating region (its first entry).
/// The row is scanned eight entries at a time (one vector compare) until a
/// block holds `i`, then entry by entry: the votes look up every region
/// neighbour's row, and an outlier's rows are long.
inline float
rowWeight(const CurvatureModel& model, std::size_t j, std::uint32_t i, bool& in_region)
{
  const auto idx = model.regionIndices(j);
  const auto w = model.regionWeights(j);
  const std::uint32_t* p = idx.begin();
  const std::size_t n = idx.size();
  std::size_t k = 0;
  for (; k + 8 <= n; k += 8) {
    unsigned hit = 0;
    for (std::size_t t = 0; t < 8; ++t)
      hit |= static_cast<unsigned>(p[k + t] == i);
    if (hit)
      break;
  }
  for (; k < n; ++k)
    if (p[k] == i) {
      in_region = true;
      return w[k];
    }
  in_region = false;
  return 0.f;
}

/// Union-find with path halving; the root of a set is its smallest index.
struct DisjointSets
{
  std::vector<std::uint32_t> parent;
  explicit DisjointSets(std::size_t n) : parent(n)
  {
    std::iota(parent.begin(), parent.end(), 0u);
  }
  std::uint32_t find(std::uint32_t x)
  {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b)
  {
    a = find(a);
    b = find(b);
    if (a == b)
      return;
    if (b < a)
      std::swap(a, b);
    parent[b] = a;
  }
};

/// Height of `q` over the surface fitted at a point `p` (record `r`): along the
/// corrected normal, over the quadric of its shape operator
/// (detail::quadricHeight; dN = S dp, so a sphere with outward normals bends
/// away from them).
inline float
surfaceHeight(const CurvatureRecord& r,
              const Eigen::Vector3f& p,
              const Eigen::Vector3f& q)
{
  return quadricHeight<float>(
      q - p, r.corrected_normal, r.u, r.v, r.s_uu, r.s_uv, r.s_vv);
}

/// Heights of points over a fit's quadric, with their tangent coordinates.
struct HeightWorkspace
{
  std::vector<float> a, b, y, r, scratch;
  void clear()
  {
    a.clear();
    b.clear();
    y.clear();
  }
  void
  add(const CurvatureRecord& rec, const Eigen::Vector3f& p, const Eigen::Vector3f& q)
  {
    const Eigen::Vector3f d = q - p;
    a.push_back(d.dot(rec.u));
    b.push_back(d.dot(rec.v));
    y.push_back(surfaceHeight(rec, p, q));
  }
};

/// \brief The surface near a fit, for the height test: the fit's quadric (its
/// corrected normal and shape operator) plus a robust plane `c + g . (a, b)`
/// through the heights of the points its weights accept, and the half-width of
/// the band around it.
struct HeightModel
{
  float c{0.f}, g1{0.f}, g2{0.f};
  float band{std::numeric_limits<float>::infinity()};
  float residual(const CurvatureRecord& rec,
                 const Eigen::Vector3f& p,
                 const Eigen::Vector3f& q) const
  {
    const Eigen::Vector3f d = q - p;
    return surfaceHeight(rec, p, q) - (c + g1 * d.dot(rec.u) + g2 * d.dot(rec.v));
  }
};

/// \brief Robust plane through the heights (IRLS, Geman-McClure weights, scale
/// 1.4826 median |residual| floored at `floor`, samples beyond 3 scales
/// dropped); the band is `band_factor` final scales.
HeightModel
fitHeights(HeightWorkspace& ws, float floor, float band_factor)
{
  HeightModel hm;
  const std::size_t m = ws.y.size();
  if (m == 0)
    return hm;
  ws.scratch.assign(ws.y.begin(), ws.y.end());
  hm.c = median(ws.scratch);
  ws.r.resize(m);
  // Tangent coordinates in units of their RMS: a scale-free normal system.
  double s2 = 0.0;
  for (std::size_t k = 0; k < m; ++k)
    s2 +=
        static_cast<double>(ws.a[k]) * ws.a[k] + static_cast<double>(ws.b[k]) * ws.b[k];
  const double unit = std::sqrt(s2 / static_cast<double>(m));
  float scale = floor;
  for (int it = 0; it < 6; ++it) {
    for (std::size_t k = 0; k < m; ++k)
      ws.r[k] = ws.y[k] - (hm.c + hm.g1 * ws.a[k] + hm.g2 * ws.b[k]);
    ws.scratch.resize(m);
    for (std::size_t k = 0; k < m; ++k)
      ws.scratch[k] = std::abs(ws.r[k]);
    scale = std::max(1.4826f * median(ws.scratch), floor);
    if (m < 4 || !(unit > 0.0))
      break; // too few for a plane: the median offset only
    // Weighted least squares of (c, g1, g2).
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < m; ++k) {
      const float x = ws.r[k] / scale;
      const float wk = std::abs(x) > 3.f ? 0.f : 1.f / ((1.f + x * x) * (1.f + x * x));
      if (!(wk > 0.f))
        continue;
      const Eigen::Vector3d row(1.0, ws.a[k] / unit, ws.b[k] / unit);
      A.noalias() += static_cast<double>(wk) * row * row.transpose();
      rhs.noalias() += static_cast<double>(wk) * static_cast<double>(ws.y[k]) * row;
    }
    // Well conditioned unless the weighted points are (nearly) collinear.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
    if (es.info() != Eigen::Success ||
        !(es.eigenvalues()(0) > 1e-9 * es.eigenvalues()(2)))
      break;
    const Eigen::Vector3d sol = A.ldlt().solve(rhs);
    if (!sol.allFinite())
      break;
    const float dc = static_cast<float>(sol(0)) - hm.c;
    hm.c = static_cast<float>(sol(0));
    hm.g1 = static_cast<float>(sol(1) / unit);
    hm.g2 = static_cast<float>(sol(2) / unit);
    if (std::abs(dc) < 1e-3f * scale)
      break;
  }
  for (std::size_t k = 0; k < m; ++k)
    ws.scratch[k] = std::abs(ws.y[k] - (hm.c + hm.g1 * ws.a[k] + hm.g2 * ws.b[k]));
  ws.scratch.resize(m);
  scale = std::max(1.4826f * median(ws.scratch), floor);
  hm.band = band_factor * scale;
  return hm;
}

/// Cosine between the normal the fit at `q` used (record `rq`) and the normal
/// the fit at `p` (record `r`) predicts at `q`: `n' + S t` in the tangent frame.
inline float
normalAgreement(const CurvatureRecord& r,
                const Eigen::Vector3f& p,
                const Eigen::Vector3f& q,
                const CurvatureRecord& rq)
{
  const Eigen::Vector3f d = q - p;
  const float a = d.dot(r.u), b = d.dot(r.v);
  const Eigen::Vector3f predicted = r.corrected_normal +
                                    (r.s_uu * a + r.s_uv * b) * r.u +
                                    (r.s_uv * a + r.s_vv * b) * r.v;
  const float len = predicted.norm();
  if (!(len > 0.f) || !rq.w.allFinite())
    return -1.f;
  return predicted.dot(rq.w) / len;
}

int
threadCount(unsigned int threads)
{
  return static_cast<int>(resolveThreads(threads));
}

/// \brief Per fit: reliable or not (`reliable`), and the height model of its
/// fitted surface (`height`; not with OutlierAcceptance::Weight). The fits in
/// `order` (spatial: neighbours' records and rows stay in cache).
void
fitHeightModels(const CurvatureModel& model,
                const std::vector<Eigen::Vector3f>& positions,
                const std::vector<std::uint8_t>& active,
                const IRLSOutlierOptions& rules,
                const std::vector<std::size_t>& order,
                int nthreads,
                std::vector<std::uint8_t>& reliable,
                std::vector<HeightModel>& height)
{
  const std::size_t n = model.size();
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel num_threads(nthreads)
  {
    HeightWorkspace ws;
#pragma omp for schedule(dynamic, 256)
    for (std::ptrdiff_t s = 0; s < count; ++s) {
      const std::size_t j = order[static_cast<std::size_t>(s)];
      const CurvatureRecord& r = model[j];
      reliable[j] = active[j] && r.estimated() &&
                    (rules.max_voter_scale <= 0 || r.sigma <= rules.max_voter_scale);
      if (!reliable[j] || rules.acceptance == OutlierAcceptance::Weight)
        continue;
      const auto idx = model.regionIndices(j);
      const auto w = model.regionWeights(j);
      const float mean = 1.f / static_cast<float>(idx.size());
      ws.clear();
      for (std::size_t k = 0; k < idx.size(); ++k)
        if (idx[k] == j ||
            (active[idx[k]] && w[k] > 0.f && w[k] >= rules.weight_threshold * mean))
          ws.add(r, positions[j], positions[idx[k]]);
      height[j] = fitHeights(ws,
                             static_cast<float>(rules.height_floor) * r.h,
                             static_cast<float>(rules.height_band));
    }
  }
}

/// \brief Does the fit at p_j accept p_i (weight w_ji = w_j[p_i])? By its
/// weight or normal agreement (unless OutlierAcceptance::Height) and by its
/// height band (unless OutlierAcceptance::Weight).
struct Acceptance
{
  Acceptance(const CurvatureModel& m,
             const std::vector<Eigen::Vector3f>& p,
             const std::vector<HeightModel>& h,
             const IRLSOutlierOptions& r) :
      model(m),
      positions(p),
      height(h),
      rules(r),
      use_weight(r.acceptance != OutlierAcceptance::Height),
      cos_tolerance(r.normal_tolerance > 0 ? static_cast<float>(std::cos(
                                                 r.normal_tolerance * M_PI / 180.0))
                                           : 2.f), // never
      use_height(r.acceptance != OutlierAcceptance::Weight)
  {}
  bool operator()(std::size_t j, std::size_t i, float w_ji) const
  {
    if (use_weight) {
      const auto m = model.regionIndices(j).size();
      const bool weighty =
          w_ji > 0.f && w_ji * static_cast<float>(m) >= rules.weight_threshold;
      if (!weighty &&
          !(normalAgreement(model[j], positions[j], positions[i], model[i]) >=
            cos_tolerance))
        return false;
    }
    if (!use_height)
      return true;
    return std::abs(height[j].residual(model[j], positions[j], positions[i])) <=
           height[j].band;
  }

  const CurvatureModel& model;
  const std::vector<Eigen::Vector3f>& positions;
  const std::vector<HeightModel>& height;
  const IRLSOutlierOptions& rules;
  const bool use_weight;
  const float cos_tolerance;
  const bool use_height;
};

/// used[i]: some other active reliable fit accepts p_i (serial scatter over
/// the fits in `order`; an "or" over them, so the same for any order).
std::vector<std::uint8_t>
acceptedPoints(const CurvatureModel& model,
               const std::vector<std::uint8_t>& active,
               const std::vector<std::uint8_t>& reliable,
               const Acceptance& accepts,
               const std::vector<std::size_t>& order)
{
  const std::size_t n = model.size();
  std::vector<std::uint8_t> used(n, 0);
  for (const std::size_t j : order) {
    if (!reliable[j])
      continue;
    const auto idx = model.regionIndices(j);
    const auto w = model.regionWeights(j);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const std::size_t i = idx[k];
      if (i != j && !used[i] && active[i] && accepts(j, i, w[k]))
        used[i] = 1;
    }
  }
  return used;
}

/// \brief 1. Votes about p_i by the reliable points its fit uses: the share
/// against into `against`, OutlierReason::Voted beyond the vote fraction. The
/// points in `order` (spatial: the rows of their neighbours, which the votes
/// look up, stay in cache); each point's result is its own.
void
voteOutliers(const CurvatureModel& model,
             const std::vector<std::uint8_t>& active,
             const std::vector<std::uint8_t>& reliable,
             const IRLSOutlierOptions& rules,
             const Acceptance& accepts,
             const std::vector<std::size_t>& order,
             int nthreads,
             std::vector<float>& against_share,
             std::vector<OutlierReason>& reason)
{
  const std::size_t n = model.size();
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(n);
  against_share.assign(n, std::numeric_limits<float>::quiet_NaN());
#pragma omp parallel for schedule(dynamic, 256) num_threads(nthreads)
  for (std::ptrdiff_t s = 0; s < count; ++s) {
    const std::size_t i = order[static_cast<std::size_t>(s)];
    if (!active[i] || reason[i] != OutlierReason::Kept || !model[i].estimated())
      continue;
    const auto idx = model.regionIndices(i);
    const auto w = model.regionWeights(i);
    const float mean = 1.f / static_cast<float>(idx.size());
    double total = 0.0, against = 0.0;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const std::size_t j = idx[k];
      if (j == i || !reliable[j] || !(w[k] > 0.f) ||
          !(w[k] >= rules.weight_threshold * mean))
        continue;
      bool in_region = false;
      const float w_ji = rowWeight(model, j, static_cast<std::uint32_t>(i), in_region);
      if (rules.vote_scope == OutlierVoteScope::Mutual && !in_region)
        continue;
      const double vote = rules.weighted_votes ? static_cast<double>(w[k]) : 1.0;
      total += vote;
      if (!accepts(j, i, w_ji))
        against += vote;
    }
    if (total > 0.0)
      against_share[i] = static_cast<float>(against / total);
    if (total > 0.0 && against > rules.vote_fraction * total)
      reason[i] = OutlierReason::Voted;
  }
}

/// 2. Isolated boundary points; 3. unsupported points.
void
ruleOutliers(const CurvatureModel& model,
             const std::vector<std::uint8_t>& active,
             const std::vector<std::uint8_t>& used,
             const IRLSOutlierOptions& rules,
             std::vector<OutlierReason>& reason)
{
  const std::size_t n = model.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i] || reason[i] != OutlierReason::Kept)
      continue;
    const CurvatureRecord& r = model[i];
    if (!r.estimated()) {
      if (!used[i])
        reason[i] = OutlierReason::IsolatedBoundary;
      continue;
    }
    if (r.flags & FLAG_BOUNDARY) {
      const bool few =
          rules.isolated_minimum_neighbourhood > 0 &&
          model.minimumNeighbourhood(i).size() <
              static_cast<std::size_t>(rules.isolated_minimum_neighbourhood);
      if (few || !used[i]) {
        reason[i] = OutlierReason::IsolatedBoundary;
        continue;
      }
    }
    if (rules.remove_unsupported && !used[i])
      reason[i] = OutlierReason::Unsupported;
  }
}

/// Nearest-neighbour distance of every active point `act` among the active
/// points (per point of the cloud, infinity for the others).
std::vector<float>
nearestDistances(const std::vector<Eigen::Vector3f>& positions,
                 const std::vector<std::uint32_t>& act,
                 std::size_t n,
                 int nthreads)
{
  std::vector<float> nn(n, std::numeric_limits<float>::infinity());
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(act.size());
  for (std::size_t a = 0; a < act.size(); ++a)
    (*cloud)[a].getVector3fMap() = positions[act[a]];
  FastKdTree<pcl::PointXYZ> tree(false);
  tree.setInputCloud(cloud);
  const std::ptrdiff_t m = static_cast<std::ptrdiff_t>(act.size());
#pragma omp parallel num_threads(nthreads)
  {
    constexpr int k = 8; // exact duplicates are skipped
    pcl::Indices k_idx(k);
    std::vector<float> k_d2(k);
#pragma omp for schedule(static)
    for (std::ptrdiff_t a = 0; a < m; ++a) {
      const auto ua = static_cast<std::size_t>(a);
      const int found = tree.nearestKSearch((*cloud)[ua], k, k_idx, k_d2);
      for (int f = 0; f < found; ++f)
        if (k_d2[static_cast<std::size_t>(f)] > 0.f) {
          nn[act[ua]] = std::sqrt(k_d2[static_cast<std::size_t>(f)]);
          break;
        }
    }
  }
  return nn;
}

/// \brief The components of the support graph among the survivors `alive`
/// (`alive_mask`): reliable fits that accept each other (each pair once, from
/// its smaller end). An unreliable point (its own fit found no surface) then
/// joins the component of the nearest reliable fit that accepts it, so that it
/// never bridges two components (a blob's fit and the surface's may both
/// accept it).
void
supportComponents(const CurvatureModel& model,
                  const std::vector<Eigen::Vector3f>& positions,
                  const std::vector<std::uint8_t>& reliable,
                  const std::vector<std::uint32_t>& alive,
                  const std::vector<std::uint8_t>& alive_mask,
                  const IRLSOutlierOptions& rules,
                  const Acceptance& accepts,
                  DisjointSets& sets)
{
  const std::size_t n = model.size();
  std::vector<std::uint32_t> host(n, std::numeric_limits<std::uint32_t>::max());
  std::vector<float> host_d2(n, std::numeric_limits<float>::infinity());
  for (const auto i : alive) {
    if (!reliable[i])
      continue;
    const auto idx = model.regionIndices(i);
    const auto w = model.regionWeights(i);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const std::uint32_t j = idx[k];
      if (j == i || !alive_mask[j])
        continue;
      if (reliable[j]) {
        if (j > i && accepts(i, j, w[k])) {
          bool in_region = false;
          if (accepts(j, i, rowWeight(model, j, i, in_region)))
            sets.unite(i, j);
        }
      } else if (rules.component_edges == OutlierComponentEdges::Accepted &&
                 accepts(i, j, w[k])) {
        const float d2 = (positions[i] - positions[j]).squaredNorm();
        if (d2 < host_d2[j] || (d2 == host_d2[j] && i < host[j])) {
          host_d2[j] = d2;
          host[j] = i;
        }
      }
    }
  }
  for (const auto j : alive)
    if (host[j] != std::numeric_limits<std::uint32_t>::max())
      sets.unite(j, host[j]);
}

/// \brief 4. Small components of the support graph among the survivors
/// `alive` (of `n_active` active points) farther than component_distance `h`
/// from the large ones: OutlierReason::SmallComponent. Returns how many
/// components it removed.
std::size_t
removeSmallComponents(const CurvatureModel& model,
                      const std::vector<Eigen::Vector3f>& positions,
                      const std::vector<std::uint8_t>& reliable,
                      const std::vector<std::uint32_t>& alive,
                      const std::vector<std::size_t>& order,
                      std::size_t n_active,
                      double h,
                      const IRLSOutlierOptions& rules,
                      const Acceptance& accepts,
                      int nthreads,
                      std::vector<OutlierReason>& reason)
{
  const std::size_t n = model.size();
  std::vector<std::uint8_t> alive_mask(n, 0);
  for (const auto i : alive)
    alive_mask[i] = 1;
  DisjointSets sets(n);
  // The survivors in Morton order for the graph's edges (the same components).
  std::vector<std::uint32_t> spatial;
  spatial.reserve(alive.size());
  for (const std::size_t i : order)
    if (alive_mask[i])
      spatial.push_back(static_cast<std::uint32_t>(i));
  supportComponents(
      model, positions, reliable, spatial, alive_mask, rules, accepts, sets);
  std::vector<std::uint32_t> size(n, 0);
  for (const auto i : alive)
    ++size[sets.find(i)];
  const double small_below =
      std::max(static_cast<double>(rules.min_component_points),
               rules.min_component_fraction * static_cast<double>(n_active));
  std::uint32_t largest = alive.front();
  for (const auto i : alive)
    if (sets.find(i) == i && size[i] > size[largest])
      largest = i;
  auto isLarge = [&](std::uint32_t root) {
    return root == largest || static_cast<double>(size[root]) >= small_below;
  };
  // Points of the large components: the surface the distances refer to.
  auto surface = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<std::uint32_t> small_points;
  for (const auto i : alive) {
    if (isLarge(sets.find(i))) {
      pcl::PointXYZ p;
      p.getVector3fMap() = positions[i];
      surface->push_back(p);
    } else
      small_points.push_back(i);
  }
  if (small_points.empty() || surface->empty())
    return 0;
  FastKdTree<pcl::PointXYZ> surface_tree(false);
  surface_tree.setInputCloud(surface);
  // Distance of each small component to the surface: the minimum over its points.
  std::vector<double> comp_dist(n, std::numeric_limits<double>::infinity());
  std::vector<double> point_dist(small_points.size(), 0.0);
  const std::ptrdiff_t ns = static_cast<std::ptrdiff_t>(small_points.size());
#pragma omp parallel num_threads(nthreads)
  {
    pcl::Indices k_idx(1);
    std::vector<float> k_d2(1);
#pragma omp for schedule(static)
    for (std::ptrdiff_t s = 0; s < ns; ++s) {
      pcl::PointXYZ p;
      p.getVector3fMap() = positions[small_points[static_cast<std::size_t>(s)]];
      const int found = surface_tree.nearestKSearch(p, 1, k_idx, k_d2);
      point_dist[static_cast<std::size_t>(s)] =
          found > 0 ? std::sqrt(static_cast<double>(k_d2[0]))
                    : std::numeric_limits<double>::infinity();
    }
  }
  for (std::size_t s = 0; s < small_points.size(); ++s) {
    const std::uint32_t root = sets.find(small_points[s]);
    comp_dist[root] = std::min(comp_dist[root], point_dist[s]);
  }
  const double far = rules.component_distance * h;
  // Components that reach the faces of the complete region go on beyond it:
  // kept (comp_dist 0).
  if (!rules.complete_region.isEmpty()) {
    Eigen::AlignedBox3d inner = rules.complete_region;
    inner.min().array() += far;
    inner.max().array() -= far;
    for (const auto i : small_points)
      if (inner.isEmpty() || !inner.contains(positions[i].cast<double>()))
        comp_dist[sets.find(i)] = 0.0;
  }
  std::size_t removed = 0;
  for (const auto i : small_points) {
    const std::uint32_t root = sets.find(i);
    if (comp_dist[root] > far) {
      reason[i] = OutlierReason::SmallComponent;
      if (root == i)
        ++removed;
    }
  }
  return removed;
}

} // namespace

OutlierRoundResult
classifyOutliers(const CurvatureModel& model,
                 const std::vector<Eigen::Vector3f>& positions,
                 const std::vector<std::uint8_t>& active,
                 const IRLSOutlierOptions& rules,
                 unsigned int threads,
                 std::vector<OutlierReason>& reason)
{
  OutlierRoundResult result;
  const std::size_t n = model.size();
  if (positions.size() != n || active.size() != n || reason.size() != n)
    return result;
  const int nthreads = threadCount(threads);

  // Per fit: reliable or not, and the height model of its fitted surface.
  std::vector<std::uint8_t> reliable(n, 0);
  std::vector<HeightModel> height(n);
  // Every per-point loop below visits the points in Morton order: each reads
  // its neighbours' records and rows, which a cloud in scan or random order
  // scatters over memory. No result depends on the order.
  const std::vector<std::size_t> order =
      mortonOrderOf(n, [&](std::size_t k) { return positions[k]; });
  fitHeightModels(model, positions, active, rules, order, nthreads, reliable, height);
  const Acceptance accepts(model, positions, height, rules);
  const std::vector<std::uint8_t> used =
      acceptedPoints(model, active, reliable, accepts, order);
  voteOutliers(
      model, active, reliable, rules, accepts, order, nthreads, result.against, reason);
  ruleOutliers(model, active, used, rules, reason);

  // Nearest-neighbour distance of every active point among the active points.
  std::vector<std::uint32_t> act;
  act.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (active[i])
      act.push_back(static_cast<std::uint32_t>(i));
  if (act.empty())
    return result;
  const std::vector<float> nn = nearestDistances(positions, act, n, nthreads);
  // The spacing h: mean nearest-neighbour distance of the survivors of the votes.
  double h = rules.spacing;
  if (!(h > 0.0)) {
    double sum = 0.0;
    std::size_t c = 0;
    for (const auto i : act)
      if (reason[i] == OutlierReason::Kept && std::isfinite(nn[i])) {
        sum += nn[i];
        ++c;
      }
    h = c ? sum / static_cast<double>(c) : 0.0;
  }
  result.spacing = h;
  // Isolated points: no other point within the isolation radius (all six
  // sectors of the minimum neighbourhood empty within it).
  if (rules.isolation_radius > 0 && h > 0)
    for (const auto i : act)
      if (reason[i] == OutlierReason::Kept &&
          static_cast<double>(nn[i]) > rules.isolation_radius * h)
        reason[i] = OutlierReason::IsolatedBoundary;

  // Survivors of the rules so far.
  std::vector<std::uint32_t> alive;
  alive.reserve(act.size());
  std::size_t n_active = act.size();
  for (const auto i : act)
    if (reason[i] == OutlierReason::Kept)
      alive.push_back(i);
  if (alive.empty() || !rules.component_removal)
    return result;

  // 4. Components of the support graph among the survivors of the rules above.
  result.components_removed += removeSmallComponents(model,
                                                     positions,
                                                     reliable,
                                                     alive,
                                                     order,
                                                     n_active,
                                                     h,
                                                     rules,
                                                     accepts,
                                                     nthreads,
                                                     reason);
  return result;
}

void
checkOptions(const IRLSOutlierOptions& o, OptionCheck& check)
{
  check.inRange("vote_fraction", o.vote_fraction, 0.0, 1.0, true);
  check.require(!std::isnan(o.max_voter_scale),
                "max_voter_scale",
                o.max_voter_scale,
                "a number (<= 0: every fit votes)");
  check.nonNegative("weight_threshold", o.weight_threshold);
  check.inRange("normal_tolerance", o.normal_tolerance, 0.0, 90.0, true);
  check.positive("height_band", o.height_band);
  check.nonNegative("height_floor", o.height_floor);
  check.atLeast("isolated_minimum_neighbourhood", o.isolated_minimum_neighbourhood, 0);
  check.nonNegative("isolation_radius", o.isolation_radius);
  check.inRange("min_component_fraction", o.min_component_fraction, 0.0, 1.0);
  check.nonNegative("component_distance", o.component_distance);
  const Eigen::AlignedBox3d& box = o.complete_region;
  check.require(box.isEmpty() || (!box.min().array().isNaN().any() &&
                                  !box.max().array().isNaN().any()),
                "complete_region",
                box.isEmpty() ? 0.0 : box.volume(),
                "empty, or a box without NaN bounds");
  check.nonNegative("spacing", o.spacing);
  check.atLeast("max_iterations", o.max_iterations, 1);
  checkOptions(o.curvature_options, check, "curvature_options.");
}

} // namespace detail
} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <pcl/filters/impl/filter_indices.hpp>

// PCL precompiles its filter bases for its own point types only: the LOCUS
// point type gets FilterIndices here (PCLBase: modules/common/src/pcl_base.cpp).
template class pcl::FilterIndices<locus::PointCurvature>;

// clang-format off
PCL_INSTANTIATE(IRLSOutlierRemoval,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif
