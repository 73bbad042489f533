find_package(GTest REQUIRED)
include(GoogleTest)

locus_add_test(test_point_types SOURCES common/test_point_types.cpp
               DEPENDS locus::common LABELS common)
locus_add_test(test_io SOURCES io/test_io.cpp DEPENDS locus::io LABELS io)
locus_add_test(test_synth SOURCES synth/test_shapes.cpp synth/test_generator.cpp
               synth/test_metrics.cpp synth/test_ground_truth_io.cpp DEPENDS locus::synth LABELS synth)

if(TARGET locus_features AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/features/test_normal_orientation.cpp")
  locus_add_test(test_normal_orientation SOURCES features/test_normal_orientation.cpp
                 DEPENDS locus::features locus::synth locus::io LABELS features)
endif()

if(LOCUS_BUILD_APPS)
  add_subdirectory(apps)
endif()
add_subdirectory(consumer)

