/// \file mesh_shape.h
/// \brief Test shapes from any triangle mesh: area-uniform samples with the
/// faces' exact normals, sharp edges from the dihedral angles, and the exact
/// distance to the triangles as the truth.
/// \ingroup synth
#pragma once

#include <locus/common/export.h>
#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

#include <pcl/Vertices.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace locus {
namespace synth {

/// \brief A triangle mesh: vertices and faces (indices into `vertices`).
struct TriangleMesh
{
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;
};

/// \brief The triangles of `vertices` and `polygons` (a mesh file's faces):
/// each polygon with n > 3 corners becomes a fan of n - 2 triangles. False,
/// with the reason, for no face, an index out of range, or a face with fewer
/// than 3 corners.
LOCUS_EXPORTS bool triangulate(const std::vector<Eigen::Vector3d>& vertices,
                               const std::vector<pcl::Vertices>& polygons,
                               TriangleMesh& mesh,
                               std::string* error = nullptr);

/// \brief Options of a mesh shape.
struct MeshShapeOptions
{
  /// An edge is sharp when the normals of its two faces differ by more than
  /// this (degrees); boundary and non-manifold edges are never smooth.
  double crease_angle{30.0};
  /// A sample within this distance (absolute units) of a sharp edge is
  /// flagged `near_edge`, of a boundary edge `boundary`; 0 flags none.
  /// `locus synth mesh:FILE` sets it to 2 h of the requested sampling.
  double band{0.0};
};

/// Checks the options: crease_angle in (0, 180), band finite and >= 0; false
/// with the reason.
LOCUS_EXPORTS bool validate(const MeshShapeOptions& options,
                            std::string* error = nullptr);

/// \brief A triangle mesh as a Shape: `sample` draws a triangle by area and a
/// uniform point in it; the truth is the face's unit normal (the file's
/// orientation), `k1 = k2 = NaN` (a piecewise flat mesh stands for a curved
/// surface: its curvature is unknown), `patch` the smooth patch (the faces
/// connected across edges that are not sharp), `near_edge` and `boundary` by
/// the band. `closestPoint` is exact (every triangle that can be nearer is
/// tested), so `distance` is the exact distance to the triangles.
class LOCUS_EXPORTS MeshShape final : public Shape
{
public:
  /// Use makeMeshShape (it checks the mesh and the options).
  MeshShape(TriangleMesh mesh, const MeshShapeOptions& options, std::string source);
  ~MeshShape() override;

  std::string name() const override { return "mesh"; }
  std::map<std::string, double> parameters() const override;
  std::string source() const override { return source_; }
  double area() const override { return total_area_; }
  SurfacePoint sample(Random& rng) const override;
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override;
  Eigen::AlignedBox3d boundingBox() const override { return box_; }

  /// Distance from `p` to the nearest sharp edge (infinity when there is none).
  double sharpEdgeDistance(const Eigen::Vector3d& p) const;
  /// The dihedral angle (degrees between the two faces' normals; 180 for a
  /// non-manifold edge) of the sharp edge nearest `p` (NaN when there is none).
  double sharpEdgeAngle(const Eigen::Vector3d& p) const;
  /// Unit normal of each face (the file's orientation).
  const std::vector<Eigen::Vector3d>& faceNormals() const { return normals_; }
  /// Distance from `p` to the nearest boundary edge (infinity when none).
  double boundaryDistance(const Eigen::Vector3d& p) const;
  const MeshShapeOptions& options() const { return options_; }
  /// Number of sharp edges, of boundary edges, of smooth patches.
  std::size_t sharpEdges() const { return sharp_.size(); }
  std::size_t boundaryEdges() const { return boundary_.size(); }
  std::size_t patches() const { return patch_count_; }
  const TriangleMesh& mesh() const { return mesh_; }

private:
  class Segments; // nearest-segment queries over a set of edges
  SurfacePoint at(const Eigen::Vector3d& p, std::size_t face) const;
  void findEdges(double crease_angle);

  TriangleMesh mesh_;
  MeshShapeOptions options_;
  std::string source_;
  std::vector<Eigen::Vector3d> normals_; ///< per face
  std::vector<double> cumulative_;       ///< cumulative face areas
  std::vector<int> patch_;               ///< per face
  std::size_t patch_count_{0};
  double total_area_{0.0};
  Eigen::AlignedBox3d box_;
  std::vector<std::array<std::uint32_t, 2>> sharp_, boundary_;
  std::vector<double> sharp_angle_; ///< per sharp edge, degrees
  std::unique_ptr<Segments> sharp_index_, boundary_index_;
  struct Faces;
  std::unique_ptr<Faces> faces_index_;
};

/// \brief A mesh shape; nullptr, with the reason, when the mesh has no face
/// of positive area, a vertex is not finite, or an option is out of range
/// (crease_angle in (0, 180), band finite and >= 0). `source` names the file
/// the mesh came from (written to the ground truth's sidecar, so `locus
/// eval` can rebuild the shape).
LOCUS_EXPORTS std::shared_ptr<MeshShape> makeMeshShape(const TriangleMesh& mesh,
                                                       const MeshShapeOptions& options,
                                                       const std::string& source = "",
                                                       std::string* error = nullptr);

/// \brief The mesh shape of a mesh file (`.off`, `.obj`, `.ply` with faces):
/// read with locus::io::readCloud, triangulated. nullptr with the reason on
/// failure.
LOCUS_EXPORTS std::shared_ptr<MeshShape> readMeshShape(const std::string& path,
                                                       const MeshShapeOptions& options,
                                                       std::string* error = nullptr);

/// \brief Samples `shape` with `options` (generate()), then flags the
/// samples within `band_h` spacings of the sampled cloud (its `spacing`) of a
/// sharp edge `near_edge`, of a boundary edge `boundary`: the band follows the
/// sampling, as the near-edge scores of docs/quality.md need. The cloud's
/// parameters say the band used, so readGroundTruth rebuilds the same shape.
/// Throws std::invalid_argument for bad options (as generate()) or band_h <= 0.
LOCUS_EXPORTS SynthCloud generateMeshCloud(const MeshShape& shape,
                                           const GeneratorOptions& options,
                                           double band_h = 2.0);

} // namespace synth
} // namespace locus
