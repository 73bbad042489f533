find_package(GTest REQUIRED)
include(GoogleTest)

# The helpers the tests share (support/locus_test_support.h).
add_library(locus_test_support STATIC support/locus_test_support.cpp)
target_include_directories(locus_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(locus_test_support PUBLIC locus::features locus::synth GTest::gtest)
locus_set_warnings(locus_test_support)

locus_add_test(test_point_types SOURCES common/test_point_types.cpp common/test_stage_common.cpp
               common/test_fast_kd_tree.cpp common/test_lbfgs.cpp
               DEPENDS locus::common LABELS common)
locus_add_test(test_io SOURCES io/test_io.cpp io/test_formats.cpp io/test_polyline_io.cpp
               DEPENDS locus::io dxflib::dxflib VTK::IOLegacy VTK::CommonDataModel
               LABELS io)
locus_add_test(test_synth SOURCES synth/test_shapes.cpp synth/test_generator.cpp
               synth/test_metrics.cpp synth/test_ground_truth_io.cpp synth/test_mesh_shape.cpp
               DEPENDS locus::synth LABELS synth)

locus_add_test(test_normal_orientation SOURCES features/test_normal_orientation.cpp
               DEPENDS locus::features locus::synth locus::io locus_test_support
               LABELS features)
locus_add_test(test_robust_curvature_estimation
               SOURCES features/test_robust_curvature_estimation.cpp
               DEPENDS locus::features locus::synth locus_test_support LABELS features)
locus_add_test(test_scale_selection
               SOURCES features/test_scale_selection.cpp
               DEPENDS locus::features locus::synth locus_test_support LABELS features)
locus_add_test(test_first_order_tensor
               SOURCES features/test_first_order_tensor.cpp
               DEPENDS locus::features locus::synth locus_test_support LABELS features)
locus_add_test(test_umbilic_significance
               SOURCES features/test_umbilic_significance.cpp
               DEPENDS locus::features locus::synth locus_test_support LABELS features)
locus_add_test(test_principal_direction_field
               SOURCES features/test_principal_direction_field.cpp
               DEPENDS locus::features locus::synth locus_test_support LABELS features)

add_subdirectory(filters)
add_subdirectory(surface)
add_subdirectory(render)

if(LOCUS_BUILD_APPS)
  add_subdirectory(apps)
endif()
add_subdirectory(consumer)


# Reliability (issue 27): the bad-input matrix over every class, determinism.
locus_add_test(test_reliability SOURCES reliability/test_bad_input_matrix.cpp
               reliability/test_fuzz_corpus.cpp reliability/test_determinism.cpp
               fuzz/fuzz_read.cpp fuzz/fuzz_stage_chain.cpp
               DEPENDS locus::surface locus::features locus::filters locus::synth
                       locus::io locus_test_support
               LABELS reliability)
