locus_add_module(common
  SOURCES src/spacing.cpp src/curvature_model.cpp src/threads.cpp
  DEPENDS Eigen3::Eigen ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
target_include_directories(locus_common SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(locus_common PUBLIC ${PCL_DEFINITIONS})
