// The mesh metrics of mesh_metrics.h.
#include <locus/common/local_frame.h>
#include <locus/common/robust_statistics.h>
#include <locus/synth/mesh_metrics.h>

#include <pcl/PCLPointField.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <utility>

namespace locus {
namespace synth {

namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

/// Distance from `p` to the triangle (a, b, c).
double
pointTriangleDistance(const Eigen::Vector3d& p,
                      const Eigen::Vector3d& a,
                      const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c)
{
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double nn = n.squaredNorm();
  if (nn > 0.0) {
    // Barycentrics of the projection: inside means the plane distance.
    const Eigen::Vector3d q = p - (n.dot(p - a) / nn) * n;
    const double u = n.dot((c - b).cross(q - b)) / nn;
    const double v = n.dot((a - c).cross(q - c)) / nn;
    if (u >= 0.0 && v >= 0.0 && u + v <= 1.0)
      return std::abs(n.dot(p - a)) / std::sqrt(nn);
  }
  return std::min({detail::pointSegmentDistance(p, a, b),
                   detail::pointSegmentDistance(p, b, c),
                   detail::pointSegmentDistance(p, c, a)});
}

/// Distance from `p` to face `f` (a fan from its first vertex).
double
pointFaceDistance(const Eigen::Vector3d& p,
                  const MeshGeometry& m,
                  const std::vector<std::uint32_t>& f)
{
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k + 1 < f.size(); ++k)
    best = std::min(best,
                    pointTriangleDistance(
                        p, m.vertices[f[0]], m.vertices[f[k]], m.vertices[f[k + 1]]));
  return best;
}

pcl::KdTreeFLANN<pcl::PointXYZ>
treeOf(const std::vector<Eigen::Vector3d>& points)
{
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : points)
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()),
                                   static_cast<float>(p.y()),
                                   static_cast<float>(p.z())));
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  if (!cloud->empty())
    tree.setInputCloud(cloud);
  return tree;
}

pcl::PointXYZ
toXYZ(const Eigen::Vector3d& p)
{
  return pcl::PointXYZ(
      static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
}

/// Degrees, edges, valences, manifoldness, Euler characteristic.
void
topology(const MeshGeometry& m, MeshMetrics& out)
{
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::pair<int, int>> edges;
  std::vector<std::uint8_t> used(m.vertices.size(), 0);
  for (const auto& f : m.faces) {
    ++out.faces_by_degree[std::min<std::size_t>(std::max<std::size_t>(f.size(), 3), 6) -
                          3];
    for (std::size_t k = 0; k < f.size(); ++k) {
      const std::uint32_t a = f[k], b = f[(k + 1) % f.size()];
      used[a] = 1;
      auto& e = edges[{std::min(a, b), std::max(a, b)}];
      (a < b ? e.first : e.second) += 1;
    }
  }
  out.faces = m.faces.size();
  out.quad_ratio = out.faces ? double(out.faces_by_degree[1]) / out.faces : 0.0;
  out.edges = edges.size();
  std::vector<std::uint32_t> valence(m.vertices.size(), 0);
  std::vector<std::uint8_t> on_boundary(m.vertices.size(), 0);
  for (const auto& [key, uses] : edges) {
    ++valence[key.first];
    ++valence[key.second];
    const int total = uses.first + uses.second;
    if (total == 1) {
      ++out.boundary_edges;
      on_boundary[key.first] = on_boundary[key.second] = 1;
    }
    if (total > 2)
      ++out.non_manifold_edges;
    else if (uses.first > 1 || uses.second > 1)
      ++out.misoriented_edges;
  }
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!used[i])
      continue;
    ++out.vertices;
    if (on_boundary[i])
      continue;
    ++out.interior_vertices;
    out.irregular_vertices += valence[i] != 4;
  }
  out.euler_characteristic = long(out.vertices) - long(out.edges) + long(out.faces);
}

/// Edge deviation from the nearer true principal direction.
void
edgeAngles(const MeshGeometry& m, const Shape& shape, MeshMetrics& out)
{
  std::map<std::pair<std::uint32_t, std::uint32_t>, bool> seen;
  std::vector<double> angles;
  for (const auto& f : m.faces)
    for (std::size_t k = 0; k < f.size(); ++k) {
      const std::uint32_t a = f[k], b = f[(k + 1) % f.size()];
      if (!seen.emplace(std::make_pair(std::min(a, b), std::max(a, b)), true).second)
        continue;
      const Eigen::Vector3d pa = m.vertices[a], pb = m.vertices[b];
      const SurfacePoint t = shape.closestPoint(0.5 * (pa + pb));
      if (t.k1 - t.k2 <= 0.1 * std::max(std::abs(t.k1), std::abs(t.k2)))
        continue;
      Eigen::Vector3d e = pb - pa;
      e -= t.normal.dot(e) * t.normal;
      if (!(e.norm() > 0.0))
        continue;
      e.normalize();
      const double c = std::max(std::abs(e.dot(t.d1)), std::abs(e.dot(t.d2)));
      angles.push_back(std::acos(std::min(1.0, c)) * kDegrees);
    }
  out.edges_scored = angles.size();
  double sum = 0.0;
  for (const double x : angles)
    sum += x;
  out.edge_angle_mean = angles.empty() ? 0.0 : sum / angles.size();
  out.edge_angle_p95 = locus::detail::quantile(angles, 0.95);
}

/// Scaled Jacobian and planarity of the quads.
void
quadShape(const MeshGeometry& m, MeshMetrics& out)
{
  double jsum = 0.0, psum = 0.0;
  std::size_t quads = 0;
  out.jacobian_min = 1.0;
  for (const auto& f : m.faces) {
    if (f.size() != 4)
      continue;
    const Eigen::Vector3d v[4] = {
        m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]], m.vertices[f[3]]};
    const Eigen::Vector3d n = ((v[2] - v[0]).cross(v[3] - v[1])).normalized();
    double j = 1.0, edge = 0.0;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d e1 = (v[(k + 1) % 4] - v[k]).normalized();
      const Eigen::Vector3d e2 = (v[(k + 3) % 4] - v[k]).normalized();
      j = std::min(j, e1.cross(e2).dot(n));
      edge += 0.25 * (v[(k + 1) % 4] - v[k]).norm();
    }
    // Distance between the diagonals' lines.
    const Eigen::Vector3d d1 = v[2] - v[0], d2 = v[3] - v[1];
    const Eigen::Vector3d c = d1.cross(d2);
    const double gap = c.norm() > 0.0 ? std::abs((v[1] - v[0]).dot(c)) / c.norm() : 0.0;
    const double planarity = edge > 0.0 ? gap / edge : 0.0;
    if (!std::isfinite(j))
      j = -1.0;
    jsum += j;
    psum += planarity;
    out.jacobian_min = std::min(out.jacobian_min, j);
    out.planarity_max = std::max(out.planarity_max, planarity);
    ++quads;
  }
  out.quads = quads;
  out.jacobian_mean = quads ? jsum / quads : 0.0;
  out.planarity_mean = quads ? psum / quads : 0.0;
  if (quads == 0)
    out.jacobian_min = 0.0;
}

/// Vertices to the surface, and the reference points to the mesh.
void
distances(const MeshGeometry& m,
          const Shape* shape,
          const std::vector<Eigen::Vector3d>& points,
          double near,
          MeshMetrics& out)
{
  const auto ptree = treeOf(points);
  pcl::Indices idx(1);
  std::vector<float> d2(1);
  double sum = 0.0;
  std::size_t n = 0;
  std::vector<std::uint8_t> used(m.vertices.size(), 0);
  for (const auto& f : m.faces)
    for (const auto v : f)
      used[v] = 1;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!used[i])
      continue;
    double d = 0.0;
    if (shape)
      d = (shape->closestPoint(m.vertices[i]).position - m.vertices[i]).norm();
    else if (!points.empty() &&
             ptree.nearestKSearch(toXYZ(m.vertices[i]), 1, idx, d2) == 1)
      d = std::sqrt(static_cast<double>(d2[0]));
    sum += d * d;
    out.max_distance = std::max(out.max_distance, d);
    ++n;
  }
  out.rms_distance = n ? std::sqrt(sum / n) : 0.0;
  if (points.empty() || m.faces.empty())
    return;
  std::vector<std::vector<std::uint32_t>> vertex_faces(m.vertices.size());
  for (std::uint32_t fi = 0; fi < m.faces.size(); ++fi)
    for (const auto v : m.faces[fi])
      vertex_faces[v].push_back(fi);
  const auto vtree = treeOf(m.vertices);
  const int k = 8;
  pcl::Indices vi(k);
  std::vector<float> vd2(k);
  std::size_t within = 0;
  for (const auto& p : points) {
    double best = std::numeric_limits<double>::infinity();
    const int found = vtree.nearestKSearch(toXYZ(p), k, vi, vd2);
    for (int a = 0; a < found; ++a)
      for (const auto fi : vertex_faces[static_cast<std::size_t>(vi[a])])
        best = std::min(best, pointFaceDistance(p, m, m.faces[fi]));
    if (!std::isfinite(best) && found > 0)
      best = std::sqrt(static_cast<double>(vd2[0]));
    out.points_max_distance = std::max(out.points_max_distance, best);
    within += best <= near;
  }
  out.points_within = double(within) / points.size();
}

} // namespace

bool
meshGeometry(const pcl::PolygonMesh& mesh, MeshGeometry& out)
{
  out = MeshGeometry();
  const auto& blob = mesh.cloud;
  const pcl::PCLPointField* field[3] = {nullptr, nullptr, nullptr};
  const char* names[3] = {"x", "y", "z"};
  for (const auto& f : blob.fields)
    for (int a = 0; a < 3; ++a)
      if (f.name == names[a])
        field[a] = &f;
  for (int a = 0; a < 3; ++a) {
    if (!field[a])
      return false;
    const std::uint8_t type = field[a]->datatype;
    const std::size_t size = type == pcl::PCLPointField::FLOAT64 ? 8 : 4;
    if ((type != pcl::PCLPointField::FLOAT32 && type != pcl::PCLPointField::FLOAT64) ||
        field[a]->offset + size > blob.point_step)
      return false;
  }
  const std::size_t n = std::size_t(blob.width) * blob.height;
  if (n > 0 && (blob.point_step == 0 || blob.data.size() < n * blob.point_step))
    return false;
  for (std::size_t r = 0; r < n; ++r) {
    Eigen::Vector3d p;
    for (int a = 0; a < 3; ++a) {
      const std::uint8_t* at =
          blob.data.data() + r * blob.point_step + field[a]->offset;
      if (field[a]->datatype == pcl::PCLPointField::FLOAT64) {
        double v;
        std::memcpy(&v, at, sizeof v);
        p[a] = v;
      } else {
        float v;
        std::memcpy(&v, at, sizeof v);
        p[a] = v;
      }
    }
    if (!p.allFinite())
      return false;
    out.vertices.push_back(p);
  }
  for (const auto& poly : mesh.polygons) {
    std::vector<std::uint32_t> f;
    for (const auto v : poly.vertices) {
      if (v < 0 || static_cast<std::size_t>(v) >= n)
        return false;
      f.push_back(static_cast<std::uint32_t>(v));
    }
    if (f.size() >= 3)
      out.faces.push_back(std::move(f));
  }
  return true;
}

MeshMetrics
meshMetrics(const MeshGeometry& mesh,
            const Shape* shape,
            const std::vector<Eigen::Vector3d>& points,
            double near)
{
  MeshMetrics out;
  topology(mesh, out);
  if (shape)
    edgeAngles(mesh, *shape, out);
  quadShape(mesh, out);
  distances(mesh, shape, points, near, out);
  return out;
}

} // namespace synth
} // namespace locus
