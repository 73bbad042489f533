/// \file mesh_route.h
/// \brief The route people take today to lines of curvature on a point cloud,
/// shared by the line benchmarks (line_mesh_route, line_network): mesh the
/// cloud (PCL Poisson at a depth, or PCL greedy projection), estimate
/// principal curvatures and directions per mesh vertex by quadric fitting over
/// its k-ring in libigl's style (igl::principal_curvature, written here with
/// Eigen), then trace streamlines of the d1 and d2 fields face to face over
/// the triangles.
#pragma once

#include <locus/synth/shapes.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace locus_bench {

/// How the mesh route runs.
struct MeshRouteOptions
{
  int depth{6};            ///< Poisson depth; 0: greedy projection triangulation
  int rings{2};            ///< k-ring of the quadric fit
  double radius{0.0};      ///< > 0: a ball of this radius (in h) instead of rings
  int threads{2};          ///< Poisson's threads
  double max_turn{45.0};   ///< degrees between faces before a streamline stops
  double max_length{10.0}; ///< per line, in bounding-box diagonals
};

/// One streamline: the face crossings, one direction per segment, its stops.
struct MeshRouteLine
{
  int family{0};
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> tangents; ///< tangents[i]: segment i -> i + 1
  bool closed{false};
  std::string start, end; ///< stop reasons of the two ends
};

/// What one run produced, with its timings.
struct MeshRoute
{
  std::size_t vertices{0}, faces{0};
  double mesh_s{0.0}, curvature_s{0.0}, trace_s{0.0};
  std::vector<MeshRouteLine> lines;
};

/// Meshes `cloud` (positions and oriented normals), estimates curvature, and
/// traces both families from the face nearest each seed. `diagnose`, when
/// given, prints per-vertex curvature errors against it on stderr. An empty
/// mesh gives `faces == 0` and no lines.
MeshRoute runMeshRoute(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
                       const std::vector<Eigen::Vector3d>& seeds,
                       const MeshRouteOptions& options,
                       double h,
                       double diag,
                       const locus::synth::Shape* diagnose = nullptr);

/// "Poisson depth D" or "greedy projection".
std::string meshRouteName(int depth);

} // namespace locus_bench
