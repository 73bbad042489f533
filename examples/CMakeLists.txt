# One short program per public class (README.md). With the tests, each one runs
# on the bundled kitten scan (5,210 points with normals; label `examples`), and
# every one must refuse a missing and a malformed input with one line.
set(LOCUS_EXAMPLES
    normal_orientation
    robust_curvature_estimation
    irls_outlier_removal
    normal_driven_denoising
    principal_direction_field
    surface_cells
    curvature_line_tracer
    curvature_quad_mesher
    pipeline
    render)
# What each example writes in the tests (none: it only prints).
set(LOCUS_EXAMPLE_OUTPUT_normal_orientation oriented.pcd)
set(LOCUS_EXAMPLE_OUTPUT_robust_curvature_estimation curvature.pcd)
set(LOCUS_EXAMPLE_OUTPUT_irls_outlier_removal clean.pcd)
set(LOCUS_EXAMPLE_OUTPUT_normal_driven_denoising denoised.pcd)
set(LOCUS_EXAMPLE_OUTPUT_principal_direction_field field.pcd)
set(LOCUS_EXAMPLE_OUTPUT_surface_cells "")
set(LOCUS_EXAMPLE_OUTPUT_curvature_line_tracer lines.vtk)
set(LOCUS_EXAMPLE_OUTPUT_curvature_quad_mesher mesh.ply)
set(LOCUS_EXAMPLE_OUTPUT_pipeline cleaned.pcd)
set(LOCUS_EXAMPLE_OUTPUT_render mean_curvature.png)

foreach(name IN LISTS LOCUS_EXAMPLES)
  add_executable(example_${name} ${name}.cpp)
  target_link_libraries(example_${name} PRIVATE locus::locus)
  set_target_properties(example_${name} PROPERTIES
                        RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/examples")
  locus_set_warnings(example_${name})
endforeach()

if(LOCUS_BUILD_TESTS)
  # This folder is added before the top level enables testing.
  enable_testing()
  set(out "${CMAKE_CURRENT_BINARY_DIR}/out")
  file(MAKE_DIRECTORY "${out}")
  foreach(name IN LISTS LOCUS_EXAMPLES)
    set(args "${PROJECT_SOURCE_DIR}/data/kitten.xyz")
    if(LOCUS_EXAMPLE_OUTPUT_${name})
      list(APPEND args "${out}/${LOCUS_EXAMPLE_OUTPUT_${name}}")
    endif()
    add_test(NAME example_${name} COMMAND example_${name} ${args})
    set_tests_properties(example_${name} PROPERTIES LABELS examples TIMEOUT 120)
  endforeach()
  string(REPLACE ";" "," names "${LOCUS_EXAMPLES}")
  add_test(NAME examples_bad_input
           COMMAND "${CMAKE_COMMAND}" "-DDIR=${PROJECT_BINARY_DIR}/examples"
                   "-DNAMES=${names}" "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/bad"
                   -P "${CMAKE_CURRENT_SOURCE_DIR}/bad_input.cmake")
  set_tests_properties(examples_bad_input PROPERTIES LABELS examples TIMEOUT 60)
endif()
