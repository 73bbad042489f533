// CurvatureQuadMesher: the non-template core (crossings per cell, T-junction
// snaps, merging, the half-edge structure, loops, repairs, triangulation,
// attributes), the PolygonMesh output and the explicit instantiations.
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/impl/curvature_quad_mesher.hpp>

#include <locus/common/local_frame.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

namespace locus {
namespace detail {

CurvatureLineTracerOptions
constantSpacingLines(double spacing, double turn)
{
  CurvatureLineTracerOptions o;
  o.spacing = spacing;
  o.spacing_turn = turn;
  return o;
}

void
checkOptions(const CurvatureQuadMesherOptions& o, OptionCheck& check)
{
  check.inRange("merge_radius", o.merge_radius, 1e-6, 100.0);
  check.inRange("max_crossing_gap", o.max_crossing_gap, 1e-6, 100.0);
  check.inRange("snap_distance", o.snap_distance, 0.0, 100.0);
  check.inRange("normal_angle", o.normal_angle, 0.0, 180.0);
  check.inRange("max_face_degree", o.max_face_degree, 3, 1000);
  check.require(o.max_gap_degree >= o.max_face_degree && o.max_gap_degree <= 100000,
                "max_gap_degree",
                o.max_gap_degree,
                "at least max_face_degree and at most 100000");
  check.inRange("max_gap_perimeter", o.max_gap_perimeter, 0.0, 1e6);
  const std::string previous = check.setPrefix("line_options.");
  checkOptions(o.line_options, check);
  check.setPrefix(previous);
}

namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
constexpr double kDegree = 3.14159265358979323846 / 180.0;

/// One crossing of a line of family 0 with one of family 1 (or a snapped end).
struct Crossing
{
  std::uint32_t line[2]{kNone, kNone}; ///< line index per family
  double param[2]{0.0, 0.0};           ///< segment index + t along each
  Eigen::Vector3d position{Eigen::Vector3d::Zero()};
  Eigen::Vector3d normal{Eigen::Vector3d::Zero()};
  std::uint32_t site{0};
};

/// A loop of `next` half-edges and what it is.
struct Loop
{
  std::uint32_t first{0}; ///< a half-edge of it
  std::uint32_t degree{0};
  std::uint8_t kind{0}; ///< 0 boundary, 1 face, 2 filled gap
};

/// Union-find with path halving.
std::uint32_t
findRoot(std::vector<std::uint32_t>& parent, std::uint32_t i)
{
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

/// The mesher's state between phases (meshLines()).
class Mesher
{
public:
  Mesher(const QuadMeshInput& in,
         const CurvatureQuadMesherOptions& o,
         CurvatureQuadMesherReport& r) :
      in_(in), opt_(o), report_(r), cells_(*in.cells), h_(in.spacing)
  {}

  void indexLines();
  void findCrossings();
  void snapEnds();
  void mergeCrossings();
  void buildEdges();
  void pruneDangling();
  void buildHalfEdges();
  void classifyLoops();
  void emitFaces(QuadMeshOutput& out);
  void repairEdges(QuadMeshOutput& out);
  void countMesh(const QuadMeshOutput& out);
  void triangulate(QuadMeshOutput& out) const;
  void attributes(QuadMeshOutput& out) const;
  void finalCheck(const QuadMeshOutput& out);
  void exportHalfEdges(QuadMeshHalfEdges& he) const;

private:
  const CurvatureLine& line(std::uint32_t l) const { return *lines_[l]; }
  Eigen::Vector3d point(std::uint32_t l, std::size_t seg, double t) const;
  Eigen::Vector3d normalAt(std::uint32_t l, std::size_t seg, double t) const;
  std::uint32_t segmentOf(std::uint32_t l, const FlowSegment& piece) const;
  std::uint32_t lineOf(std::uint32_t id) const;
  void testPair(std::uint32_t la,
                std::uint32_t sa,
                std::uint32_t lb,
                std::uint32_t sb,
                std::uint32_t cell);
  bool snapEnd(std::uint32_t l, bool front, Crossing& out) const;
  bool nearScanBoundary(const std::vector<std::uint32_t>& loop_edges) const;
  void classifyLoop(Loop& loop, std::vector<std::uint32_t>& hs);

  const QuadMeshInput& in_;
  const CurvatureQuadMesherOptions& opt_;
  CurvatureQuadMesherReport& report_;
  const SurfaceCells& cells_;
  double h_;

  std::vector<const CurvatureLine*> lines_;   ///< with >= 2 samples
  std::vector<std::size_t> segments_;         ///< per line
  std::vector<std::vector<float>> arcs_;      ///< per line
  std::vector<std::uint64_t> segment_offset_; ///< per line, global id
  std::unordered_map<std::uint32_t, std::uint32_t> line_by_id_;
  std::vector<Crossing> crossings_;
  std::vector<std::vector<std::uint32_t>> by_line_; ///< crossings per line
  std::vector<std::uint32_t> vertex_of_;            ///< per crossing
  std::vector<Eigen::Vector3d> positions_, normals_;
  std::vector<std::uint32_t> sites_;
  std::vector<std::array<std::uint32_t, 2>> edges_;
  // Half-edges: 2e and 2e + 1 are the two directions of edge e.
  std::vector<std::uint32_t> origin_, next_, loop_of_, rotation_offset_, rotation_;
  std::vector<Loop> loops_;
  std::vector<Eigen::Vector3d> rim_sites_; ///< data points with an open cell
  std::vector<std::uint32_t> sites_out_;   ///< per output vertex, its cell
};

Eigen::Vector3d
Mesher::point(std::uint32_t l, std::size_t seg, double t) const
{
  const auto& s = line(l).samples;
  const Eigen::Vector3d a = s[seg].position.cast<double>();
  const Eigen::Vector3d b = s[(seg + 1) % s.size()].position.cast<double>();
  return a + t * (b - a);
}

Eigen::Vector3d
Mesher::normalAt(std::uint32_t l, std::size_t seg, double t) const
{
  const auto& s = line(l).samples;
  const Eigen::Vector3d a = s[seg].normal.cast<double>();
  const Eigen::Vector3d b = s[(seg + 1) % s.size()].normal.cast<double>();
  return (1.0 - t) * a + t * b;
}

std::uint32_t
Mesher::lineOf(std::uint32_t id) const
{
  const auto it = line_by_id_.find(id);
  return it == line_by_id_.end() ? kNone : it->second;
}

void
Mesher::indexLines()
{
  std::uint64_t offset = 0;
  for (const CurvatureLine& l : *in_.lines) {
    if (l.samples.size() < 2 || (l.family != 0 && l.family != 1))
      continue;
    bool finite = true;
    for (const LineSample& s : l.samples)
      finite = finite && s.position.allFinite() && s.site < cells_.size();
    if (!finite || line_by_id_.count(l.id))
      continue;
    const auto index = static_cast<std::uint32_t>(lines_.size());
    line_by_id_[l.id] = index;
    lines_.push_back(&l);
    const std::size_t n = l.samples.size();
    segments_.push_back(n - 1 + (l.closed && n > 2 ? 1 : 0));
    std::vector<float> arcs(n);
    for (std::size_t i = 0; i < n; ++i)
      arcs[i] = l.samples[i].arc;
    arcs_.push_back(std::move(arcs));
    segment_offset_.push_back(offset);
    offset += segments_.back();
  }
  by_line_.resize(lines_.size());
  report_.lines = lines_.size();
}

/// The segment of line `l` a registered piece belongs to: the one whose sample
/// arcs bracket the piece's middle (the arcs grow along the line's samples);
/// the closing segment of a closed line runs from the last arc back to 0.
std::uint32_t
Mesher::segmentOf(std::uint32_t l, const FlowSegment& piece) const
{
  const CurvatureLine& L = line(l);
  const std::size_t n = L.samples.size();
  if (L.closed && n > 2 && piece.s1 < piece.s0)
    return static_cast<std::uint32_t>(n - 1);
  const float middle = 0.5f * (piece.s0 + piece.s1);
  const auto& arcs = arcs_[l];
  const auto it = std::upper_bound(arcs.begin(), arcs.end(), middle);
  std::ptrdiff_t k = (it - arcs.begin()) - 1;
  k = std::clamp<std::ptrdiff_t>(k, 0, static_cast<std::ptrdiff_t>(n) - 2);
  return static_cast<std::uint32_t>(k);
}

/// Segment `sa` of line `la` (family 0) against segment `sb` of `lb` (family
/// 1), in the tangent plane of the site of `cell`.
void
Mesher::testPair(std::uint32_t la,
                 std::uint32_t sa,
                 std::uint32_t lb,
                 std::uint32_t sb,
                 std::uint32_t cell)
{
  const Eigen::Vector3d n = cells_.normal(cell).cast<double>();
  const Eigen::Vector3d o = cells_.site(cell).cast<double>();
  Eigen::Vector3d u, v;
  tangentBasis(n, u, v);
  auto plane = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector2d((p - o).dot(u), (p - o).dot(v));
  };
  const Eigen::Vector2d a0 = plane(point(la, sa, 0.0)), a1 = plane(point(la, sa, 1.0));
  const Eigen::Vector2d b0 = plane(point(lb, sb, 0.0)), b1 = plane(point(lb, sb, 1.0));
  const Eigen::Vector2d d = a1 - a0, e = b1 - b0, w = b0 - a0;
  const double den = d.x() * e.y() - d.y() * e.x();
  if (!(std::abs(den) > 1e-9 * d.norm() * e.norm()))
    return; // parallel in the plane (or degenerate)
  const double t = (w.x() * e.y() - w.y() * e.x()) / den;
  const double s = (w.x() * d.y() - w.y() * d.x()) / den;
  // A crossing at a shared sample (a line seeded on another one) is seen by
  // two segment pairs, each in the plane of another cell: a margin on both
  // (the two finds are merged) so that neither misses it.
  constexpr double tol = 0.02;
  if (t < -tol || t > 1.0 + tol || s < -tol || s > 1.0 + tol)
    return;
  const double tc = std::clamp(t, 0.0, 1.0), sc = std::clamp(s, 0.0, 1.0);
  const Eigen::Vector3d p = point(la, sa, tc), q = point(lb, sb, sc);
  if ((p - q).norm() > opt_.max_crossing_gap * h_)
    return;
  const Eigen::Vector3d na = normalAt(la, sa, tc).normalized();
  const Eigen::Vector3d nb = normalAt(lb, sb, sc).normalized();
  if (!(na.dot(nb) >= std::cos(opt_.normal_angle * kDegree)))
    return; // across a crease
  Crossing c;
  c.line[0] = la;
  c.line[1] = lb;
  c.param[0] = sa + tc;
  c.param[1] = sb + sc;
  c.position = 0.5 * (p + q);
  c.normal = na + nb;
  c.normal = c.normal.norm() > 1e-6 ? c.normal.normalized() : n;
  c.site = cell;
  if (!c.position.allFinite() || !c.normal.allFinite())
    return;
  by_line_[la].push_back(static_cast<std::uint32_t>(crossings_.size()));
  by_line_[lb].push_back(static_cast<std::uint32_t>(crossings_.size()));
  crossings_.push_back(c);
}

/// Per cell: its family-0 pieces against the family-1 pieces of the cell and
/// its adjacent cells; each pair of line segments tested once.
void
Mesher::findCrossings()
{
  std::unordered_set<std::uint64_t> tested;
  std::vector<std::uint32_t> p0, p1, more;
  for (std::size_t c = 0; c < cells_.size(); ++c) {
    if (!cells_.valid(c))
      continue;
    cells_.segmentsInCell(0, c, p0);
    if (p0.empty())
      continue;
    cells_.segmentsInCell(1, c, p1);
    for (const std::uint32_t j : cells_.neighbours(c)) {
      cells_.segmentsInCell(1, j, more);
      p1.insert(p1.end(), more.begin(), more.end());
    }
    for (const std::uint32_t a : p0) {
      const FlowSegment& pa = cells_.segment(0, a);
      const std::uint32_t la = lineOf(pa.line);
      if (la == kNone || line(la).family != 0)
        continue;
      const std::uint32_t sa = segmentOf(la, pa);
      const std::uint64_t ga = segment_offset_[la] + sa;
      for (const std::uint32_t b : p1) {
        const FlowSegment& pb = cells_.segment(1, b);
        const std::uint32_t lb = lineOf(pb.line);
        if (lb == kNone || line(lb).family != 1)
          continue;
        const std::uint32_t sb = segmentOf(lb, pb);
        const std::uint64_t gb = segment_offset_[lb] + sb;
        if (tested.insert((ga << 32) | gb).second)
          testPair(la, sa, lb, sb, static_cast<std::uint32_t>(c));
      }
    }
  }
  report_.crossings = crossings_.size();
}

/// The end (`front` or back) of open line `l` onto the nearest line of the
/// other family within the snap distance that it does not cross near there.
bool
Mesher::snapEnd(std::uint32_t l, bool front, Crossing& out) const
{
  const CurvatureLine& L = line(l);
  const LineSample& end = front ? L.samples.front() : L.samples.back();
  const int other = 1 - L.family;
  const double reach = opt_.snap_distance * h_;
  const Eigen::Vector3d p = end.position.cast<double>();
  const Eigen::Vector3d n = end.normal.cast<double>();
  std::vector<SegmentHit> hits;
  cells_.findNear(other, end.position, reach, end.site, hits);
  double best = std::numeric_limits<double>::infinity();
  for (const SegmentHit& hit : hits) {
    const FlowSegment& piece = cells_.segment(other, hit.segment);
    const std::uint32_t m = lineOf(piece.line);
    if (m == kNone || line(m).family != other)
      continue;
    const std::uint32_t seg = segmentOf(m, piece);
    const Eigen::Vector3d b0 = point(m, seg, 0.0), b1 = point(m, seg, 1.0);
    const double len2 = (b1 - b0).squaredNorm();
    const double t =
        len2 > 0.0 ? std::clamp((p - b0).dot(b1 - b0) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d q = b0 + t * (b1 - b0);
    const double dist = (q - p).norm();
    const Eigen::Vector3d nm = normalAt(m, seg, t).normalized();
    if (!(dist <= reach) || dist >= best ||
        !(nm.dot(n) >= std::cos(opt_.normal_angle * kDegree)))
      continue;
    bool crosses = false; // already a vertex of l and m near the end
    for (const std::uint32_t c : by_line_[l]) {
      const Crossing& x = crossings_[c];
      if (x.line[other] == m && (x.position - p).norm() < 2.0 * reach)
        crosses = true;
    }
    if (crosses)
      continue;
    best = dist;
    out.line[L.family] = l;
    out.param[L.family] = front ? 0.0 : static_cast<double>(L.samples.size() - 1);
    out.line[other] = m;
    out.param[other] = seg + t;
    out.position = q;
    out.normal = (n.normalized() + nm);
    out.normal = out.normal.norm() > 1e-6 ? out.normal.normalized() : nm;
    out.site = end.site;
  }
  return std::isfinite(best);
}

void
Mesher::snapEnds()
{
  if (opt_.snap_distance <= 0.0)
    return;
  std::vector<Crossing> snaps;
  for (std::uint32_t l = 0; l < lines_.size(); ++l) {
    if (line(l).closed)
      continue;
    for (const bool front : {true, false}) {
      Crossing c;
      if (snapEnd(l, front, c) && c.position.allFinite())
        snaps.push_back(c);
    }
  }
  for (const Crossing& c : snaps) {
    by_line_[c.line[0]].push_back(static_cast<std::uint32_t>(crossings_.size()));
    by_line_[c.line[1]].push_back(static_cast<std::uint32_t>(crossings_.size()));
    crossings_.push_back(c);
  }
  report_.snapped_ends = snaps.size();
}

/// Crossings within the merge radius are one vertex (union-find over a grid of
/// that size); the vertex takes the mean position and normal.
void
Mesher::mergeCrossings()
{
  const double r = opt_.merge_radius * h_;
  const std::size_t m = crossings_.size();
  std::vector<std::uint32_t> parent(m);
  std::iota(parent.begin(), parent.end(), 0u);
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> grid;
  auto cellOf = [&](const Eigen::Vector3d& p, int dx, int dy, int dz) {
    const auto q = [&](double x, int d) {
      const double c = std::clamp(std::floor(x / r) + d, -1048000.0, 1048000.0);
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(c) + (1 << 20)) &
             0x1fffff;
    };
    return (q(p.x(), dx) << 42) | (q(p.y(), dy) << 21) | q(p.z(), dz);
  };
  for (std::uint32_t i = 0; i < m; ++i) {
    const Eigen::Vector3d& p = crossings_[i].position;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(cellOf(p, dx, dy, dz));
          if (it == grid.end())
            continue;
          for (const std::uint32_t j : it->second)
            if ((crossings_[j].position - p).norm() <= r)
              parent[findRoot(parent, i)] = findRoot(parent, j);
        }
    grid[cellOf(p, 0, 0, 0)].push_back(i);
  }
  std::vector<std::uint32_t> vertex_of_root(m, kNone);
  std::vector<std::size_t> count;
  vertex_of_.assign(m, kNone);
  for (std::uint32_t i = 0; i < m; ++i) {
    const std::uint32_t root = findRoot(parent, i);
    if (vertex_of_root[root] == kNone) {
      vertex_of_root[root] = static_cast<std::uint32_t>(positions_.size());
      positions_.push_back(Eigen::Vector3d::Zero());
      normals_.push_back(Eigen::Vector3d::Zero());
      sites_.push_back(crossings_[i].site);
      count.push_back(0);
    }
    const std::uint32_t v = vertex_of_root[root];
    vertex_of_[i] = v;
    positions_[v] += crossings_[i].position;
    normals_[v] += crossings_[i].normal;
    ++count[v];
  }
  for (std::size_t v = 0; v < positions_.size(); ++v) {
    positions_[v] /= static_cast<double>(count[v]);
    const double len = normals_[v].norm();
    normals_[v] = len > 1e-9 ? Eigen::Vector3d(normals_[v] / len)
                             : cells_.normal(sites_[v]).cast<double>();
  }
  report_.merged_crossings = m - positions_.size();
}

/// Consecutive vertices along each line (a closed line closes its loop); the
/// pieces past a line's first and last vertex are trimmed; an edge given by
/// two lines is kept once.
void
Mesher::buildEdges()
{
  std::unordered_set<std::uint64_t> seen;
  auto add = [&](std::uint32_t a, std::uint32_t b) {
    if (a == b)
      return;
    const std::uint64_t key =
        (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
    if (seen.insert(key).second)
      edges_.push_back({a, b});
  };
  std::vector<std::pair<double, std::uint32_t>> along;
  for (std::uint32_t l = 0; l < lines_.size(); ++l) {
    const int f = line(l).family;
    along.clear();
    for (const std::uint32_t c : by_line_[l])
      along.emplace_back(crossings_[c].param[f], vertex_of_[c]);
    std::sort(along.begin(), along.end());
    std::vector<std::uint32_t> seq;
    for (const auto& a : along)
      if (seq.empty() || seq.back() != a.second)
        seq.push_back(a.second);
    if (line(l).closed && seq.size() > 1 && seq.front() == seq.back())
      seq.pop_back();
    for (std::size_t i = 1; i < seq.size(); ++i)
      add(seq[i - 1], seq[i]);
    if (line(l).closed && seq.size() >= 3)
      add(seq.back(), seq.front());
    if (!line(l).closed && !along.empty()) {
      const double last = static_cast<double>(line(l).samples.size() - 1);
      report_.trimmed_ends += (along.front().first > 1e-9 ? 1 : 0) +
                              (along.back().first < last - 1e-9 ? 1 : 0);
    }
  }
}

/// Removes dangling edges (a vertex of valence 1), repeatedly.
void
Mesher::pruneDangling()
{
  const std::size_t nv = positions_.size();
  std::vector<std::vector<std::uint32_t>> at(nv);
  for (std::uint32_t e = 0; e < edges_.size(); ++e) {
    at[edges_[e][0]].push_back(e);
    at[edges_[e][1]].push_back(e);
  }
  std::vector<std::uint32_t> valence(nv), stack;
  std::vector<char> dead(edges_.size(), 0);
  for (std::uint32_t v = 0; v < nv; ++v) {
    valence[v] = static_cast<std::uint32_t>(at[v].size());
    if (valence[v] == 1)
      stack.push_back(v);
  }
  while (!stack.empty()) {
    const std::uint32_t v = stack.back();
    stack.pop_back();
    if (valence[v] != 1)
      continue;
    for (const std::uint32_t e : at[v]) {
      if (dead[e])
        continue;
      dead[e] = 1;
      ++report_.pruned_edges;
      const std::uint32_t w = edges_[e][0] == v ? edges_[e][1] : edges_[e][0];
      --valence[v];
      if (--valence[w] == 1)
        stack.push_back(w);
    }
  }
  std::vector<std::array<std::uint32_t, 2>> kept;
  for (std::uint32_t e = 0; e < edges_.size(); ++e)
    if (!dead[e])
      kept.push_back(edges_[e]);
  edges_ = std::move(kept);
}

/// Half-edges, the counter-clockwise order of each vertex's outgoing ones in
/// its tangent plane, `next`, and the loops.
void
Mesher::buildHalfEdges()
{
  const std::size_t nh = 2 * edges_.size(), nv = positions_.size();
  origin_.resize(nh);
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    origin_[2 * e] = edges_[e][0];
    origin_[2 * e + 1] = edges_[e][1];
  }
  rotation_offset_.assign(nv + 1, 0);
  for (const std::uint32_t v : origin_)
    ++rotation_offset_[v + 1];
  for (std::size_t v = 0; v < nv; ++v)
    rotation_offset_[v + 1] += rotation_offset_[v];
  rotation_.resize(nh);
  std::vector<std::uint32_t> fill(rotation_offset_.begin(), rotation_offset_.end() - 1);
  for (std::uint32_t hh = 0; hh < nh; ++hh)
    rotation_[fill[origin_[hh]]++] = hh;
  std::vector<std::uint32_t> position_in_rotation(nh);
  std::vector<double> angle(nh);
  for (std::size_t v = 0; v < nv; ++v) {
    Eigen::Vector3d u, w;
    tangentBasis(normals_[v], u, w);
    for (std::uint32_t k = rotation_offset_[v]; k < rotation_offset_[v + 1]; ++k) {
      const std::uint32_t hh = rotation_[k];
      const Eigen::Vector3d d = positions_[origin_[hh ^ 1u]] - positions_[v];
      angle[hh] = std::atan2(d.dot(w), d.dot(u));
    }
    std::sort(rotation_.begin() + rotation_offset_[v],
              rotation_.begin() + rotation_offset_[v + 1],
              [&](std::uint32_t a, std::uint32_t b) {
                return angle[a] < angle[b] || (angle[a] == angle[b] && a < b);
              });
    for (std::uint32_t k = rotation_offset_[v]; k < rotation_offset_[v + 1]; ++k)
      position_in_rotation[rotation_[k]] = k;
  }
  // next(h): at the head of h, the half-edge before twin(h) counter-clockwise.
  next_.resize(nh);
  for (std::uint32_t hh = 0; hh < nh; ++hh) {
    const std::uint32_t twin = hh ^ 1u, head = origin_[twin];
    const std::uint32_t lo = rotation_offset_[head], hi = rotation_offset_[head + 1];
    const std::uint32_t k = position_in_rotation[twin];
    next_[hh] = rotation_[k == lo ? hi - 1 : k - 1];
  }
  loop_of_.assign(nh, kNone);
  for (std::uint32_t hh = 0; hh < nh; ++hh) {
    if (loop_of_[hh] != kNone)
      continue;
    Loop loop;
    loop.first = hh;
    const auto id = static_cast<std::uint32_t>(loops_.size());
    std::uint32_t g = hh;
    do { // next is a permutation: every walk returns to its start
      loop_of_[g] = id;
      ++loop.degree;
      g = next_[g];
    } while (g != hh && loop.degree <= nh);
    loops_.push_back(loop);
  }
}

/// True when a data point with an open cell lies within the loop's longest
/// edge of one of its edges.
bool
Mesher::nearScanBoundary(const std::vector<std::uint32_t>& hs) const
{
  double reach = h_;
  for (const std::uint32_t hh : hs)
    reach = std::max(reach,
                     (positions_[origin_[hh ^ 1u]] - positions_[origin_[hh]]).norm());
  for (const Eigen::Vector3d& x : rim_sites_)
    for (const std::uint32_t hh : hs)
      if (pointSegmentDistance(
              x, positions_[origin_[hh]], positions_[origin_[hh ^ 1u]]) <= reach)
        return true;
  return false;
}

/// One loop: a face, a filled gap or a boundary loop (see the class doc).
void
Mesher::classifyLoop(Loop& loop, std::vector<std::uint32_t>& hs)
{
  hs.clear();
  std::uint32_t g = loop.first;
  do {
    hs.push_back(g);
    g = next_[g];
  } while (g != loop.first && hs.size() <= next_.size());
  std::vector<std::uint32_t> vs;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), mean = Eigen::Vector3d::Zero();
  double perimeter = 0.0;
  for (const std::uint32_t hh : hs) {
    vs.push_back(origin_[hh]);
    centre += positions_[origin_[hh]];
    mean += normals_[origin_[hh]];
    perimeter += (positions_[origin_[hh ^ 1u]] - positions_[origin_[hh]]).norm();
  }
  const double k = static_cast<double>(hs.size());
  centre /= k;
  mean /= k;
  double area = 0.0;
  for (std::size_t i = 0; i < vs.size(); ++i)
    area += (positions_[vs[i]] - centre)
                .cross(positions_[vs[(i + 1) % vs.size()]] - centre)
                .dot(mean);
  const bool disc = mean.norm() >= 0.5;
  const bool positive = disc && area > 0.0;
  std::sort(vs.begin(), vs.end());
  const bool simple = std::adjacent_find(vs.begin(), vs.end()) == vs.end();
  const std::size_t degree = hs.size();
  loop.kind = 0;
  if (positive && simple && degree >= 3 &&
      degree <= static_cast<std::size_t>(opt_.max_face_degree)) {
    loop.kind = 1;
    return;
  }
  const bool rim = nearScanBoundary(hs);
  if (opt_.fill_gaps && positive && simple &&
      degree <= static_cast<std::size_t>(opt_.max_gap_degree) &&
      perimeter <= opt_.max_gap_perimeter * h_ && !rim) {
    loop.kind = 2;
    ++report_.filled_gaps;
    return;
  }
  QuadMeshHole hole;
  hole.degree = degree;
  hole.length = perimeter;
  hole.scan_boundary = rim;
  hole.centre = centre.cast<float>();
  report_.holes.push_back(hole);
}

void
Mesher::classifyLoops()
{
  for (std::size_t i = 0; i < cells_.size(); ++i)
    if (cells_.valid(i) && cells_.boundary(i))
      rim_sites_.push_back(cells_.site(i).cast<double>());
  std::vector<std::uint32_t> hs;
  for (Loop& loop : loops_)
    classifyLoop(loop, hs);
  report_.boundary_loops = report_.holes.size();
}

/// Faces from the face loops; a vertex whose face wedges form several fans
/// (separated by boundary loops) becomes one vertex per fan.
void
Mesher::emitFaces(QuadMeshOutput& out)
{
  const std::size_t nv = positions_.size();
  std::vector<std::uint32_t> copy_of(origin_.size(), kNone);
  std::vector<std::uint32_t> copy_source;
  for (std::uint32_t v = 0; v < nv; ++v) {
    const std::uint32_t lo = rotation_offset_[v], hi = rotation_offset_[v + 1];
    const std::uint32_t k = hi - lo;
    if (k == 0)
      continue;
    // Wedge j (counter-clockwise after rotation_[lo + j]) belongs to its loop.
    auto isFace = [&](std::uint32_t j) {
      return loops_[loop_of_[rotation_[lo + j % k]]].kind != 0;
    };
    std::uint32_t start = 0, gaps = 0;
    for (std::uint32_t j = 0; j < k; ++j)
      if (!isFace(j) && gaps++ == 0)
        start = j;
    std::uint32_t fans = 0, current = kNone;
    // From a boundary wedge around the vertex: each run of face wedges is a
    // fan (all of them one fan when there is no boundary wedge).
    for (std::uint32_t j = start; j < start + k; ++j) {
      if (!isFace(j)) {
        current = kNone;
        continue;
      }
      if (current == kNone) {
        current = static_cast<std::uint32_t>(copy_source.size());
        copy_source.push_back(v);
        ++fans;
      }
      copy_of[rotation_[lo + j % k]] = current;
    }
    if (fans > 1)
      ++report_.split_vertices;
  }
  out.positions.resize(copy_source.size());
  out.normals.resize(copy_source.size());
  for (std::size_t c = 0; c < copy_source.size(); ++c) {
    out.positions[c] = positions_[copy_source[c]].cast<float>();
    out.normals[c] = normals_[copy_source[c]].cast<float>();
  }
  sites_out_.resize(copy_source.size());
  for (std::size_t c = 0; c < copy_source.size(); ++c)
    sites_out_[c] = sites_[copy_source[c]];
  for (const Loop& loop : loops_) {
    if (loop.kind == 0)
      continue;
    std::vector<std::uint32_t> face;
    std::uint32_t g = loop.first;
    do {
      face.push_back(copy_of[g]);
      g = next_[g];
    } while (g != loop.first && face.size() <= next_.size());
    out.faces.push_back(std::move(face));
  }
}

/// Drops a face that would give an edge a third face or reuse a directed edge
/// (none by construction: each half-edge is in one loop), then the vertices no
/// face uses.
void
Mesher::repairEdges(QuadMeshOutput& out)
{
  std::unordered_map<std::uint64_t, std::uint32_t> undirected;
  std::unordered_set<std::uint64_t> directed;
  std::vector<std::vector<std::uint32_t>> kept;
  auto key = [](std::uint32_t a, std::uint32_t b) {
    return (static_cast<std::uint64_t>(a) << 32) | b;
  };
  for (auto& face : out.faces) {
    bool ok = true;
    for (std::size_t i = 0; i < face.size() && ok; ++i) {
      const std::uint32_t a = face[i], b = face[(i + 1) % face.size()];
      const auto it = undirected.find(key(std::min(a, b), std::max(a, b)));
      ok = a != b && a != kNone && b != kNone && !directed.count(key(a, b)) &&
           (it == undirected.end() || it->second < 2);
    }
    if (!ok) {
      ++report_.dropped_faces;
      continue;
    }
    for (std::size_t i = 0; i < face.size(); ++i) {
      const std::uint32_t a = face[i], b = face[(i + 1) % face.size()];
      directed.insert(key(a, b));
      ++undirected[key(std::min(a, b), std::max(a, b))];
    }
    kept.push_back(std::move(face));
  }
  out.faces = std::move(kept);
  std::vector<std::uint32_t> remap(out.positions.size(), kNone);
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<std::uint32_t> sites;
  for (auto& face : out.faces)
    for (auto& v : face) {
      if (remap[v] == kNone) {
        remap[v] = static_cast<std::uint32_t>(positions.size());
        positions.push_back(out.positions[v]);
        normals.push_back(out.normals[v]);
        sites.push_back(sites_out_[v]);
      }
      v = remap[v];
    }
  out.positions = std::move(positions);
  out.normals = std::move(normals);
  sites_out_ = std::move(sites);
}

/// The report's counts on the quad-dominant mesh.
void
Mesher::countMesh(const QuadMeshOutput& out)
{
  std::unordered_map<std::uint64_t, std::uint32_t> faces_of_edge;
  for (const auto& face : out.faces) {
    const std::size_t d = face.size();
    ++report_.faces_by_degree[d <= 3 ? 0 : (d == 4 ? 1 : (d == 5 ? 2 : 3))];
    for (std::size_t i = 0; i < d; ++i) {
      const std::uint32_t a = face[i], b = face[(i + 1) % d];
      ++faces_of_edge[(static_cast<std::uint64_t>(std::min(a, b)) << 32) |
                      std::max(a, b)];
    }
  }
  std::vector<std::uint32_t> valence(out.positions.size(), 0);
  std::vector<char> rim(out.positions.size(), 0);
  for (const auto& e : faces_of_edge) {
    const auto a = static_cast<std::uint32_t>(e.first >> 32);
    const auto b = static_cast<std::uint32_t>(e.first & 0xffffffffu);
    ++valence[a];
    ++valence[b];
    if (e.second < 2)
      rim[a] = rim[b] = 1;
  }
  report_.vertices = out.positions.size();
  report_.edges = faces_of_edge.size();
  report_.faces = out.faces.size();
  report_.quad_ratio =
      report_.faces > 0
          ? static_cast<double>(report_.faces_by_degree[1]) / report_.faces
          : 0.0;
  for (std::size_t v = 0; v < valence.size(); ++v)
    if (!rim[v]) {
      ++report_.interior_vertices;
      report_.irregular_vertices += valence[v] != 4 ? 1 : 0;
    }
}

/// Ear clipping of one face in the plane of its Newell normal (a fan when no
/// ear is found: a degenerate polygon).
void
earClip(const std::vector<Eigen::Vector3f>& positions,
        const std::vector<std::uint32_t>& face,
        std::vector<std::vector<std::uint32_t>>& out)
{
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < face.size(); ++i)
    normal += positions[face[i]].cast<double>().cross(
        positions[face[(i + 1) % face.size()]].cast<double>());
  Eigen::Vector3d u, v;
  tangentBasis(normal.norm() > 0.0 ? Eigen::Vector3d(normal.normalized())
                                   : Eigen::Vector3d::UnitZ(),
               u,
               v);
  std::vector<std::uint32_t> poly = face;
  auto at = [&](std::uint32_t i) {
    const Eigen::Vector3d p = positions[i].cast<double>();
    return Eigen::Vector2d(p.dot(u), p.dot(v));
  };
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() * b.y() - a.y() * b.x();
  };
  while (poly.size() > 3) {
    const std::size_t n = poly.size();
    bool found = false;
    for (std::size_t i = 0; i < n && !found; ++i) {
      const Eigen::Vector2d a = at(poly[(i + n - 1) % n]), b = at(poly[i]),
                            c = at(poly[(i + 1) % n]);
      if (cross(b - a, c - b) <= 0.0)
        continue; // reflex (the Newell normal makes the polygon counter-clockwise)
      bool empty = true;
      for (std::size_t j = 0; j < n && empty; ++j) {
        if (j == i || j == (i + 1) % n || j == (i + n - 1) % n)
          continue;
        const Eigen::Vector2d p = at(poly[j]);
        empty = !(cross(b - a, p - a) >= 0.0 && cross(c - b, p - b) >= 0.0 &&
                  cross(a - c, p - c) >= 0.0);
      }
      if (!empty)
        continue;
      out.push_back({poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]});
      poly.erase(poly.begin() + static_cast<std::ptrdiff_t>(i));
      found = true;
    }
    if (!found)
      break;
  }
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    out.push_back({poly[0], poly[i], poly[i + 1]});
}

void
Mesher::triangulate(QuadMeshOutput& out) const
{
  std::vector<std::vector<std::uint32_t>> tris;
  for (const auto& f : out.faces) {
    if (f.size() == 3) {
      tris.push_back(f);
    } else if (f.size() == 4) {
      // Along the shorter diagonal, unless only the other one keeps both
      // triangles turning with the vertex normals (a concave quad).
      const auto& p = out.positions;
      const Eigen::Vector3f n =
          out.normals.size() == out.positions.size()
              ? Eigen::Vector3f(out.normals[f[0]] + out.normals[f[1]] +
                                out.normals[f[2]] + out.normals[f[3]])
              : Eigen::Vector3f((p[f[2]] - p[f[0]]).cross(p[f[3]] - p[f[1]]));
      auto turns = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        return (p[b] - p[a]).cross(p[c] - p[a]).dot(n) > 0.f;
      };
      const bool diag02 = turns(f[0], f[1], f[2]) && turns(f[0], f[2], f[3]);
      const bool diag13 = turns(f[1], f[2], f[3]) && turns(f[1], f[3], f[0]);
      const bool shorter02 = (p[f[0]] - p[f[2]]).norm() <= (p[f[1]] - p[f[3]]).norm();
      if (diag02 && (shorter02 || !diag13)) {
        tris.push_back({f[0], f[1], f[2]});
        tris.push_back({f[0], f[2], f[3]});
      } else {
        tris.push_back({f[1], f[2], f[3]});
        tris.push_back({f[1], f[3], f[0]});
      }
    } else {
      earClip(out.positions, f, tris);
    }
  }
  out.faces = std::move(tris);
}

/// Colour and intensity at each vertex: a weighted linear fit in the vertex's
/// tangent plane over its nearest data point and two rings of its cell's
/// neighbours
/// (weights `exp(-(d / h)^2)`; exact on a linear ramp), clamped to the range of
/// those points' values; their weighted mean where the points do not span the
/// plane.
void
Mesher::attributes(QuadMeshOutput& out) const
{
  const bool rgb = in_.rgb.size() == cells_.size() && !in_.rgb.empty();
  const bool intensity =
      in_.intensity.size() == cells_.size() && !in_.intensity.empty();
  if (!rgb && !intensity)
    return;
  out.rgb.assign(rgb ? out.positions.size() : 0, 0u);
  out.intensity.assign(intensity ? out.positions.size() : 0, 0.f);
  using Values = Eigen::Vector4d; // r g b intensity
  auto valuesOf = [&](std::uint32_t j) {
    Values v = Values::Zero();
    if (rgb) {
      v[0] = static_cast<double>((in_.rgb[j] >> 16) & 0xffu);
      v[1] = static_cast<double>((in_.rgb[j] >> 8) & 0xffu);
      v[2] = static_cast<double>(in_.rgb[j] & 0xffu);
    }
    if (intensity)
      v[3] = in_.intensity[j];
    return v;
  };
  std::vector<std::uint32_t> near;
  std::vector<double> dist;
  for (std::size_t c = 0; c < out.positions.size(); ++c) {
    std::uint32_t site = cells_.locate(out.positions[c], sites_out_[c]);
    if (site == SurfaceCells::kNone)
      site = sites_out_[c];
    // Two rings of cells: a vertex in a sampling gap (up to 2 h from the
    // nearest point on a random 8k torus) then lies inside the points' hull,
    // where the clamp below does not cut the ramp (one ring: 1 h off there).
    near.assign(1, site);
    for (const std::uint32_t j : cells_.neighbours(site))
      near.push_back(j);
    const std::size_t ring = near.size();
    for (std::size_t a = 1; a < ring; ++a)
      for (const std::uint32_t j : cells_.neighbours(near[a]))
        near.push_back(j);
    std::sort(near.begin(), near.end());
    near.erase(std::unique(near.begin(), near.end()), near.end());
    const Eigen::Vector3d x = out.positions[c].cast<double>();
    Eigen::Vector3d u, v;
    tangentBasis(out.normals[c].cast<double>(), u, v);
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Matrix<double, 3, 4> B = Eigen::Matrix<double, 3, 4>::Zero();
    Values lo = Values::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    // The kernel's width: h, or the distance to the sixth nearest of these
    // points where the sampling is sparser (a vertex in a gap would otherwise
    // get its nearest point's value).
    dist.clear();
    for (const std::uint32_t j : near)
      if (cells_.valid(j))
        dist.push_back((cells_.site(j).cast<double>() - x).norm());
    double width = h_;
    if (dist.size() >= 6) {
      std::nth_element(dist.begin(), dist.begin() + 5, dist.end());
      width = std::max(width, dist[5]);
    }
    for (const std::uint32_t j : near) {
      if (!cells_.valid(j))
        continue;
      const Eigen::Vector3d d = cells_.site(j).cast<double>() - x;
      const double w = std::exp(-d.squaredNorm() / (width * width));
      const Eigen::Vector3d row(1.0, d.dot(u) / width, d.dot(v) / width);
      const Values val = valuesOf(j);
      A += w * row * row.transpose();
      B += w * row * val.transpose();
      lo = lo.cwiseMin(val);
      hi = hi.cwiseMax(val);
    }
    if (!(A(0, 0) > 0.0))
      continue;
    Values fit = B.row(0).transpose() / A(0, 0); // the weighted mean
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
    if (eig.eigenvalues()[0] > 1e-6 * eig.eigenvalues()[2])
      fit = (A.ldlt().solve(B)).row(0).transpose();
    fit = fit.cwiseMax(lo).cwiseMin(hi);
    if (rgb) {
      auto channel = [](double y) {
        return static_cast<std::uint32_t>(std::clamp(std::lround(y), 0l, 255l));
      };
      // Opaque (PCL's rgba keeps alpha in the top byte; 0 would be clear).
      out.rgb[c] = 0xff000000u | (channel(fit[0]) << 16) | (channel(fit[1]) << 8) |
                   channel(fit[2]);
    }
    if (intensity)
      out.intensity[c] = static_cast<float>(fit[3]);
  }
}

/// The output's manifoldness and Euler characteristic, counted on it.
void
Mesher::finalCheck(const QuadMeshOutput& out)
{
  std::unordered_map<std::uint64_t, std::uint32_t> undirected;
  std::unordered_map<std::uint64_t, std::uint32_t> directed;
  for (const auto& face : out.faces)
    for (std::size_t i = 0; i < face.size(); ++i) {
      const std::uint32_t a = face[i], b = face[(i + 1) % face.size()];
      ++directed[(static_cast<std::uint64_t>(a) << 32) | b];
      ++undirected[(static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b)];
    }
  std::size_t bad = 0;
  for (const auto& e : undirected)
    bad += e.second > 2 ? 1 : 0;
  for (const auto& e : directed)
    bad += e.second > 1 ? 1 : 0;
  report_.non_manifold_edges = bad;
  report_.output_faces = out.faces.size();
  report_.euler_characteristic = static_cast<long>(out.positions.size()) -
                                 static_cast<long>(undirected.size()) +
                                 static_cast<long>(out.faces.size());
}

void
Mesher::exportHalfEdges(QuadMeshHalfEdges& he) const
{
  he = QuadMeshHalfEdges();
  for (std::size_t v = 0; v < positions_.size(); ++v) {
    he.positions.push_back(positions_[v].cast<float>());
    he.normals.push_back(normals_[v].cast<float>());
  }
  he.origin = origin_;
  he.next = next_;
  he.loop = loop_of_;
  he.twin.resize(origin_.size());
  for (std::uint32_t h = 0; h < origin_.size(); ++h)
    he.twin[h] = h ^ 1u;
  for (const Loop& loop : loops_)
    he.loop_kind.push_back(loop.kind);
}

} // namespace

bool
meshLines(const QuadMeshInput& input,
          const CurvatureQuadMesherOptions& options,
          QuadMeshOutput& output,
          QuadMeshHalfEdges& half_edges,
          CurvatureQuadMesherReport& report)
{
  output = QuadMeshOutput();
  half_edges = QuadMeshHalfEdges();
  // The mesh's part of the report starts afresh (the caller's status and
  // line counts are kept); a direct caller's options are checked here too.
  {
    CurvatureQuadMesherReport fresh;
    static_cast<StageStatus&>(fresh) = static_cast<const StageStatus&>(report);
    fresh.points = report.points;
    fresh.lines = report.lines;
    fresh.lines_traced = report.lines_traced;
    fresh.line_report = report.line_report;
    fresh.lines_seconds = report.lines_seconds;
    report = fresh;
  }
  {
    OptionCheck check("CurvatureQuadMesher");
    checkOptions(options, check);
    std::string why;
    if (!check.result(&why)) {
      report.message = why;
      return false;
    }
  }
  if (!input.lines || !input.cells) {
    report.message = "no lines or no registry to mesh";
    return false;
  }
  if (!(input.spacing > 0.0) || !std::isfinite(input.spacing)) {
    report.message = "the cloud's spacing is not positive (fewer than two distinct "
                     "finite points?)";
    return false;
  }
  Mesher m(input, options, report);
  auto t = std::chrono::steady_clock::now();
  m.indexLines();
  m.findCrossings();
  m.snapEnds();
  m.mergeCrossings();
  report.crossings_seconds = secondsSince(t);
  t = std::chrono::steady_clock::now();
  m.buildEdges();
  m.pruneDangling();
  m.buildHalfEdges();
  m.classifyLoops();
  m.emitFaces(output);
  m.repairEdges(output);
  m.countMesh(output);
  report.mesh_seconds = secondsSince(t);
  t = std::chrono::steady_clock::now();
  if (options.triangulate)
    m.triangulate(output);
  m.attributes(output);
  m.finalCheck(output);
  m.exportHalfEdges(half_edges);
  report.output_seconds = secondsSince(t);
  return true;
}

void
toPolygonMesh(const QuadMeshOutput& mesh, pcl::PolygonMesh& output)
{
  output.cloud = pcl::PCLPointCloud2();
  output.polygons.clear();
  std::vector<std::string> names = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  const bool rgb = !mesh.rgb.empty(), intensity = !mesh.intensity.empty();
  if (rgb)
    names.push_back("rgb");
  if (intensity)
    names.push_back("intensity");
  pcl::PCLPointCloud2& cloud = output.cloud;
  for (std::uint32_t f = 0; f < names.size(); ++f) {
    pcl::PCLPointField field;
    field.name = names[f];
    field.offset = 4 * f;
    field.datatype = pcl::PCLPointField::FLOAT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  const std::size_t step = 4 * names.size();
  cloud.point_step = static_cast<std::uint32_t>(step);
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(mesh.positions.size());
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_dense = true;
  cloud.data.resize(cloud.row_step);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    float f[8] = {mesh.positions[i].x(),
                  mesh.positions[i].y(),
                  mesh.positions[i].z(),
                  mesh.normals[i].x(),
                  mesh.normals[i].y(),
                  mesh.normals[i].z(),
                  0.f,
                  0.f};
    std::size_t k = 6;
    if (rgb)
      std::memcpy(&f[k++], &mesh.rgb[i], sizeof(float));
    if (intensity)
      f[k++] = mesh.intensity[i];
    std::memcpy(&cloud.data[i * step], f, step);
  }
  for (const auto& face : mesh.faces) {
    pcl::Vertices v;
    v.vertices.assign(face.begin(), face.end());
    output.polygons.push_back(std::move(v));
  }
}

} // namespace detail
} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>
// pcl::SurfaceReconstruction::reconstruct() names a k-d tree and an organized
// search of its point type (never built here: check_tree_ is false); PCL
// instantiates them for its own types only, so LOCUS's PointCurvature needs
// their definitions.
#include <pcl/kdtree/impl/kdtree_flann.hpp>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/search/impl/organized.hpp>
#include <pcl/search/impl/search.hpp>

// clang-format off
PCL_INSTANTIATE(CurvatureQuadMesher,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(pcl::PointXYZINormal)
                (locus::PointCurvature))
// clang-format on
#endif
