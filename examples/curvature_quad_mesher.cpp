// locus::CurvatureQuadMesher: a quad-dominant mesh whose edges follow the lines
// of curvature, as a pcl::SurfaceReconstruction.
// Usage: example_curvature_quad_mesher IN [OUT.ply]
#include "example_io.h"

#include <locus/surface/curvature_quad_mesher.h>

#include <pcl/PolygonMesh.h>
#include <pcl/io/ply_io.h>

#include <cstdio>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN [OUT.ply]"))
    return 2;
  locus_example::Cloud::Ptr cloud;
  if (!locus_example::readCloud(argv[1], cloud))
    return 1;

  // No lines given: the mesher traces them itself, at a constant spacing.
  locus::CurvatureQuadMesher<pcl::PointNormal> mesher;
  mesher.setInputCloud(cloud);
  pcl::PolygonMesh mesh;
  mesher.reconstruct(mesh);
  const locus::CurvatureQuadMesherReport& r = mesher.getReport();
  if (!r.success) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], r.message.c_str());
    return 1;
  }
  if (mesh.polygons.empty()) { // success, but the lines do not cross
    std::fprintf(stderr, "error: %s: no face (%zu lines)\n", argv[1], r.lines);
    return 1;
  }
  std::printf("%s: %zu lines, %zu vertices, %zu faces (%.0f%% quads), %zu boundary "
              "loops, Euler characteristic %ld, %.2f s\n",
              argv[1],
              r.lines,
              r.vertices,
              r.output_faces,
              100.0 * r.quad_ratio,
              r.boundary_loops,
              r.euler_characteristic,
              r.seconds);
  if (argc == 3 && pcl::io::savePLYFile(argv[2], mesh) < 0) {
    std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
    return 1;
  }
  return 0;
}
