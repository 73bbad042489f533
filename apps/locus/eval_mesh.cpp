// locus eval on a mesh file (.ply, .obj, .vtk with faces): QUALITY.md's mesh
// metrics against the truth of 'locus synth'.
#include "app.h"

#include <locus/io/cloud_io.h>
#include <locus/synth/ground_truth_io.h>
#include <locus/synth/mesh_metrics.h>

#include <cmath>
#include <cstdio>

namespace locus {
namespace app {

bool
evaluateMeshFile(const std::string& path,
                 const synth::GroundTruth& gt,
                 const Eigen::Vector3d& shift,
                 nlohmann::json& report)
{
  pcl::PolygonMesh mesh;
  std::string err;
  if (!io::readMesh(path, mesh, &err)) {
    // A file with no faces is not a mesh (a cloud or lines); any other
    // failure is the file's.
    if (err.find("no polygon mesh") == std::string::npos)
      throw Error(err);
    return false;
  }
  synth::MeshGeometry geometry;
  if (!synth::meshGeometry(mesh, geometry))
    throw Error(path + ": the mesh has non-finite coordinates or bad faces");
  for (auto& v : geometry.vertices)
    v -= shift;
  // The clean samples: the data points the mesh should be near.
  std::vector<Eigen::Vector3d> points;
  for (std::size_t i = 0; i < gt.truth.size(); ++i)
    if (!(i < gt.outlier.size() && gt.outlier[i]) && gt.truth[i].position.allFinite())
      points.push_back(gt.truth[i].position);
  const synth::MeshMetrics m =
      synth::meshMetrics(geometry, gt.shape.get(), points, 2.0 * gt.spacing);
  const double diag = gt.diagonal > 0.0 ? gt.diagonal : 1.0;
  std::printf("| metric | value |\n|---|---|\n");
  std::printf(
      "| vertices / edges / faces | %zu / %zu / %zu |\n", m.vertices, m.edges, m.faces);
  std::printf("| faces of degree 3 / 4 / 5 / more | %zu / %zu / %zu / %zu |\n",
              m.faces_by_degree[0],
              m.faces_by_degree[1],
              m.faces_by_degree[2],
              m.faces_by_degree[3]);
  std::printf("| quad ratio | %.4f |\n", m.quad_ratio);
  std::printf("| irregular / interior vertices | %zu / %zu |\n",
              m.irregular_vertices,
              m.interior_vertices);
  std::printf("| boundary / non-manifold / misoriented edges | %zu / %zu / %zu |\n",
              m.boundary_edges,
              m.non_manifold_edges,
              m.misoriented_edges);
  std::printf("| Euler characteristic | %ld |\n", m.euler_characteristic);
  if (m.edges_scored > 0)
    std::printf("| edge deviation from the principal directions, mean / p95 (deg; "
                "%zu edges) | %.3f / %.3f |\n",
                m.edges_scored,
                m.edge_angle_mean,
                m.edge_angle_p95);
  else
    std::printf("| edge deviation from the principal directions | n/a (no edge "
                "where the truth has a principal direction) |\n");
  std::printf("| RMS / max distance to the surface (over the diagonal) | %.3g / %.3g "
              "|\n",
              m.rms_distance / diag,
              m.max_distance / diag);
  std::printf("| samples to the mesh: max (over the diagonal) / share within 2 h | "
              "%.3g / %.4f |\n",
              m.points_max_distance / diag,
              m.points_within);
  std::printf("| scaled Jacobian min / mean | %.3f / %.3f |\n",
              m.jacobian_min,
              m.jacobian_mean);
  std::printf("| quad planarity mean / max | %.4f / %.4f |\n",
              m.planarity_mean,
              m.planarity_max);
  report["mesh"] = {
      {"vertices", m.vertices},
      {"edges", m.edges},
      {"faces", m.faces},
      {"faces_by_degree",
       {{"3", m.faces_by_degree[0]},
        {"4", m.faces_by_degree[1]},
        {"5", m.faces_by_degree[2]},
        {"more", m.faces_by_degree[3]}}},
      {"quad_ratio", m.quad_ratio},
      {"irregular_vertices", m.irregular_vertices},
      {"interior_vertices", m.interior_vertices},
      {"boundary_edges", m.boundary_edges},
      {"non_manifold_edges", m.non_manifold_edges},
      {"misoriented_edges", m.misoriented_edges},
      {"euler_characteristic", m.euler_characteristic},
      {"edges_scored", m.edges_scored},
      {"edge_angle_mean_deg",
       m.edges_scored ? nlohmann::json(m.edge_angle_mean) : nlohmann::json(nullptr)},
      {"edge_angle_p95_deg",
       m.edges_scored ? nlohmann::json(m.edge_angle_p95) : nlohmann::json(nullptr)},
      {"rms_distance_over_diagonal", m.rms_distance / diag},
      {"max_distance_over_diagonal", m.max_distance / diag},
      {"samples_max_distance_over_diagonal", m.points_max_distance / diag},
      {"samples_within_2h", m.points_within},
      {"scaled_jacobian_min", m.jacobian_min},
      {"scaled_jacobian_mean", m.jacobian_mean},
      {"planarity_mean", m.planarity_mean},
      {"planarity_max", m.planarity_max}};
  return true;
}

} // namespace app
} // namespace locus
