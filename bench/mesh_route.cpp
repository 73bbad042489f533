/// \file mesh_route.cpp
/// \brief The mesh route of mesh_route.h: PCL meshing, libigl-style quadric
/// curvature, face-to-face streamlines.
#include "mesh_route.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>
#include <pcl/surface/poisson.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

double
since(std::chrono::steady_clock::time_point t)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// A triangle mesh with the topology the walk needs.
struct Mesh
{
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  /// adj[f][i]: the face across the edge opposite local vertex i (-1: a
  /// boundary or non-manifold edge).
  std::vector<std::array<int, 3>> adj;
  std::vector<Eigen::Vector3d> fn; ///< unit face normals, oriented by the cloud
  std::vector<Eigen::Vector3d> vn; ///< unit vertex normals (area-weighted)
  std::vector<std::vector<int>> vv;
  std::vector<std::vector<int>> vf;
  double mean_edge{0.0};
};

/// Faces from PCL polygons (triangles only; degenerate ones dropped).
void
addFaces(Mesh& m, const std::vector<pcl::Vertices>& polygons)
{
  for (const auto& p : polygons) {
    if (p.vertices.size() != 3)
      continue;
    const std::array<int, 3> t = {static_cast<int>(p.vertices[0]),
                                  static_cast<int>(p.vertices[1]),
                                  static_cast<int>(p.vertices[2])};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
      continue;
    const Eigen::Vector3d n = (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]);
    if (n.norm() < 1e-20)
      continue;
    m.f.push_back(t);
  }
}

/// Adjacency, normals (each face's sign aligned with the cloud normal nearest
/// its first vertex, so that d1/d2 follow LOCUS's outward convention even on
/// the greedy mesh, whose triangles are not consistently oriented).
void
buildTopology(Mesh& m, const pcl::PointCloud<pcl::PointNormal>& cloud)
{
  const std::size_t nv = m.v.size(), nf = m.f.size();
  m.adj.assign(nf, {-1, -1, -1});
  m.vv.assign(nv, {});
  m.vf.assign(nv, {});
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edges;
  double edge_sum = 0.0;
  for (std::size_t fi = 0; fi < nf; ++fi)
    for (int i = 0; i < 3; ++i) {
      const int a = m.f[fi][(i + 1) % 3], b = m.f[fi][(i + 2) % 3];
      edges[{std::min(a, b), std::max(a, b)}].push_back({static_cast<int>(fi), i});
      m.vf[m.f[fi][i]].push_back(static_cast<int>(fi));
    }
  for (const auto& [key, faces] : edges) {
    m.vv[key.first].push_back(key.second);
    m.vv[key.second].push_back(key.first);
    edge_sum += (m.v[key.first] - m.v[key.second]).norm();
    if (faces.size() == 2) {
      m.adj[faces[0].first][faces[0].second] = faces[1].first;
      m.adj[faces[1].first][faces[1].second] = faces[0].first;
    }
  }
  m.mean_edge = edge_sum / std::max<std::size_t>(1, edges.size());
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& p : cloud)
    xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(xyz);
  std::vector<Eigen::Vector3d> ref(nv, Eigen::Vector3d::Zero());
  pcl::Indices idx(1);
  std::vector<float> d2(1);
  for (std::size_t i = 0; i < nv; ++i) {
    const pcl::PointXYZ q(static_cast<float>(m.v[i].x()),
                          static_cast<float>(m.v[i].y()),
                          static_cast<float>(m.v[i].z()));
    if (tree.nearestKSearch(q, 1, idx, d2) == 1)
      ref[i] = cloud[idx[0]].getNormalVector3fMap().cast<double>();
  }
  m.fn.resize(nf);
  m.vn.assign(nv, Eigen::Vector3d::Zero());
  for (std::size_t fi = 0; fi < nf; ++fi) {
    const auto& t = m.f[fi];
    Eigen::Vector3d n = (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]);
    if (n.dot(ref[t[0]] + ref[t[1]] + ref[t[2]]) < 0.0)
      n = -n;
    m.fn[fi] = n.normalized();
    for (int i = 0; i < 3; ++i)
      m.vn[t[i]] += n; // area-weighted (|n| = twice the area)
  }
  for (auto& n : m.vn)
    n = n.norm() > 0.0 ? n.normalized() : Eigen::Vector3d::UnitZ();
}

/// Per-vertex principal curvatures and directions (LOCUS convention: outward
/// normal, k1 >= k2 signed, d1 the direction of k1; zero direction where the
/// fit fails).
struct Curvature
{
  std::vector<double> k1, k2;
  std::vector<Eigen::Vector3d> d1, d2;
};

/// The vertices within `rings` edges of `i` (`i` first); with `radius` > 0
/// instead those reached by edges inside the ball of that radius about `i`
/// (libigl's sphere search).
void
kRing(const Mesh& m,
      int i,
      int rings,
      double radius,
      std::vector<int>& out,
      std::vector<int>& mark,
      int stamp)
{
  out.assign(1, i);
  mark[i] = stamp;
  std::size_t begin = 0;
  const double r2 = radius * radius;
  for (int r = 0; r < rings || (radius > 0.0 && begin < out.size()); ++r) {
    const std::size_t end = out.size();
    for (std::size_t k = begin; k < end; ++k)
      for (const int j : m.vv[out[k]])
        if (mark[j] != stamp &&
            (radius <= 0.0 || (m.v[j] - m.v[i]).squaredNorm() <= r2)) {
          mark[j] = stamp;
          out.push_back(j);
        }
    begin = end;
  }
}

/// igl::principal_curvature's method: in the vertex's normal frame, the
/// least-squares quadric z = a x^2 + b xy + c y^2 + d x + e y through the
/// vertex over its k-ring (grown by a ring while it has fewer than 6
/// vertices), its first and second fundamental forms at the origin, and the
/// eigenvectors of the shape operator (II x = lambda I x).
Curvature
principalCurvatures(const Mesh& m, int rings, double radius)
{
  const int nv = static_cast<int>(m.v.size());
  Curvature c;
  c.k1.assign(nv, 0.0);
  c.k2.assign(nv, 0.0);
  c.d1.assign(nv, Eigen::Vector3d::Zero());
  c.d2.assign(nv, Eigen::Vector3d::Zero());
#pragma omp parallel
  {
    std::vector<int> ring, mark(nv, -1);
#pragma omp for schedule(dynamic, 256)
    for (int i = 0; i < nv; ++i) {
      int r = rings;
      kRing(m, i, r, radius, ring, mark, i);
      while (ring.size() < 6 && r < rings + 2)
        kRing(m, i, ++r, 0.0, ring, mark, i);
      if (ring.size() < 6)
        continue;
      const Eigen::Vector3d n = m.vn[i];
      const Eigen::Vector3d u = n.unitOrthogonal(), w = n.cross(u);
      Eigen::MatrixXd A(ring.size() - 1, 5);
      Eigen::VectorXd z(ring.size() - 1);
      for (std::size_t k = 1; k < ring.size(); ++k) {
        const Eigen::Vector3d q = m.v[ring[k]] - m.v[i];
        const double x = q.dot(u), y = q.dot(w);
        A.row(k - 1) << x * x, x * y, y * y, x, y;
        z(k - 1) = q.dot(n);
      }
      const Eigen::VectorXd s = A.colPivHouseholderQr().solve(z);
      const double a = s(0), b = s(1), cc = s(2), d = s(3), e = s(4);
      // x_u = (1, 0, d), x_v = (0, 1, e); unit normal of the graph (-d, -e, 1).
      const double nz = 1.0 / std::sqrt(1.0 + d * d + e * e);
      Eigen::Matrix2d I, II;
      I << 1.0 + d * d, d * e, d * e, 1.0 + e * e;
      II << 2.0 * a * nz, b * nz, b * nz, 2.0 * cc * nz;
      Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> es(II, I);
      if (es.info() != Eigen::Success)
        continue;
      // Height along the outward normal: k = -lambda (sphere: a = -1/(2r),
      // k = 1/r). Eigen sorts lambda ascending, so column 0 is k1's.
      const auto to3d = [&](const Eigen::Vector2d& x) {
        return (x(0) * (u + d * n) + x(1) * (w + e * n)).normalized();
      };
      c.k1[i] = -es.eigenvalues()(0);
      c.k2[i] = -es.eigenvalues()(1);
      c.d1[i] = to3d(es.eigenvectors().col(0));
      c.d2[i] = to3d(es.eigenvectors().col(1));
    }
  }
  return c;
}

/// Why a streamline end stopped.
enum class Stop
{
  Boundary, ///< a boundary or non-manifold edge
  Turn,     ///< the field turned by more than max_turn between faces
  Singular, ///< the face's averaged field vanishes
  Stuck,    ///< no exit edge (the field points back out of the entry edge)
  Length,   ///< the length bound
  Closed    ///< back in the seed face
};

const char*
toString(Stop s)
{
  switch (s) {
  case Stop::Boundary:
    return "boundary";
  case Stop::Turn:
    return "turn";
  case Stop::Singular:
    return "singular";
  case Stop::Stuck:
    return "stuck";
  case Stop::Length:
    return "max_length";
  case Stop::Closed:
    return "closed";
  }
  return "?";
}

/// A streamline: its polyline (the face crossings) and one direction per
/// segment.
struct Polyline
{
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Vector3d> t; ///< t[i]: direction of segment p[i] -> p[i+1]
  Stop stop{Stop::Length};
};

/// The field of `family` in face `fi`: its vertices' directions sign-aligned
/// with `ref`, averaged, projected into the face plane; zero if it vanishes.
Eigen::Vector3d
faceField(
    const Mesh& m, const Curvature& c, int family, int fi, const Eigen::Vector3d& ref)
{
  const auto& dirs = family == 0 ? c.d1 : c.d2;
  Eigen::Vector3d r = ref;
  if (r.squaredNorm() == 0.0)
    for (const int vi : m.f[fi])
      if (dirs[vi].squaredNorm() > 0.0) {
        r = dirs[vi];
        break;
      }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (const int vi : m.f[fi]) {
    const Eigen::Vector3d& d = dirs[vi];
    if (d.squaredNorm() == 0.0)
      continue;
    sum += d.dot(r) < 0.0 ? -d : d;
    ++count;
  }
  const Eigen::Vector3d& n = m.fn[fi];
  sum -= sum.dot(n) * n;
  if (count == 0 || sum.norm() < 0.1 * count)
    return Eigen::Vector3d::Zero();
  return sum.normalized();
}

/// The edge through which the ray from barycentric `b` along `t` leaves face
/// `fi` (the local index of the vertex opposite it, -1 if none), the distance
/// `s` to it and the barycentric rate `delta` per unit length.
int
exitEdge(const Mesh& m,
         int fi,
         const Eigen::Vector3d& b,
         const Eigen::Vector3d& t,
         double& s,
         Eigen::Vector3d& delta)
{
  const auto& tri = m.f[fi];
  const Eigen::Vector3d e1 = m.v[tri[1]] - m.v[tri[0]];
  const Eigen::Vector3d e2 = m.v[tri[2]] - m.v[tri[0]];
  Eigen::Matrix2d G;
  G << e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2);
  const Eigen::Vector2d x = G.ldlt().solve(Eigen::Vector2d(e1.dot(t), e2.dot(t)));
  delta = Eigen::Vector3d(-x(0) - x(1), x(0), x(1));
  int exit = -1;
  s = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i)
    if (delta(i) < -1e-14 && b(i) > 1e-12 && b(i) / -delta(i) < s) {
      s = b(i) / -delta(i);
      exit = i;
    }
  return exit;
}

/// The walk sits on vertex `v` of face `fi`: moves it to the face around `v`
/// that the field, aligned with `t`, enters from `v` (the best aligned with
/// `t`); false if there is none.
bool
passVertex(const Mesh& m,
           const Curvature& c,
           int family,
           int v,
           int& fi,
           Eigen::Vector3d& b,
           Eigen::Vector3d& t)
{
  double best = -2.0;
  int best_face = -1;
  Eigen::Vector3d best_t;
  for (const int g : m.vf[v]) {
    if (g == fi)
      continue;
    const Eigen::Vector3d tg = faceField(m, c, family, g, t);
    if (tg.squaredNorm() == 0.0 || tg.dot(t) <= best)
      continue;
    Eigen::Vector3d bg = Eigen::Vector3d::Zero();
    for (int j = 0; j < 3; ++j)
      if (m.f[g][j] == v)
        bg(j) = 1.0;
    double s = 0.0;
    Eigen::Vector3d delta;
    if (exitEdge(m, g, bg, tg, s, delta) < 0)
      continue;
    // Entering g from v: the rates of g's other two vertices must not be negative.
    bool enters = true;
    for (int j = 0; j < 3; ++j)
      if (m.f[g][j] != v && delta(j) < -1e-9 * delta.norm())
        enters = false;
    if (!enters)
      continue;
    best = tg.dot(t);
    best_face = g;
    best_t = tg;
  }
  if (best_face < 0)
    return false;
  for (int j = 0; j < 3; ++j)
    b(j) = m.f[best_face][j] == v ? 1.0 : 0.0;
  fi = best_face;
  t = best_t;
  return true;
}

/// One half of a streamline from barycentric `b` in face `fi`, starting along
/// `t` (a unit vector in the face plane).
Polyline
walk(const Mesh& m,
     const Curvature& c,
     int family,
     int fi,
     Eigen::Vector3d b,
     Eigen::Vector3d t,
     double max_length,
     double cos_turn)
{
  Polyline out;
  const int seed_face = fi;
  auto position = [&](int f, const Eigen::Vector3d& w) {
    return Eigen::Vector3d(w(0) * m.v[m.f[f][0]] + w(1) * m.v[m.f[f][1]] +
                           w(2) * m.v[m.f[f][2]]);
  };
  out.p.push_back(position(fi, b));
  double length = 0.0;
  for (int step = 0; step < 2000000; ++step) {
    double s = 0.0;
    Eigen::Vector3d delta;
    int exit = exitEdge(m, fi, b, t, s, delta);
    int vi = -1;
    if (exit < 0 && b.maxCoeff(&vi) > 1.0 - 1e-9 &&
        passVertex(m, c, family, m.f[fi][vi], fi, b, t))
      exit = exitEdge(m, fi, b, t, s, delta);
    if (exit < 0 && !out.t.empty()) {
      // The face's field points back out of the entry edge (or the point sits
      // on a vertex): go on along the previous direction projected into
      // this face.
      t = out.t.back() - out.t.back().dot(m.fn[fi]) * m.fn[fi];
      if (t.norm() > 1e-12) {
        t.normalize();
        exit = exitEdge(m, fi, b, t, s, delta);
      }
    }
    if (exit < 0) {
      out.stop = Stop::Stuck;
      return out;
    }
    b += s * delta;
    b(exit) = 0.0;
    b = b.cwiseMax(0.0);
    b /= b.sum();
    const Eigen::Vector3d p = position(fi, b);
    length += (p - out.p.back()).norm();
    out.t.push_back(t);
    out.p.push_back(p);
    if (length > max_length) {
      out.stop = Stop::Length;
      return out;
    }
    const int g = m.adj[fi][exit];
    if (g < 0) {
      out.stop = Stop::Boundary;
      return out;
    }
    const auto& tri = m.f[fi];
    // Carry the barycentrics of the exit edge's two vertices over to g.
    Eigen::Vector3d bg = Eigen::Vector3d::Zero();
    for (int k = 1; k <= 2; ++k) {
      const int vi = tri[(exit + k) % 3];
      for (int j = 0; j < 3; ++j)
        if (m.f[g][j] == vi)
          bg(j) = b((exit + k) % 3);
    }
    fi = g;
    b = bg / bg.sum();
    if (fi == seed_face) {
      out.stop = Stop::Closed;
      return out;
    }
    const Eigen::Vector3d tn = faceField(m, c, family, fi, t);
    if (tn.squaredNorm() == 0.0) {
      out.stop = Stop::Singular;
      return out;
    }
    if (tn.dot(t) < cos_turn) {
      out.stop = Stop::Turn;
      return out;
    }
    t = tn;
  }
  return out;
}

/// The start of a seed at `q`: `q` projected on the faces around the nearest mesh
/// vertex (the closest of the projections onto their planes, barycentrics clamped to
/// the triangle).
bool
seedOnMesh(const Mesh& m,
           const pcl::KdTreeFLANN<pcl::PointXYZ>& tree,
           const Eigen::Vector3d& q,
           int& face,
           Eigen::Vector3d& bary)
{
  pcl::Indices idx(1);
  std::vector<float> d2(1);
  const pcl::PointXYZ p(
      static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
  if (tree.nearestKSearch(p, 1, idx, d2) != 1)
    return false;
  double best = std::numeric_limits<double>::infinity();
  face = -1;
  for (const int fi : m.vf[idx[0]]) {
    const auto& t = m.f[fi];
    const Eigen::Vector3d e1 = m.v[t[1]] - m.v[t[0]], e2 = m.v[t[2]] - m.v[t[0]];
    const Eigen::Vector3d r = q - m.v[t[0]];
    Eigen::Matrix2d G;
    G << e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2);
    const Eigen::Vector2d x = G.ldlt().solve(Eigen::Vector2d(e1.dot(r), e2.dot(r)));
    Eigen::Vector3d b(1.0 - x(0) - x(1), x(0), x(1));
    b = b.cwiseMax(0.0);
    b /= b.sum();
    const Eigen::Vector3d on = b(0) * m.v[t[0]] + b(1) * m.v[t[1]] + b(2) * m.v[t[2]];
    if ((on - q).norm() < best) {
      best = (on - q).norm();
      face = fi;
      bary = b;
    }
  }
  return face >= 0;
}

/// A traced line: both halves joined, with their stop reasons.
struct Line
{
  Polyline poly; ///< backward half reversed, then forward
  Stop start{Stop::Length}, end{Stop::Length};
  bool closed{false};
};

Line
traceLine(const Mesh& m,
          const Curvature& c,
          int family,
          int face,
          const Eigen::Vector3d& b,
          const locus_bench::MeshRouteOptions& set,
          double diag)
{
  Line line;
  const Eigen::Vector3d t = faceField(m, c, family, face, Eigen::Vector3d::Zero());
  if (t.squaredNorm() == 0.0) {
    line.start = line.end = Stop::Singular;
    return line;
  }
  const double cos_turn = std::cos(set.max_turn / kDeg);
  const double max_length = set.max_length * diag;
  const Polyline fwd = walk(m, c, family, face, b, t, max_length, cos_turn);
  line.end = fwd.stop;
  if (fwd.stop == Stop::Closed) {
    line.closed = true;
    line.start = Stop::Closed;
    line.poly = fwd;
    return line;
  }
  const Polyline bwd = walk(m, c, family, face, b, -t, max_length, cos_turn);
  line.start = bwd.stop;
  line.poly.p.assign(bwd.p.rbegin(), bwd.p.rend());
  line.poly.t.assign(bwd.t.rbegin(), bwd.t.rend());
  line.poly.p.insert(line.poly.p.end(), fwd.p.begin() + 1, fwd.p.end());
  line.poly.t.insert(line.poly.t.end(), fwd.t.begin(), fwd.t.end());
  return line;
}

/// --diagnose: boundary edges, and the per-vertex d1/d2 errors (mean,
/// degrees, near-umbilic truth skipped) and k1 relative error, on stderr.
void
diagnose(const Mesh& m, const Curvature& c, const locus::synth::Shape& shape)
{
  std::size_t open = 0, na = 0;
  for (const auto& a : m.adj)
    for (const int g : a)
      open += g < 0;
  double e1 = 0.0, e2 = 0.0, k1 = 0.0, k1t = 0.0;
  for (std::size_t i = 0; i < m.v.size(); ++i) {
    const auto t = shape.closestPoint(m.v[i]);
    k1 += (c.k1[i] - t.k1) * (c.k1[i] - t.k1) + (c.k2[i] - t.k2) * (c.k2[i] - t.k2);
    k1t += t.k1 * t.k1 + t.k2 * t.k2;
    if (t.k1 - t.k2 < 0.1 * std::max(std::abs(t.k1), std::abs(t.k2)))
      continue;
    e1 += std::acos(std::min(1.0, std::abs(t.d1.dot(c.d1[i])))) * kDeg;
    e2 += std::acos(std::min(1.0, std::abs(t.d2.dot(c.d2[i])))) * kDeg;
    ++na;
  }
  std::fprintf(stderr,
               "#   mesh: %zu vertices, %zu faces, %zu open edge sides, mean edge "
               "%.4f; vertex d1 error %.2f, d2 %.2f deg, curvature relRMS %.3f\n",
               m.v.size(),
               m.f.size(),
               open,
               m.mean_edge,
               e1 / std::max<std::size_t>(1, na),
               e2 / std::max<std::size_t>(1, na),
               std::sqrt(k1 / std::max(k1t, 1e-300)));
}
/// Meshes the cloud: Poisson at `depth` (> 0), or greedy projection (0).
Mesh
makeMesh(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
         int depth,
         double h,
         int threads)
{
  Mesh m;
  std::vector<pcl::Vertices> polygons;
  if (depth > 0) {
    pcl::Poisson<pcl::PointNormal> poisson; // PCL defaults otherwise
    poisson.setDepth(depth);
    poisson.setThreads(threads);
    poisson.setInputCloud(cloud);
    pcl::PointCloud<pcl::PointNormal> points;
    poisson.reconstruct(points, polygons);
    for (const auto& p : points)
      m.v.push_back(p.getVector3fMap().cast<double>());
  } else {
    pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
    auto tree = std::make_shared<pcl::search::KdTree<pcl::PointNormal>>();
    gp3.setSearchRadius(3.5 * h);
    gp3.setMu(2.5);
    gp3.setMaximumNearestNeighbors(100);
    gp3.setMaximumSurfaceAngle(M_PI / 4);
    gp3.setMinimumAngle(M_PI / 18);
    gp3.setMaximumAngle(2 * M_PI / 3);
    gp3.setNormalConsistency(false);
    gp3.setInputCloud(cloud);
    gp3.setSearchMethod(tree);
    gp3.reconstruct(polygons);
    for (const auto& p : *cloud)
      m.v.push_back(p.getVector3fMap().cast<double>());
  }
  addFaces(m, polygons);
  buildTopology(m, *cloud);
  return m;
}

} // namespace

namespace locus_bench {

std::string
meshRouteName(int depth)
{
  return depth > 0 ? "Poisson depth " + std::to_string(depth) : "greedy projection";
}

MeshRoute
runMeshRoute(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
             const std::vector<Eigen::Vector3d>& seeds,
             const MeshRouteOptions& options,
             double h,
             double diag,
             const locus::synth::Shape* diagnose_shape)
{
  MeshRoute out;
  auto t = std::chrono::steady_clock::now();
  const Mesh m = makeMesh(cloud, options.depth, h, options.threads);
  out.mesh_s = since(t);
  out.vertices = m.v.size();
  out.faces = m.f.size();
  if (m.f.empty())
    return out;
  t = std::chrono::steady_clock::now();
  const Curvature c = principalCurvatures(m, options.rings, options.radius * h);
  out.curvature_s = since(t);
  if (diagnose_shape)
    diagnose(m, c, *diagnose_shape);
  t = std::chrono::steady_clock::now();
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  for (const auto& v : m.v)
    xyz->push_back(pcl::PointXYZ(static_cast<float>(v.x()),
                                 static_cast<float>(v.y()),
                                 static_cast<float>(v.z())));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(xyz);
  for (const auto& q : seeds) {
    int face = -1;
    Eigen::Vector3d b;
    if (!seedOnMesh(m, tree, q, face, b))
      continue;
    for (int family = 0; family < 2; ++family) {
      const Line line = traceLine(m, c, family, face, b, options, diag);
      MeshRouteLine r;
      r.family = family;
      r.points = line.poly.p;
      r.tangents = line.poly.t;
      r.closed = line.closed;
      r.start = toString(line.start);
      r.end = toString(line.end);
      out.lines.push_back(std::move(r));
    }
  }
  out.trace_s = since(t);
  return out;
}

} // namespace locus_bench
