# Tests of the surface module, one file per class (test_<class>.cpp), with the
# shared helpers of test/support (locus_test_support).
find_package(Qhull REQUIRED)
locus_add_test(test_surface_cells SOURCES test_surface_cells.cpp
               DEPENDS locus::surface locus::synth locus_test_support Qhull::qhull_r
               LABELS surface)
locus_add_test(test_curvature_line_tracer SOURCES test_curvature_line_tracer.cpp
               DEPENDS locus::surface locus::filters locus::synth locus_test_support
               LABELS surface)
locus_add_test(test_pipeline SOURCES test_pipeline.cpp
               DEPENDS locus::surface locus::filters locus::synth locus_test_support
               LABELS surface)
locus_add_test(test_curvature_quad_mesher SOURCES test_curvature_quad_mesher.cpp
               DEPENDS locus::surface locus::filters locus::synth locus::io
                       locus_test_support
               LABELS surface)
