// locus::SurfaceCells: the cells of the data points restricted to the surface,
// a registry of flow segments per cell and proximity queries by walking cells.
// Usage: example_surface_cells IN
#include "example_io.h"

#include <locus/features/curvature_model_estimation.h>
#include <locus/surface/surface_cells.h>

#include <cstdio>
#include <vector>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN"))
    return 2;
  locus_example::Cloud::Ptr cloud;
  if (!locus_example::readCloud(argv[1], cloud))
    return 1;

  // The cells take their normals from a curvature model (the corrected normals).
  const locus::CurvatureModelResult estimate =
      locus::estimateCurvatureModel(cloud, locus::RobustCurvatureOptions(), 0);
  if (!estimate.model) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], estimate.message.c_str());
    return 1;
  }
  locus::SurfaceCells cells;
  if (!cells.compute(*cloud, *estimate.model)) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], cells.getReport().message.c_str());
    return 1;
  }
  const locus::SurfaceCellsReport& r = cells.getReport();
  std::printf("%s: %zu cells (%zu open on a side), %.1f vertices and %.1f neighbours "
              "per cell, %.0f bytes per point, %.2f s\n",
              argv[1],
              r.cells,
              r.boundary_cells,
              r.mean_vertices,
              r.mean_neighbours,
              r.bytes_per_point,
              r.seconds);

  // A segment from the first cell's site to its first neighbour's, registered
  // in family 0, then found again from the neighbour's site.
  std::uint32_t a = 0;
  while (a < cells.size() && (!cells.valid(a) || cells.neighbours(a).empty()))
    ++a;
  if (a == cells.size()) {
    std::fprintf(stderr, "error: %s: no cell has a neighbour\n", argv[1]);
    return 1;
  }
  const std::uint32_t b = cells.neighbours(a)[0];
  const std::size_t pieces =
      cells.addSegment(0, 0, 0.f, 1.f, cells.site(a), cells.site(b), a);
  std::vector<locus::SegmentHit> near;
  cells.findNear(0, cells.site(b), 0.5 * cells.circumradius(b), b, near);
  std::printf("segment %u -> %u: %zu pieces registered, %zu found near site %u (cell "
              "of site %u's position: %u)\n",
              a,
              b,
              pieces,
              near.size(),
              b,
              b,
              cells.locate(cells.site(b), a));
  return 0;
}
