locus_add_module(common
  SOURCES src/spacing.cpp src/curvature_model.cpp src/threads.cpp src/stage.cpp
          src/fast_kd_tree.cpp
          src/local_frame.cpp src/lbfgs.cpp src/pcl_base.cpp
          src/robust_statistics.cpp
  DEPENDS Eigen3::Eigen ${PCL_LIBRARIES} OpenMP::OpenMP_CXX Ceres::ceres)
target_include_directories(locus_common SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(locus_common PUBLIC ${PCL_DEFINITIONS})
