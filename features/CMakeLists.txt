set(LOCUS_FEATURES_SOURCES src/normal_orientation.cpp src/robust_curvature_core.cpp
    src/robust_curvature_estimation.cpp)
locus_add_module(features
  SOURCES ${LOCUS_FEATURES_SOURCES}
  DEPENDS locus::common)
