find_package(GTest REQUIRED)
include(GoogleTest)

locus_add_test(test_point_types SOURCES common/test_point_types.cpp
               DEPENDS locus::common LABELS common)
locus_add_test(test_io SOURCES io/test_io.cpp DEPENDS locus::io LABELS io)
locus_add_test(test_synth SOURCES synth/test_shapes.cpp synth/test_generator.cpp
               synth/test_metrics.cpp synth/test_ground_truth_io.cpp DEPENDS locus::synth LABELS synth)

locus_add_test(test_normal_orientation SOURCES features/test_normal_orientation.cpp
               DEPENDS locus::features locus::synth locus::io LABELS features)
locus_add_test(test_robust_curvature_estimation
               SOURCES features/test_robust_curvature_estimation.cpp
               DEPENDS locus::features locus::synth LABELS features)
locus_add_test(test_principal_direction_field
               SOURCES features/test_principal_direction_field.cpp
               DEPENDS locus::features locus::synth LABELS features)

add_subdirectory(filters)
add_subdirectory(surface)

if(LOCUS_BUILD_APPS)
  add_subdirectory(apps)
endif()
add_subdirectory(consumer)

