/// \file normal_orientation.cpp
/// \brief The MST orientation core and the explicit instantiations of
/// NormalOrientation and estimateOrientedNormals.
#include <locus/common/point_types.h>
#include <locus/features/normal_orientation.h>

#include <locus/common/fast_kd_tree.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cstddef>
#include <functional>
#include <memory>
#include <queue>
#include <vector>

namespace locus {
namespace detail {

namespace {

/// A candidate tree edge parent -> v in Prim's heap, ordered by (cost, squared
/// length, v, parent) so that every tie is broken the same way on every run.
struct HeapEntry
{
  double cost;
  double length2;
  int v;
  int parent;
};

struct HeapGreater
{
  bool operator()(const HeapEntry& a, const HeapEntry& b) const
  {
    if (a.cost != b.cost)
      return a.cost > b.cost;
    if (a.length2 != b.length2)
      return a.length2 > b.length2;
    if (a.v != b.v)
      return a.v > b.v;
    return a.parent > b.parent;
  }
};

/// Symmetric k-NN graph in compressed rows: neighbours of i are
/// adjacency[offset[i] .. offset[i+1]), sorted by index, without i itself.
struct Graph
{
  std::vector<std::size_t> offset;
  std::vector<int> adjacency;
};

Graph
buildSymmetricKnnGraph(const std::vector<Eigen::Vector3f>& positions,
                       int k,
                       unsigned int threads)
{
  const std::size_t n = positions.size();
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(n);
  for (std::size_t i = 0; i < n; ++i)
    (*cloud)[i] = pcl::PointXYZ(positions[i].x(), positions[i].y(), positions[i].z());
  FastKdTree<pcl::PointXYZ> tree(true);
  tree.setInputCloud(cloud);

  // Directed k nearest neighbours of every point (-1: fewer found).
  const std::size_t ku = static_cast<std::size_t>(k);
  const int query_k = static_cast<int>(std::min<std::size_t>(ku + 1, n));
  std::vector<int> knn(n * ku, -1);
#ifdef _OPENMP
  const int nt = threads > 0 ? static_cast<int>(threads) : omp_get_max_threads();
#pragma omp parallel num_threads(nt)
#endif
  {
    pcl::Indices idx;
    std::vector<float> d2;
#ifdef _OPENMP
#pragma omp for schedule(static)
#endif
    for (std::ptrdiff_t si = 0; si < static_cast<std::ptrdiff_t>(n); ++si) {
      const std::size_t i = static_cast<std::size_t>(si);
      tree.nearestKSearch((*cloud)[i], query_k, idx, d2);
      std::size_t c = 0;
      for (std::size_t j = 0; j < idx.size() && c < ku; ++j)
        if (static_cast<std::size_t>(idx[j]) != i)
          knn[i * ku + c++] = static_cast<int>(idx[j]);
    }
  }
#ifndef _OPENMP
  (void)threads;
#endif

  // Both directions of every directed edge, then sorted and deduplicated rows.
  std::vector<std::size_t> degree(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < ku; ++c) {
      const int j = knn[i * ku + c];
      if (j < 0)
        continue;
      ++degree[i];
      ++degree[static_cast<std::size_t>(j)];
    }
  std::vector<std::size_t> start(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    start[i + 1] = start[i] + degree[i];
  std::vector<int> raw(start[n]);
  std::vector<std::size_t> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < ku; ++c) {
      const int j = knn[i * ku + c];
      if (j < 0)
        continue;
      raw[fill[i]++] = j;
      raw[fill[static_cast<std::size_t>(j)]++] = static_cast<int>(i);
    }

  Graph graph;
  graph.offset.assign(n + 1, 0);
  graph.adjacency.reserve(raw.size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto first = raw.begin() + static_cast<std::ptrdiff_t>(start[i]);
    const auto last = raw.begin() + static_cast<std::ptrdiff_t>(start[i + 1]);
    std::sort(first, last);
    const auto end = std::unique(first, last);
    graph.adjacency.insert(graph.adjacency.end(), first, end);
    graph.offset[i + 1] = graph.adjacency.size();
  }
  return graph;
}

} // namespace

std::size_t
orientByMinimumSpanningTree(const std::vector<Eigen::Vector3f>& positions,
                            const std::vector<Eigen::Vector3f>& normals,
                            const MstOrientationParams& params,
                            std::vector<std::uint8_t>& flip)
{
  const std::size_t n = positions.size();
  flip.assign(n, 0);
  if (n == 0 || normals.size() != n || params.k < 1)
    return 0;

  const Graph graph = buildSymmetricKnnGraph(positions, params.k, params.threads);

  // Unit normals and positions in double, for the costs and the seed rules.
  std::vector<Eigen::Vector3d> unit(n), pos(n);
  for (std::size_t i = 0; i < n; ++i) {
    unit[i] = normals[i].cast<double>().normalized();
    pos[i] = positions[i].cast<double>();
  }
  const Eigen::Vector3d up = params.seed_direction.cast<double>();
  const Eigen::Vector3d eye = params.viewpoint.cast<double>();

  // Connected components (in index order) and their seeds.
  constexpr int unassigned = -1;
  std::vector<int> component(n, unassigned);
  std::vector<int> seeds;
  std::vector<int> stack;
  for (std::size_t root = 0; root < n; ++root) {
    if (component[root] != unassigned)
      continue;
    const int id = static_cast<int>(seeds.size());
    int best = static_cast<int>(root);
    double best_score = params.seed_from_viewpoint ? -(pos[root] - eye).squaredNorm()
                                                   : pos[root].dot(up);
    component[root] = id;
    stack.assign(1, static_cast<int>(root));
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      const std::size_t vu = static_cast<std::size_t>(v);
      const double score =
          params.seed_from_viewpoint ? -(pos[vu] - eye).squaredNorm() : pos[vu].dot(up);
      if (score > best_score || (score == best_score && v < best)) {
        best_score = score;
        best = v;
      }
      for (std::size_t e = graph.offset[vu]; e < graph.offset[vu + 1]; ++e) {
        const int u = graph.adjacency[e];
        if (component[static_cast<std::size_t>(u)] == unassigned) {
          component[static_cast<std::size_t>(u)] = id;
          stack.push_back(u);
        }
      }
    }
    seeds.push_back(best);
  }

  // Prim from each seed; a vertex takes its sign when it joins the tree.
  std::vector<signed char> sign(n, 0);
  std::priority_queue<HeapEntry, std::vector<HeapEntry>, HeapGreater> heap;
  for (const int seed : seeds) {
    const std::size_t su = static_cast<std::size_t>(seed);
    const Eigen::Vector3d reference =
        params.seed_from_viewpoint ? Eigen::Vector3d(eye - pos[su]) : up;
    sign[su] = unit[su].dot(reference) < 0.0 ? -1 : 1;
    heap.push({0.0, 0.0, seed, -1});
    bool first = true;
    while (!heap.empty()) {
      const HeapEntry top = heap.top();
      heap.pop();
      const std::size_t vu = static_cast<std::size_t>(top.v);
      if (!first && sign[vu] != 0)
        continue;
      if (top.parent >= 0) {
        const std::size_t pu = static_cast<std::size_t>(top.parent);
        const double d = unit[vu].dot(unit[pu]);
        sign[vu] = static_cast<signed char>(d < 0.0 ? -sign[pu] : sign[pu]);
      }
      first = false;
      for (std::size_t e = graph.offset[vu]; e < graph.offset[vu + 1]; ++e) {
        const int u = graph.adjacency[e];
        const std::size_t uu = static_cast<std::size_t>(u);
        if (sign[uu] != 0)
          continue;
        const double cost = 1.0 - std::abs(unit[vu].dot(unit[uu]));
        heap.push({cost, (pos[vu] - pos[uu]).squaredNorm(), u, top.v});
      }
    }
  }

  for (std::size_t i = 0; i < n; ++i)
    flip[i] = sign[i] < 0 ? 1 : 0;
  return seeds.size();
}

} // namespace detail
} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <locus/features/impl/normal_orientation.hpp>

#include <pcl/impl/instantiate.hpp>

// clang-format off
PCL_INSTANTIATE(NormalOrientation, (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
LOCUS_INSTANTIATE_ESTIMATE_ORIENTED_NORMALS(pcl::PointXYZ)
LOCUS_INSTANTIATE_ESTIMATE_ORIENTED_NORMALS(pcl::PointNormal)
#endif // PCL_NO_PRECOMPILE
