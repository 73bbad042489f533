set(LOCUS_FEATURES_SOURCES src/normal_orientation.cpp)
locus_add_module(features
  SOURCES ${LOCUS_FEATURES_SOURCES}
  DEPENDS locus::common)
