locus_add_module(synth
  SOURCES src/shapes.cpp src/generator.cpp src/metrics.cpp src/ground_truth_io.cpp src/mesh_metrics.cpp src/mesh_shape.cpp
  DEPENDS locus::common locus::io ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
