/// Test shapes from triangle meshes (mesh_shape.h).
///
/// Closest points: a k-d tree over the triangles' centroids. The nearest
/// centroid's triangle gives an upper bound d on the distance; any triangle
/// nearer than d has its centroid within d + R of the query (R the largest
/// centroid-to-corner distance), so testing those is exact. Edge distances
/// work the same way over the edges' midpoints.
#include <locus/io/cloud_io.h>
#include <locus/synth/mesh_shape.h>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <stdexcept>

namespace locus {
namespace synth {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

bool
fail(std::string* error, const std::string& why)
{
  if (error)
    *error = why;
  return false;
}

/// The closest point of triangle abc to p (Ericson, Real-Time Collision
/// Detection, 5.1.5: the Voronoi regions of the corners, edges and face).
Eigen::Vector3d
closestOnTriangle(const Eigen::Vector3d& p,
                  const Eigen::Vector3d& a,
                  const Eigen::Vector3d& b,
                  const Eigen::Vector3d& c)
{
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0)
    return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3)
    return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0)
    return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6)
    return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0)
    return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0))
    return a; // degenerate: its neighbours' corners are tested too
  return a + ab * (vb / denom) + ac * (vc / denom);
}

double
segmentDistance(const Eigen::Vector3d& p,
                const Eigen::Vector3d& a,
                const Eigen::Vector3d& b)
{
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

pcl::PointXYZ
toPoint(const Eigen::Vector3d& p)
{
  pcl::PointXYZ q;
  q.getVector3fMap() = p.cast<float>();
  return q;
}

/// Nearest item by an exact distance, over a k-d tree of item centres with
/// the largest centre-to-item radius (the search of the file comment).
class CentreIndex
{
public:
  void build(const std::vector<Eigen::Vector3d>& centres, double radius)
  {
    radius_ = radius;
    auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& c : centres)
      cloud->push_back(toPoint(c));
    if (!cloud->empty())
      tree_.setInputCloud(cloud);
    size_ = centres.size();
  }

  /// The item minimising `distance` and that distance (index size_ when empty).
  template <typename Distance>
  std::pair<std::size_t, double> nearest(const Eigen::Vector3d& p,
                                         Distance distance) const
  {
    if (size_ == 0)
      return {size_, std::numeric_limits<double>::infinity()};
    pcl::Indices idx;
    std::vector<float> d2;
    tree_.nearestKSearch(toPoint(p), 1, idx, d2);
    std::size_t best = static_cast<std::size_t>(idx[0]);
    double best_d = distance(best);
    // The centres are floats: a small margin keeps the search exact.
    const double r = best_d + radius_ + 1e-6 * (1.0 + p.norm() + radius_);
    tree_.radiusSearch(toPoint(p), r, idx, d2);
    for (const auto i : idx) {
      const auto k = static_cast<std::size_t>(i);
      const double d = distance(k);
      if (d < best_d || (d == best_d && k < best)) {
        best_d = d;
        best = k;
      }
    }
    return {best, best_d};
  }

private:
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
  double radius_{0.0};
  std::size_t size_{0};
};

/// Union-find over the faces, for the smooth patches.
std::size_t
root(std::vector<std::size_t>& parent, std::size_t i)
{
  while (parent[i] != i)
    i = parent[i] = parent[parent[i]];
  return i;
}

} // namespace

struct MeshShape::Faces
{
  CentreIndex index;
};

class MeshShape::Segments
{
public:
  Segments(const TriangleMesh& mesh,
           const std::vector<std::array<std::uint32_t, 2>>& edges) :
      mesh_(mesh), edges_(edges)
  {
    std::vector<Eigen::Vector3d> mid;
    double radius = 0.0;
    for (const auto& e : edges) {
      const Eigen::Vector3d& a = mesh.vertices[e[0]];
      const Eigen::Vector3d& b = mesh.vertices[e[1]];
      mid.push_back(0.5 * (a + b));
      radius = std::max(radius, 0.5 * (b - a).norm());
    }
    index_.build(mid, radius);
  }

  double distance(const Eigen::Vector3d& p) const { return nearest(p).second; }

  /// The nearest edge's index (the set's size when it is empty) and distance.
  std::pair<std::size_t, double> nearest(const Eigen::Vector3d& p) const
  {
    return index_.nearest(p, [&](std::size_t k) {
      return segmentDistance(
          p, mesh_.vertices[edges_[k][0]], mesh_.vertices[edges_[k][1]]);
    });
  }

private:
  const TriangleMesh& mesh_;
  const std::vector<std::array<std::uint32_t, 2>>& edges_;
  CentreIndex index_;
};

bool
triangulate(const std::vector<Eigen::Vector3d>& vertices,
            const std::vector<pcl::Vertices>& polygons,
            TriangleMesh& mesh,
            std::string* error)
{
  mesh = TriangleMesh();
  mesh.vertices = vertices;
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& v = polygons[f].vertices;
    if (v.size() < 3)
      return fail(error, "face " + std::to_string(f) + " has fewer than 3 corners");
    std::vector<std::uint32_t> corners;
    for (const auto i : v) {
      if (i < 0 || static_cast<std::size_t>(i) >= vertices.size())
        return fail(error,
                    "face " + std::to_string(f) + " refers to vertex " +
                        std::to_string(i) + " of " + std::to_string(vertices.size()));
      corners.push_back(static_cast<std::uint32_t>(i));
    }
    for (std::size_t k = 1; k + 1 < corners.size(); ++k)
      mesh.faces.push_back({corners[0], corners[k], corners[k + 1]});
  }
  if (mesh.faces.empty())
    return fail(error, "no faces");
  return true;
}

MeshShape::MeshShape(TriangleMesh mesh,
                     const MeshShapeOptions& options,
                     std::string source) :
    mesh_(std::move(mesh)), options_(options), source_(std::move(source))
{
  std::vector<Eigen::Vector3d> centroids;
  double radius = 0.0;
  for (const auto& f : mesh_.faces) {
    const Eigen::Vector3d &a = mesh_.vertices[f[0]], &b = mesh_.vertices[f[1]],
                          &c = mesh_.vertices[f[2]];
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double area = 0.5 * cross.norm();
    normals_.push_back(area > 0 ? Eigen::Vector3d(cross.normalized())
                                : Eigen::Vector3d::Constant(kNaN));
    total_area_ += area;
    cumulative_.push_back(total_area_);
    const Eigen::Vector3d centre = (a + b + c) / 3.0;
    centroids.push_back(centre);
    for (const auto* v : {&a, &b, &c}) {
      radius = std::max(radius, (*v - centre).norm());
      box_.extend(*v);
    }
  }
  faces_index_ = std::make_unique<Faces>();
  faces_index_->index.build(centroids, radius);
  findEdges(options.crease_angle);
  sharp_index_ = std::make_unique<Segments>(mesh_, sharp_);
  boundary_index_ = std::make_unique<Segments>(mesh_, boundary_);
}

MeshShape::~MeshShape() = default;

/// The sharp and boundary edges and the smooth patches.
void
MeshShape::findEdges(double crease_angle)
{
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::size_t>>
      edge_faces;
  for (std::size_t f = 0; f < mesh_.faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = mesh_.faces[f][k], b = mesh_.faces[f][(k + 1) % 3];
      if (a > b)
        std::swap(a, b);
      if (a != b)
        edge_faces[{a, b}].push_back(f);
    }
  const double cos_limit = std::cos(crease_angle * kPi / 180.0);
  std::vector<std::size_t> parent(mesh_.faces.size());
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  for (const auto& [edge, faces] : edge_faces) {
    const std::array<std::uint32_t, 2> e{edge.first, edge.second};
    if (faces.size() == 1) {
      boundary_.push_back(e);
      continue;
    }
    const bool smooth =
        faces.size() == 2 && normals_[faces[0]].dot(normals_[faces[1]]) >= cos_limit;
    if (!smooth) {
      sharp_.push_back(e);
      const double c =
          faces.size() == 2 ? normals_[faces[0]].dot(normals_[faces[1]]) : -1.0;
      sharp_angle_.push_back(std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi);
      continue;
    }
    parent[root(parent, faces[0])] = root(parent, faces[1]);
  }
  std::map<std::size_t, int> ids;
  patch_.resize(mesh_.faces.size());
  for (std::size_t f = 0; f < mesh_.faces.size(); ++f) {
    const std::size_t r = root(parent, f);
    const auto it = ids.emplace(r, static_cast<int>(ids.size())).first;
    patch_[f] = it->second;
  }
  patch_count_ = ids.size();
}

std::map<std::string, double>
MeshShape::parameters() const
{
  return {{"crease_angle", options_.crease_angle}, {"band", options_.band}};
}

SurfacePoint
MeshShape::at(const Eigen::Vector3d& p, std::size_t face) const
{
  SurfacePoint sp;
  sp.position = p;
  sp.normal = normals_[face];
  sp.k1 = sp.k2 = kNaN;
  sp.d1.setConstant(kNaN);
  sp.d2.setConstant(kNaN);
  sp.patch = patch_[face];
  if (options_.band > 0) {
    sp.near_edge = sharpEdgeDistance(p) < options_.band;
    sp.boundary = boundary_index_->distance(p) < options_.band;
  }
  return sp;
}

SurfacePoint
MeshShape::sample(Random& rng) const
{
  const double u = rng.uniform() * total_area_;
  auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), u);
  if (it == cumulative_.end())
    --it;
  const auto face = static_cast<std::size_t>(it - cumulative_.begin());
  const auto& f = mesh_.faces[face];
  // Uniform in the triangle: sqrt of one uniform for the distance from a.
  const double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
  const Eigen::Vector3d p = (1.0 - r1) * mesh_.vertices[f[0]] +
                            r1 * (1.0 - r2) * mesh_.vertices[f[1]] +
                            r1 * r2 * mesh_.vertices[f[2]];
  return at(p, face);
}

SurfacePoint
MeshShape::closestPoint(const Eigen::Vector3d& p) const
{
  const auto closest = [&](std::size_t t) {
    const auto& f = mesh_.faces[t];
    return closestOnTriangle(
        p, mesh_.vertices[f[0]], mesh_.vertices[f[1]], mesh_.vertices[f[2]]);
  };
  const auto [face, d] = faces_index_->index.nearest(
      p, [&](std::size_t t) { return (closest(t) - p).norm(); });
  (void)d;
  return at(closest(face), face);
}

double
MeshShape::sharpEdgeDistance(const Eigen::Vector3d& p) const
{
  return sharp_index_->distance(p);
}

double
MeshShape::sharpEdgeAngle(const Eigen::Vector3d& p) const
{
  const std::size_t edge = sharp_index_->nearest(p).first;
  return edge < sharp_angle_.size() ? sharp_angle_[edge] : kNaN;
}

double
MeshShape::boundaryDistance(const Eigen::Vector3d& p) const
{
  return boundary_index_->distance(p);
}

SynthCloud
generateMeshCloud(const MeshShape& shape,
                  const GeneratorOptions& options,
                  double band_h)
{
  if (!(band_h > 0.0) || !std::isfinite(band_h))
    throw std::invalid_argument("[locus::synth::generateMeshCloud] band_h must be > 0");
  SynthCloud cloud = generate(shape, options);
  MeshShapeOptions banded = shape.options();
  banded.band = band_h * cloud.spacing;
  if (!(banded.band > 0.0))
    return cloud; // no spacing (too few points): nothing flagged
  const auto flagged = makeMeshShape(shape.mesh(), banded, shape.source());
  cloud.parameters = flagged->parameters();
  for (SynthPoint& p : cloud.points)
    if (!p.outlier) {
      p.truth.near_edge = flagged->sharpEdgeDistance(p.truth.position) < banded.band;
      p.truth.boundary = flagged->boundaryDistance(p.truth.position) < banded.band;
    }
  return cloud;
}

bool
validate(const MeshShapeOptions& options, std::string* error)
{
  if (!(options.crease_angle > 0.0 && options.crease_angle < 180.0))
    return fail(error,
                "crease_angle = " + std::to_string(options.crease_angle) +
                    ": must be in (0, 180) degrees");
  if (!(options.band >= 0.0) || !std::isfinite(options.band))
    return fail(error,
                "band = " + std::to_string(options.band) + ": must be finite and >= 0");
  return true;
}

std::shared_ptr<MeshShape>
makeMeshShape(const TriangleMesh& mesh,
              const MeshShapeOptions& options,
              const std::string& source,
              std::string* error)
{
  if (!validate(options, error))
    return nullptr;
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) {
      fail(error, "the mesh has a vertex that is not finite");
      return nullptr;
    }
  TriangleMesh kept; // faces of positive area only
  kept.vertices = mesh.vertices;
  for (const auto& f : mesh.faces) {
    bool in_range = true;
    for (const auto i : f)
      in_range = in_range && i < mesh.vertices.size();
    if (!in_range) {
      fail(error, "a face refers to a vertex out of range");
      return nullptr;
    }
    const Eigen::Vector3d cross = (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                                      .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    if (cross.norm() > 0.0)
      kept.faces.push_back(f);
  }
  if (kept.faces.empty()) {
    fail(error, "the mesh has no face of positive area");
    return nullptr;
  }
  return std::make_shared<MeshShape>(std::move(kept), options, source);
}

std::shared_ptr<MeshShape>
readMeshShape(const std::string& path,
              const MeshShapeOptions& options,
              std::string* error)
{
  io::ReadOptions read;
  read.shift_mode = io::ShiftMode::None;
  io::CloudData data;
  std::string why;
  if (!io::readCloud(path, data, read, &why)) {
    fail(error, why);
    return nullptr;
  }
  std::vector<Eigen::Vector3d> vertices;
  for (const auto& p : *data.cloud)
    vertices.push_back(p.getVector3fMap().cast<double>());
  TriangleMesh mesh;
  if (!triangulate(vertices, data.faces, mesh, &why)) {
    fail(error, path + ": " + why);
    return nullptr;
  }
  auto shape = makeMeshShape(mesh, options, path, &why);
  if (!shape)
    fail(error, path + ": " + why);
  return shape;
}

} // namespace synth
} // namespace locus
