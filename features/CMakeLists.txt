set(LOCUS_FEATURES_SOURCES src/normal_orientation.cpp src/robust_curvature_core.cpp
    src/robust_curvature_options.cpp src/robust_curvature_estimation.cpp
    src/curvature_model_estimation.cpp src/principal_direction_field.cpp
    src/umbilic_components.cpp)
locus_add_module(features
  SOURCES ${LOCUS_FEATURES_SOURCES}
  DEPENDS locus::common)
# The IRLS loops take square roots of non-negative sums only: without errno
# the compiler can vectorise them (results are unchanged).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/robust_curvature_core.cpp PROPERTIES
                              COMPILE_OPTIONS "-fno-math-errno")
endif()
