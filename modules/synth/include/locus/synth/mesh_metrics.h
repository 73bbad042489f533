/// \file mesh_metrics.h
/// \brief QUALITY.md's mesh metrics: face degrees, irregular vertices,
/// manifoldness, Euler characteristic, edge deviation from the principal
/// directions, distance to the true surface (or to the scan), scaled
/// Jacobian and planarity. Shared by `locus eval` and the mesh benchmark.
#pragma once

#include <locus/common/export.h>
#include <locus/synth/shapes.h>

#include <pcl/PolygonMesh.h>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace locus {
namespace synth {

/// A polygon mesh on plain arrays.
struct MeshGeometry
{
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<std::uint32_t>> faces;
};

/// The vertices (x, y, z of the blob) and faces of `mesh`; false when a face
/// refers to a vertex that does not exist or a coordinate is not finite.
LOCUS_EXPORTS bool meshGeometry(const pcl::PolygonMesh& mesh, MeshGeometry& out);

/// What meshMetrics() measures. Angles in degrees; distances absolute.
struct MeshMetrics
{
  std::size_t vertices{0}; ///< referenced by a face
  std::size_t edges{0};
  std::size_t faces{0};
  std::array<std::size_t, 4> faces_by_degree{0, 0, 0, 0}; ///< 3, 4, 5, more
  double quad_ratio{0.0};
  std::size_t interior_vertices{0};  ///< on no boundary edge
  std::size_t irregular_vertices{0}; ///< interior, valence != 4
  std::size_t boundary_edges{0};     ///< used by one face
  std::size_t non_manifold_edges{0}; ///< used by more than two faces
  /// Used by two faces in the same direction (the faces disagree in
  /// orientation; a consistently oriented manifold mesh has none).
  std::size_t misoriented_edges{0};
  long euler_characteristic{0}; ///< V - E + F
  /// Angle between each edge, projected into the true tangent plane at its
  /// midpoint's closest point, and the nearer true principal direction (edges
  /// where the truth is nearly umbilic skipped); needs a shape.
  double edge_angle_mean{0.0}, edge_angle_p95{0.0};
  std::size_t edges_scored{0};
  /// Vertices to the surface (the shape, else the nearest reference point).
  double rms_distance{0.0}, max_distance{0.0};
  /// Reference points to the mesh (the nearest face among those around their
  /// nearest vertices): the largest, and the share within `near`.
  double points_max_distance{0.0}, points_within{0.0};
  std::size_t quads{0}; ///< faces the two quad measures below are over
  /// Per quad, the smallest `sin` of its corner angles with the sign of the
  /// corner's turn against the face normal (1 for a rectangle).
  double jacobian_min{0.0}, jacobian_mean{0.0};
  /// Per quad, the distance between its diagonals over its mean edge length
  /// (0 for a planar quad).
  double planarity_mean{0.0}, planarity_max{0.0};
};

/// \brief The metrics of `mesh` against `shape` (may be null: no edge angles,
/// distances to `points` instead) and the reference `points` (the data or the
/// clean samples), with `near` the distance of `points_within`.
LOCUS_EXPORTS MeshMetrics meshMetrics(const MeshGeometry& mesh,
                                      const Shape* shape,
                                      const std::vector<Eigen::Vector3d>& points,
                                      double near);

} // namespace synth
} // namespace locus
