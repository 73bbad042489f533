# The surface module: stages that return lines or meshes (SurfaceCells, the
# restricted Voronoi cells and segment registry; later CurvatureLineTracer and
# CurvatureQuadMesher). Headers under include/locus/surface/, sources under
# src/, tests under test/surface/ (docs/architecture.md, "Adding a stage").
set(LOCUS_SURFACE_SOURCES src/surface_cells.cpp src/curvature_line_tracer.cpp
                           src/curvature_quad_mesher.cpp
                           src/pipeline.cpp)
locus_add_module(surface
  SOURCES ${LOCUS_SURFACE_SOURCES}
  DEPENDS locus::features locus::filters)
