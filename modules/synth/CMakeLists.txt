locus_add_module(synth
  SOURCES src/shapes.cpp src/generator.cpp src/metrics.cpp
  DEPENDS locus::common ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
