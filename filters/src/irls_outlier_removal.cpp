/// \file irls_outlier_removal.cpp
/// \brief The vote rounds of IRLSOutlierRemoval (Kalogerakis et al. 2009,
/// section 4.1; ALGORITHM.md stage 2) and the explicit instantiations.
#include <locus/filters/impl/irls_outlier_removal.hpp>

#include <pcl/impl/instantiate.hpp>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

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

/// w_j[p_i] and whether p_i is in p_j's operating region.
inline float
rowWeight(const CurvatureModel& model, std::size_t j, std::uint32_t i, bool& in_region)
{
  const auto idx = model.regionIndices(j);
  const auto w = model.regionWeights(j);
  for (std::size_t k = 0; k < idx.size(); ++k)
    if (idx[k] == i) {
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
/// corrected normal, minus the quadric's height `-t^T S t / 2` (dN = S dp, so a
/// sphere with outward normals bends away from them).
inline float
surfaceHeight(const CurvatureRecord& r, const Eigen::Vector3f& p, const Eigen::Vector3f& q)
{
  const Eigen::Vector3f d = q - p;
  const Eigen::Vector3f& nrm = r.corrected_normal;
  const float z = nrm.dot(d);
  const Eigen::Vector3f t = d - z * nrm;
  const float a = t.dot(r.u), b = t.dot(r.v);
  const float quad = 0.5f * (r.s_uu * a * a + 2.f * r.s_uv * a * b + r.s_vv * b * b);
  return z + quad;
}

/// Median by selection (reorders `values`); 0 for none.
inline float
medianOf(std::vector<float>& values)
{
  if (values.empty())
    return 0.f;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

int
threadCount(unsigned int threads)
{
#ifdef _OPENMP
  return threads == 0 ? omp_get_num_procs() : static_cast<int>(threads);
#else
  (void)threads;
  return 1;
#endif
}

} // namespace

OutlierRoundResult
classifyOutliers(const CurvatureModel& model,
                 const std::vector<Eigen::Vector3f>& positions,
                 const std::vector<std::uint8_t>& active,
                 const OutlierRules& rules,
                 unsigned int threads,
                 std::vector<OutlierReason>& reason)
{
  OutlierRoundResult result;
  const std::size_t n = model.size();
  if (positions.size() != n || active.size() != n || reason.size() != n)
    return result;
  const int nthreads = threadCount(threads);
  const std::ptrdiff_t count = static_cast<std::ptrdiff_t>(n);

  // Per fit: reliable or not, and the height band of its fitted surface.
  std::vector<std::uint8_t> reliable(n, 0);
  std::vector<float> offset(n, 0.f), band(n, std::numeric_limits<float>::infinity());
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<float> heights;
#pragma omp for schedule(dynamic, 256)
    for (std::ptrdiff_t s = 0; s < count; ++s) {
      const auto j = static_cast<std::size_t>(s);
      const CurvatureRecord& r = model[j];
      reliable[j] = active[j] && r.estimated() &&
                    (rules.max_voter_sigma <= 0 || r.sigma <= rules.max_voter_sigma);
      if (!reliable[j] || rules.acceptance == OutlierAcceptance::Weight)
        continue;
      const auto idx = model.regionIndices(j);
      const auto w = model.regionWeights(j);
      const float mean = 1.f / static_cast<float>(idx.size());
      heights.clear();
      for (std::size_t k = 0; k < idx.size(); ++k)
        if (w[k] >= rules.weight_threshold * mean || idx[k] == j)
          heights.push_back(surfaceHeight(r, positions[j], positions[idx[k]]));
      const float mid = medianOf(heights);
      for (float& z : heights)
        z = std::abs(z - mid);
      const float spread = 1.4826f * medianOf(heights);
      offset[j] = mid;
      band[j] = static_cast<float>(rules.position_band) *
                std::max(spread, static_cast<float>(rules.position_floor) * r.h);
    }
  }
  // Does the fit at p_j accept p_i (weight w_ji = w_j[p_i])?
  const bool use_weight = rules.acceptance != OutlierAcceptance::Height;
  const bool use_height = rules.acceptance != OutlierAcceptance::Weight;
  auto accepts = [&](std::size_t j, std::size_t i, float w_ji) {
    if (use_weight) {
      const auto m = model.regionIndices(j).size();
      if (!(w_ji > 0.f) || !(w_ji * static_cast<float>(m) >= rules.weight_threshold))
        return false;
    }
    if (!use_height)
      return true;
    const float z = surfaceHeight(model[j], positions[j], positions[i]) - offset[j];
    return std::abs(z) <= band[j];
  };

  // used[i]: some other active reliable fit accepts p_i (serial scatter over
  // the fits: deterministic).
  std::vector<std::uint8_t> used(n, 0);
  for (std::size_t j = 0; j < n; ++j) {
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

  // 1. Votes about p_i by the reliable points its fit uses.
  result.against.assign(n, std::numeric_limits<float>::quiet_NaN());
#pragma omp parallel for schedule(dynamic, 256) num_threads(nthreads)
  for (std::ptrdiff_t s = 0; s < count; ++s) {
    const auto i = static_cast<std::size_t>(s);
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
      if (rules.scope == OutlierVoteScope::Mutual && !in_region)
        continue;
      const double vote = rules.weighted_votes ? static_cast<double>(w[k]) : 1.0;
      total += vote;
      if (!accepts(j, i, w_ji))
        against += vote;
    }
    if (total > 0.0)
      result.against[i] = static_cast<float>(against / total);
    if (total > 0.0 && against > rules.vote_fraction * total)
      reason[i] = OutlierReason::Voted;
  }

  // 2. Isolated boundary points; 3. unsupported points.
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
      const bool few = rules.isolated_minimum > 0 &&
                       model.minimumNeighbourhood(i).size() <
                           static_cast<std::size_t>(rules.isolated_minimum);
      if (few || !used[i]) {
        reason[i] = OutlierReason::IsolatedBoundary;
        continue;
      }
    }
    if (rules.remove_unsupported && !used[i])
      reason[i] = OutlierReason::Unsupported;
  }

  // Survivors of the votes: the spacing of the length rules.
  std::vector<std::uint32_t> alive;
  alive.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (active[i] && reason[i] == OutlierReason::Kept)
      alive.push_back(static_cast<std::uint32_t>(i));
  std::size_t n_active = 0;
  for (std::size_t i = 0; i < n; ++i)
    n_active += active[i] ? 1 : 0;
  if (alive.empty())
    return result;

  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(alive.size());
  for (std::size_t a = 0; a < alive.size(); ++a)
    (*cloud)[a].getVector3fMap() = positions[alive[a]];
  pcl::KdTreeFLANN<pcl::PointXYZ> tree(false);
  double h = rules.spacing;
  if (!(h > 0.0)) {
    tree.setInputCloud(cloud);
    std::vector<double> nn(alive.size(), 0.0);
    std::vector<std::uint8_t> has(alive.size(), 0);
    const std::ptrdiff_t m = static_cast<std::ptrdiff_t>(alive.size());
#pragma omp parallel num_threads(nthreads)
    {
      pcl::Indices k_idx(8);
      std::vector<float> k_d2(8);
#pragma omp for schedule(static)
      for (std::ptrdiff_t a = 0; a < m; ++a) {
        const int found = tree.nearestKSearch(
            (*cloud)[static_cast<std::size_t>(a)], 8, k_idx, k_d2);
        for (int f = 0; f < found; ++f)
          if (k_d2[static_cast<std::size_t>(f)] > 0.f) {
            nn[static_cast<std::size_t>(a)] =
                std::sqrt(static_cast<double>(k_d2[static_cast<std::size_t>(f)]));
            has[static_cast<std::size_t>(a)] = 1;
            break;
          }
      }
    }
    double sum = 0.0;
    std::size_t c = 0;
    for (std::size_t a = 0; a < alive.size(); ++a)
      if (has[a]) {
        sum += nn[a];
        ++c;
      }
    h = c ? sum / static_cast<double>(c) : 0.0;
  }
  result.spacing = h;
  if (!rules.components)
    return result;

  // 4. Components of the support graph (mutual positive weights) among the
  // survivors of the votes.
  std::vector<std::uint8_t> alive_mask(n, 0);
  for (const auto i : alive)
    alive_mask[i] = 1;
  DisjointSets sets(n);
  for (const auto i : alive) {
    const auto idx = model.regionIndices(i);
    const auto w = model.regionWeights(i);
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const std::uint32_t j = idx[k];
      if (j <= i || !alive_mask[j] || !reliable[i] || !reliable[j] ||
          !accepts(i, j, w[k]))
        continue; // each pair once, from its smaller end; reliable fits only
      bool in_region = false;
      if (accepts(j, i, rowWeight(model, j, i, in_region)))
        sets.unite(i, j);
    }
  }
  std::vector<std::uint32_t> size(n, 0);
  for (const auto i : alive)
    ++size[sets.find(i)];
  const double small_below =
      std::max(static_cast<double>(rules.component_points),
               rules.component_fraction * static_cast<double>(n_active));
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
    }
    else
      small_points.push_back(i);
  }
  if (small_points.empty() || surface->empty())
    return result;
  pcl::KdTreeFLANN<pcl::PointXYZ> surface_tree(false);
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
  for (const auto i : small_points) {
    const std::uint32_t root = sets.find(i);
    if (comp_dist[root] > far) {
      reason[i] = OutlierReason::SmallComponent;
      if (root == i)
        ++result.components_removed;
    }
  }
  return result;
}

} // namespace detail
} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <pcl/filters/impl/filter_indices.hpp>
#include <pcl/impl/pcl_base.hpp>

// PCL precompiles its bases for its own point types only: the LOCUS point type
// gets them here, so that users need no PCL implementation headers.
template class pcl::PCLBase<locus::PointCurvature>;
template class pcl::FilterIndices<locus::PointCurvature>;

// clang-format off
PCL_INSTANTIATE(IRLSOutlierRemoval,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif
