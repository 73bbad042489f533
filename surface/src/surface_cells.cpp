/// \file surface_cells.cpp
/// \brief SurfaceCells: restricted Voronoi cells by tangent-polygon clipping,
/// the flow-segment registry and the proximity walk.
#include <locus/surface/surface_cells.h>

#include <locus/common/local_frame.h>
#include <locus/common/morton_order.h>
#include <locus/common/threads.h>

#include <locus/common/fast_kd_tree.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {

namespace detail {
/// What one chunk of sites (consecutive in Morton order) built, flat.
struct ChunkCells
{
  std::vector<std::uint32_t> sites;
  std::vector<std::uint32_t> vertex_counts, edge_counts;
  std::vector<Eigen::Vector2f> vertices;
  std::vector<std::uint32_t> edges;
  std::vector<float> radius;
  std::vector<std::uint8_t> open;
};
} // namespace detail

namespace {

/// Sites per work item of the construction: results are concatenated in
/// chunk order, so they do not depend on the thread count.
constexpr std::size_t kChunk = 2048;

} // namespace

SurfaceCells::SurfaceCells(unsigned int nr_threads)
{
  setNumberOfThreads(nr_threads);
}

void
SurfaceCells::setNumberOfThreads(unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

namespace detail {

void
checkOptions(const SurfaceCellsOptions& o, OptionCheck& check)
{
  check.inRange("neighbours", o.neighbours, 3, 256);
  check.require(
      o.candidates >= o.neighbours, "candidates", o.candidates, ">= neighbours");
  check.require(o.max_candidates >= o.candidates && o.max_candidates <= 4096,
                "max_candidates",
                o.max_candidates,
                ">= candidates and <= 4096");
  check.require(std::isfinite(o.extent) && o.extent >= 1.0,
                "extent",
                o.extent,
                "finite and >= 1");
}

} // namespace detail

bool
SurfaceCells::validate(std::string* message) const
{
  detail::OptionCheck check("SurfaceCells");
  detail::checkOptions(options_, check);
  return check.result(message);
}

Eigen::Vector3f
SurfaceCells::normalOf(const CurvatureRecord& record)
{
  for (const Eigen::Vector3f& n : {record.corrected_normal, record.w}) {
    const float len = n.norm();
    if (n.allFinite() && len > 1e-6f)
      return n / len;
  }
  return Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
}

void
SurfaceCells::buildCell(std::size_t i,
                        const std::vector<std::uint32_t>& sites,
                        ClipScratch& scratch,
                        std::vector<Eigen::Vector2f>& polygon,
                        std::vector<std::int64_t>& edges,
                        float& radius,
                        bool& open) const
{
  const Eigen::Vector3d p = positions_[i].cast<double>();
  const Eigen::Vector3d n = normals_[i].cast<double>();
  Eigen::Vector3d u, v;
  detail::tangentBasis(n, u, v);
  double far = 0.0;
  for (const auto j : sites)
    far = std::max(far, (positions_[j].cast<double>() - p).norm());
  const double half = options_.extent * (far > 0.0 ? far : 2.0 * spacing_);
  // The polygon in the tangent frame (site at the origin), counter-clockwise;
  // label k: the site whose bisector holds the edge from vertex k (-1: the
  // initial square).
  std::vector<Eigen::Vector2d>& poly = scratch.poly;
  std::vector<std::int64_t>& label = scratch.label;
  std::vector<Eigen::Vector2d>& next_poly = scratch.next_poly;
  std::vector<std::int64_t>& next_label = scratch.next_label;
  poly.assign({{-half, -half}, {half, -half}, {half, half}, {-half, half}});
  label.assign(4, -1);
  for (const auto j : sites) {
    const Eigen::Vector3d d = positions_[j].cast<double>() - p;
    const Eigen::Vector2d a(d.dot(u), d.dot(v));
    const double c = 0.5 * d.squaredNorm();
    if (a.squaredNorm() <= 1e-24 * d.squaredNorm())
      continue; // the bisector is parallel to the tangent plane: no cut
    next_poly.clear();
    next_label.clear();
    const std::size_t m = poly.size();
    for (std::size_t k = 0; k < m; ++k) {
      const Eigen::Vector2d& cur = poly[k];
      const Eigen::Vector2d& nxt = poly[(k + 1) % m];
      const double fc = a.dot(cur) - c, fn = a.dot(nxt) - c;
      if (fc <= 0.0) {
        next_poly.push_back(cur);
        next_label.push_back(label[k]);
        if (fn > 0.0) {
          next_poly.push_back(cur + (fc / (fc - fn)) * (nxt - cur));
          next_label.push_back(j);
        }
      } else if (fn <= 0.0) {
        next_poly.push_back(cur + (fc / (fc - fn)) * (nxt - cur));
        next_label.push_back(label[k]);
      }
    }
    poly.swap(next_poly);
    label.swap(next_label);
  }
  polygon.clear();
  edges.clear();
  radius = 0.f;
  open = false;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    polygon.push_back(poly[k].cast<float>());
    radius = std::max(radius, static_cast<float>(poly[k].norm()));
    if (label[k] < 0)
      open = true;
    else
      edges.push_back(label[k]);
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
}

void
SurfaceCells::symmetrize(const std::vector<std::uint32_t>& edge_offsets,
                         const std::vector<std::uint32_t>& edge_sites)
{
  const std::size_t n = positions_.size();
  const auto edges_of = [&](std::size_t i) {
    CurvatureModel::Span<std::uint32_t> e;
    e.first = edge_sites.data() + edge_offsets[i];
    e.count = edge_offsets[i + 1] - edge_offsets[i];
    return e;
  };
  std::vector<std::uint32_t> degree(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (const auto j : edges_of(i)) {
      ++degree[i];
      ++degree[j];
    }
  std::vector<std::uint64_t> start(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    start[i + 1] = start[i] + degree[i];
  std::vector<std::uint32_t> all(start[n]);
  std::vector<std::uint64_t> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    for (const auto j : edges_of(i)) {
      all[fill[i]++] = j;
      all[fill[j]++] = static_cast<std::uint32_t>(i);
    }
  adjacency_offsets_.assign(n + 1, 0);
  adjacency_.clear();
  adjacency_.reserve(all.size() / 2 + n);
  for (std::size_t i = 0; i < n; ++i) {
    auto first = all.begin() + static_cast<std::ptrdiff_t>(start[i]);
    auto last = all.begin() + static_cast<std::ptrdiff_t>(start[i + 1]);
    std::sort(first, last);
    last = std::unique(first, last);
    adjacency_.insert(adjacency_.end(), first, last);
    adjacency_offsets_[i + 1] = static_cast<std::uint32_t>(adjacency_.size());
  }
  adjacency_.shrink_to_fit();
}

void
SurfaceCells::assemble(std::vector<detail::ChunkCells>& results)
{
  const std::size_t n = positions_.size();
  // Where each site's result is: chunk, position, vertex and edge offsets.
  struct Where
  {
    std::uint32_t chunk{0}, row{0};
    std::uint64_t vertex{0}, edge{0};
  };
  std::vector<Where> where(n);
  for (std::size_t c = 0; c < results.size(); ++c) {
    std::uint64_t v = 0, e = 0;
    for (std::size_t r = 0; r < results[c].sites.size(); ++r) {
      where[results[c].sites[r]] =
          Where{static_cast<std::uint32_t>(c), static_cast<std::uint32_t>(r), v, e};
      v += results[c].vertex_counts[r];
      e += results[c].edge_counts[r];
    }
  }
  radius_.assign(n, 0.f);
  polygon_offsets_.assign(n + 1, 0);
  std::vector<std::uint32_t> edge_offsets(n + 1, 0), edge_sites;
  for (std::size_t i = 0; i < n; ++i) {
    if (valid_[i]) {
      const Where& w = where[i];
      const detail::ChunkCells& c = results[w.chunk];
      const auto vb = c.vertices.begin() + static_cast<std::ptrdiff_t>(w.vertex);
      polygon_.insert(polygon_.end(), vb, vb + c.vertex_counts[w.row]);
      const auto eb = c.edges.begin() + static_cast<std::ptrdiff_t>(w.edge);
      edge_sites.insert(edge_sites.end(), eb, eb + c.edge_counts[w.row]);
      radius_[i] = c.radius[w.row];
      if (c.open[w.row])
        valid_[i] = 2;
    }
    polygon_offsets_[i + 1] = static_cast<std::uint32_t>(polygon_.size());
    edge_offsets[i + 1] = static_cast<std::uint32_t>(edge_sites.size());
  }
  results.clear();
  symmetrize(edge_offsets, edge_sites);
}

bool
SurfaceCells::build(const std::vector<Eigen::Vector3f>& positions,
                    const CurvatureModel& model,
                    bool model_matches)
{
  const auto start = std::chrono::steady_clock::now();
  report_ = SurfaceCellsReport();
  positions_.clear();
  normals_.clear();
  valid_.clear();
  radius_.clear();
  polygon_offsets_.clear();
  polygon_.clear();
  adjacency_offsets_.clear();
  adjacency_.clear();
  for (int f = 0; f < 2; ++f) {
    segments_[f].clear();
    heads_[f].clear();
  }
  auto fail = [&](const std::string& why) {
    if (report_.message.empty()) {
      report_.message = why;
      PCL_ERROR("[locus::SurfaceCells::compute] %s\n", why.c_str());
    }
    positions_.clear();
    valid_.clear();
    return false;
  };
  if (!validate(&report_.message))
    return fail(report_.message);
  if (positions.empty())
    return fail("no input cloud, or an empty one");
  if (!model_matches || model.size() != positions.size())
    return fail("the curvature model (" + std::to_string(model.size()) +
                " records) was not computed on the input cloud (" +
                std::to_string(positions.size()) + " points)");
  const std::size_t n = positions.size();
  if (n > std::numeric_limits<std::uint32_t>::max() / 64)
    return fail("too many points");
  positions_ = positions;
  spacing_ = model.spacing() > 0 ? model.spacing() : 1.0;
  normals_.resize(n);
  valid_.assign(n, 0);
  auto tree_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<std::uint32_t> tree_index;
  for (std::size_t i = 0; i < n; ++i) {
    normals_[i] = normalOf(model[i]);
    if (positions_[i].allFinite() && normals_[i].allFinite()) {
      valid_[i] = 1;
      tree_cloud->push_back(
          pcl::PointXYZ(positions_[i].x(), positions_[i].y(), positions_[i].z()));
      tree_index.push_back(static_cast<std::uint32_t>(i));
    }
  }
  if (tree_cloud->size() < 2)
    return fail("fewer than two sites with a finite position and a normal");
  auto tree = std::make_unique<FastKdTree<pcl::PointXYZ>>(true);
  tree->setInputCloud(tree_cloud);

  // Sites in Morton order (cache-friendly searches); each site's result
  // depends on itself alone, so the order changes nothing but speed.
  pcl::Indices all_sites(tree_cloud->size());
  for (std::size_t k = 0; k < all_sites.size(); ++k)
    all_sites[k] = static_cast<int>(k);
  const std::vector<std::size_t> order = detail::mortonOrder(*tree_cloud, all_sites);
  const std::size_t m = order.size();
  const std::size_t chunks = (m + kChunk - 1) / kChunk;
  std::vector<detail::ChunkCells> results(chunks);
  const int k_max =
      std::min<int>(options_.max_candidates + 1, static_cast<int>(tree_cloud->size()));
  const int k = std::min<int>(options_.candidates + 1, k_max);
#pragma omp parallel num_threads(threads_)
  {
    pcl::Indices nn;
    std::vector<float> d2;
    std::vector<std::uint32_t> sites;
    std::vector<Eigen::Vector2f> polygon;
    std::vector<std::int64_t> edges;
    ClipScratch scratch;
#pragma omp for schedule(dynamic, 1)
    for (std::ptrdiff_t c = 0; c < static_cast<std::ptrdiff_t>(chunks); ++c) {
      detail::ChunkCells& out = results[static_cast<std::size_t>(c)];
      const std::size_t first = static_cast<std::size_t>(c) * kChunk;
      const std::size_t last = std::min(m, first + kChunk);
      for (std::size_t o = first; o < last; ++o) {
        const std::uint32_t i = tree_index[order[o]];
        float radius = 0.f;
        bool open = false;
        const pcl::PointXYZ& q = (*tree_cloud)[order[o]];
        // Every compatible site within the searched radius clips the cell;
        // the search grows until no site beyond it can reach the cell (the
        // security radius: twice the circumradius), or up to the cap for
        // cells that stay open.
        for (int want = k;; want = std::min(2 * want, k_max)) {
          tree->nearestKSearch(q, want, nn, d2);
          sites.clear();
          for (std::size_t r = 0; r < nn.size(); ++r) {
            const std::uint32_t j = tree_index[static_cast<std::size_t>(nn[r])];
            if (j != i && d2[r] > 0.f && normals_[i].dot(normals_[j]) > 0.f)
              sites.push_back(j);
          }
          buildCell(i, sites, scratch, polygon, edges, radius, open);
          const bool exhausted = static_cast<int>(nn.size()) < want || want >= k_max;
          const double reach =
              nn.empty() ? 0.0 : std::sqrt(static_cast<double>(d2.back()));
          const bool enough = static_cast<int>(sites.size()) >= options_.neighbours;
          if (exhausted || (enough && 2.0 * radius <= reach) ||
              (enough && open && want >= 4 * options_.candidates))
            break;
        }
        out.sites.push_back(i);
        out.vertex_counts.push_back(static_cast<std::uint32_t>(polygon.size()));
        out.vertices.insert(out.vertices.end(), polygon.begin(), polygon.end());
        out.edge_counts.push_back(static_cast<std::uint32_t>(edges.size()));
        for (const auto e : edges)
          out.edges.push_back(static_cast<std::uint32_t>(e));
        out.radius.push_back(radius);
        out.open.push_back(open ? 1 : 0);
      }
    }
  }
  // The search structures go before the assembly: a lower peak.
  tree.reset();
  tree_cloud.reset();
  std::vector<std::uint32_t>().swap(tree_index);
  assemble(results);
  polygon_.shrink_to_fit();
  heads_[0].assign(n, kNone);
  heads_[1].assign(n, kNone);
  countReport();
  report_.success = true;
  report_.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return true;
}

void
SurfaceCells::countReport()
{
  const std::size_t n = positions_.size();
  report_.points = n;
  std::size_t vertices = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!valid_[i]) {
      ++report_.no_cell;
      continue;
    }
    ++report_.cells;
    report_.boundary_cells += valid_[i] == 2;
    vertices += polygon_offsets_[i + 1] - polygon_offsets_[i];
    report_.max_circumradius =
        std::max(report_.max_circumradius, static_cast<double>(radius_[i]));
  }
  if (report_.cells > 0) {
    report_.mean_vertices = static_cast<double>(vertices) / report_.cells;
    report_.mean_neighbours = static_cast<double>(adjacency_.size()) / report_.cells;
  }
  report_.bytes = positions_.capacity() * sizeof(Eigen::Vector3f) +
                  normals_.capacity() * sizeof(Eigen::Vector3f) + valid_.capacity() +
                  radius_.capacity() * sizeof(float) +
                  polygon_offsets_.capacity() * sizeof(std::uint32_t) +
                  polygon_.capacity() * sizeof(Eigen::Vector2f) +
                  adjacency_offsets_.capacity() * sizeof(std::uint32_t) +
                  adjacency_.capacity() * sizeof(std::uint32_t);
  report_.bytes_per_point = n > 0 ? static_cast<double>(report_.bytes) / n : 0.0;
}

CurvatureModel::Span<std::uint32_t>
SurfaceCells::neighbours(std::size_t i) const
{
  CurvatureModel::Span<std::uint32_t> s;
  s.first = adjacency_.data() + adjacency_offsets_[i];
  s.count = adjacency_offsets_[i + 1] - adjacency_offsets_[i];
  return s;
}

std::vector<Eigen::Vector3f>
SurfaceCells::polygon(std::size_t i) const
{
  std::vector<Eigen::Vector3f> out;
  if (!valid_[i])
    return out;
  Eigen::Vector3d u, v;
  detail::tangentBasis(normals_[i].cast<double>(), u, v);
  const Eigen::Vector3d p = positions_[i].cast<double>();
  for (std::uint32_t k = polygon_offsets_[i]; k < polygon_offsets_[i + 1]; ++k)
    out.push_back((p + polygon_[k].x() * u + polygon_[k].y() * v).cast<float>());
  return out;
}

bool
SurfaceCells::contains(std::size_t i, const Eigen::Vector3f& x) const
{
  if (!valid_[i])
    return false;
  const Eigen::Vector3d p = positions_[i].cast<double>();
  const Eigen::Vector3d rel = x.cast<double>() - p;
  for (const auto j : neighbours(i)) {
    const Eigen::Vector3d d = positions_[j].cast<double>() - p;
    if (rel.dot(d) > 0.5 * d.squaredNorm())
      return false;
  }
  return true;
}

std::uint32_t
SurfaceCells::locate(const Eigen::Vector3f& x, std::uint32_t hint) const
{
  if (hint >= positions_.size() || !valid_[hint])
    return kNone;
  const Eigen::Vector3d q = x.cast<double>();
  std::uint32_t cur = hint;
  double best = (positions_[cur].cast<double>() - q).squaredNorm();
  auto consider = [&](std::uint32_t j, std::uint32_t& next) {
    const double dj = (positions_[j].cast<double>() - q).squaredNorm();
    if (dj < best || (dj == best && j < next)) {
      best = dj;
      next = j;
    }
  };
  for (std::size_t step = 0; step < positions_.size(); ++step) {
    std::uint32_t next = cur;
    for (const auto j : neighbours(cur))
      consider(j, next);
    // Where no neighbour is nearer, the second ring too: the restricted
    // adjacency of a curved or unevenly sampled surface can miss a Delaunay
    // edge, and the walk would stop short (measured: 1.7-3.5 h from the
    // nearest site on a clean 20k torus).
    if (next == cur)
      for (const auto j : neighbours(cur))
        for (const auto k : neighbours(j))
          consider(k, next);
    if (next == cur)
      break;
    cur = next;
  }
  return cur;
}

CellExit
SurfaceCells::exitCell(std::size_t i,
                       const Eigen::Vector3f& a,
                       const Eigen::Vector3f& b) const
{
  CellExit e;
  if (!valid_[i])
    return e;
  const Eigen::Vector3d p = positions_[i].cast<double>();
  const Eigen::Vector3d ra = a.cast<double>() - p, rb = b.cast<double>() - p;
  for (const auto j : neighbours(i)) {
    const Eigen::Vector3d d = positions_[j].cast<double>() - p;
    const double c = 0.5 * d.squaredNorm();
    const double f0 = ra.dot(d) - c, f1 = rb.dot(d) - c;
    if (!(f1 > 0.0) || !(f1 > f0))
      continue; // never outside, or moving inwards
    const double t = f0 >= 0.0 ? 0.0 : -f0 / (f1 - f0);
    if (t < e.t || (t == e.t && e.next >= 0 && j < e.next)) {
      e.t = t;
      e.next = j;
    }
  }
  return e;
}

void
SurfaceCells::splitSegment(const Eigen::Vector3f& a,
                           const Eigen::Vector3f& b,
                           std::uint32_t start,
                           std::vector<CellPiece>& pieces,
                           std::size_t max_pieces) const
{
  pieces.clear();
  if (start >= positions_.size() || !valid_[start])
    return;
  const Eigen::Vector3d da = a.cast<double>(), ab = b.cast<double>() - da;
  std::uint32_t cell = start;
  double t = 0.0;
  for (std::size_t guard = 0; guard < 4 * max_pieces + 16; ++guard) {
    const Eigen::Vector3f from = (da + t * ab).cast<float>();
    const CellExit e = exitCell(cell, from, b);
    const double t1 =
        e.next < 0 || pieces.size() + 1 >= max_pieces ? 1.0 : t + e.t * (1.0 - t);
    if (t1 > t || pieces.empty())
      pieces.push_back(CellPiece{cell, t, t1});
    if (t1 >= 1.0)
      return;
    t = t1;
    cell = static_cast<std::uint32_t>(e.next);
  }
  pieces.back().t1 = 1.0; // degenerate corner hopping: the rest stays here
}

void
SurfaceCells::clearSegments()
{
  for (int f = 0; f < 2; ++f)
    clearSegments(f);
}

void
SurfaceCells::clearSegments(int family)
{
  segments_[family & 1].clear();
  std::fill(heads_[family & 1].begin(), heads_[family & 1].end(), kNone);
}

void
SurfaceCells::offsetLineIds(int family, std::uint32_t offset)
{
  for (FlowSegment& s : segments_[family & 1])
    s.line += offset;
}

std::size_t
SurfaceCells::addSegment(int family,
                         std::uint32_t line,
                         float s0,
                         float s1,
                         const Eigen::Vector3f& a,
                         const Eigen::Vector3f& b,
                         std::uint32_t start)
{
  std::vector<CellPiece> pieces;
  splitSegment(a, b, start, pieces);
  auto& segs = segments_[family & 1];
  auto& heads = heads_[family & 1];
  const Eigen::Vector3f ab = b - a;
  for (const CellPiece& piece : pieces) {
    FlowSegment s;
    s.a = a + static_cast<float>(piece.t0) * ab;
    s.b = a + static_cast<float>(piece.t1) * ab;
    s.s0 = s0 + static_cast<float>(piece.t0) * (s1 - s0);
    s.s1 = s0 + static_cast<float>(piece.t1) * (s1 - s0);
    s.line = line;
    s.cell = piece.cell;
    s.next = heads[piece.cell];
    heads[piece.cell] = static_cast<std::uint32_t>(segs.size());
    segs.push_back(s);
  }
  return pieces.size();
}

void
SurfaceCells::segmentsInCell(int family,
                             std::size_t i,
                             std::vector<std::uint32_t>& out) const
{
  out.clear();
  const auto& segs = segments_[family & 1];
  for (std::uint32_t s = heads_[family & 1][i]; s != kNone; s = segs[s].next)
    out.push_back(s);
}

template <class Visit>
bool
SurfaceCells::walkNear(int family,
                       const Eigen::Vector3f& x,
                       double distance,
                       std::uint32_t hint,
                       Visit&& visit) const
{
  const std::uint32_t first = locate(x, hint);
  if (first == kNone)
    return false;
  const auto& segs = segments_[family & 1];
  const auto& heads = heads_[family & 1];
  const Eigen::Vector3d q = x.cast<double>();
  double r_max = radius_[first];
  // Per-thread scratch: a visit stamp per cell (a fresh generation per call,
  // so nothing is cleared or allocated per call) and the walk's queues.
  thread_local std::vector<std::uint32_t> stamp;
  thread_local std::uint32_t generation = 0;
  thread_local std::vector<std::uint32_t> queue, deferred, still;
  if (stamp.size() < positions_.size())
    stamp.resize(positions_.size(), 0);
  if (++generation == 0) { // wrapped: forget every old stamp
    std::fill(stamp.begin(), stamp.end(), 0);
    generation = 1;
  }
  stamp[first] = generation;
  queue.assign(1, first);
  deferred.clear();
  for (;;) {
    for (std::size_t h = 0; h < queue.size(); ++h) {
      const std::uint32_t c = queue[h];
      for (std::uint32_t s = heads[c]; s != kNone; s = segs[s].next) {
        const double dist = detail::pointSegmentDistance(
            q, segs[s].a.cast<double>(), segs[s].b.cast<double>());
        if (dist <= distance && visit(s, dist))
          return true;
      }
      for (const auto j : neighbours(c)) {
        if (stamp[j] == generation)
          continue;
        stamp[j] = generation;
        if ((positions_[j].cast<double>() - q).norm() <= distance + r_max) {
          r_max = std::max(r_max, static_cast<double>(radius_[j]));
          queue.push_back(j);
        } else
          deferred.push_back(j);
      }
    }
    // A cell passed over before r_max grew may be within reach now.
    queue.clear();
    still.clear();
    for (const auto j : deferred)
      if ((positions_[j].cast<double>() - q).norm() <= distance + r_max) {
        r_max = std::max(r_max, static_cast<double>(radius_[j]));
        queue.push_back(j);
      } else
        still.push_back(j);
    deferred.swap(still);
    if (queue.empty())
      return true;
  }
}

bool
SurfaceCells::findNear(int family,
                       const Eigen::Vector3f& x,
                       double distance,
                       std::uint32_t hint,
                       std::vector<SegmentHit>& out) const
{
  out.clear();
  const bool located =
      walkNear(family, x, distance, hint, [&](std::uint32_t s, double d) {
        out.push_back(SegmentHit{s, d});
        return false; // every piece
      });
  std::sort(out.begin(), out.end(), [](const SegmentHit& a, const SegmentHit& b) {
    return a.segment < b.segment;
  });
  return located;
}

bool
SurfaceCells::anyNear(int family,
                      const Eigen::Vector3f& x,
                      double distance,
                      std::uint32_t hint,
                      std::uint32_t exclude_line) const
{
  bool found = false;
  const auto& segs = segments_[family & 1];
  walkNear(family, x, distance, hint, [&](std::uint32_t s, double) {
    found = segs[s].line != exclude_line;
    return found; // stop at the first
  });
  return found;
}

std::size_t
SurfaceCells::registryBytes() const
{
  return (segments_[0].capacity() + segments_[1].capacity()) * sizeof(FlowSegment) +
         (heads_[0].capacity() + heads_[1].capacity()) * sizeof(std::uint32_t);
}

} // namespace locus
