# Benchmarks of LOCUS against its peers (QUALITY.md). Built with
# -DLOCUS_BUILD_BENCHMARKS=ON; see bench/README.md.
#
# curvature_accuracy       LOCUS, PCL PrincipalCurvaturesEstimation, PCL MLS
# curvature_accuracy_cgal  the same program with CGAL Monge_via_jet_fitting rows
#                          (-DLOCUS_BENCH_WITH_CGAL=ON; CGAL is GPL: it is only
#                          ever compiled into this benchmark executable, never
#                          into a library target)
# curvature_speed          Google Benchmark throughput of LOCUS and PCL
# denoise_accuracy_cgal    denoise_accuracy with CGAL jet_smooth_point_set and
#                          bilateral_smooth_point_set rows (same option)

option(LOCUS_BENCH_WITH_CGAL
       "Build the _cgal benchmarks with CGAL peer rows (GPL, bench only)" OFF)

find_package(benchmark REQUIRED)

set(LOCUS_BENCH_ACCURACY_SOURCES curvature_accuracy.cpp bench_common.cpp)

add_executable(curvature_accuracy ${LOCUS_BENCH_ACCURACY_SOURCES})
target_link_libraries(curvature_accuracy PRIVATE locus::features locus::synth
                                                 OpenMP::OpenMP_CXX)
locus_set_warnings(curvature_accuracy)

if(LOCUS_BENCH_WITH_CGAL)
  find_package(CGAL REQUIRED)
  add_executable(curvature_accuracy_cgal ${LOCUS_BENCH_ACCURACY_SOURCES}
                                         cgal_jet_fitting.cpp)
  target_link_libraries(curvature_accuracy_cgal PRIVATE locus::features locus::synth
                                                        OpenMP::OpenMP_CXX)
  # CGAL is header-only here; its headers are SYSTEM so that -Wall -Wextra stays
  # about LOCUS's own code. Eigen is CGAL's SVD backend.
  get_target_property(LOCUS_BENCH_CGAL_INCLUDES CGAL::CGAL INTERFACE_INCLUDE_DIRECTORIES)
  if(LOCUS_BENCH_CGAL_INCLUDES)
    target_include_directories(curvature_accuracy_cgal SYSTEM PRIVATE
                               ${LOCUS_BENCH_CGAL_INCLUDES})
  endif()
  target_link_libraries(curvature_accuracy_cgal PRIVATE CGAL::CGAL Eigen3::Eigen)
  target_compile_definitions(curvature_accuracy_cgal PRIVATE LOCUS_BENCH_HAVE_CGAL=1
                                                             CGAL_EIGEN3_ENABLED)
  locus_set_warnings(curvature_accuracy_cgal)
endif()

# curvature_sweep: LOCUS configurations from the command line beside CGAL d2
# k64 (in the _cgal build); the tool that chose the estimator's defaults.
add_executable(curvature_sweep curvature_sweep.cpp bench_common.cpp)
target_link_libraries(curvature_sweep PRIVATE locus::features locus::synth
                                              OpenMP::OpenMP_CXX)
locus_set_warnings(curvature_sweep)
if(LOCUS_BENCH_WITH_CGAL)
  add_executable(curvature_sweep_cgal curvature_sweep.cpp bench_common.cpp
                                      cgal_jet_fitting.cpp)
  target_link_libraries(curvature_sweep_cgal PRIVATE locus::features locus::synth
                                                     OpenMP::OpenMP_CXX CGAL::CGAL
                                                     Eigen3::Eigen)
  if(LOCUS_BENCH_CGAL_INCLUDES)
    target_include_directories(curvature_sweep_cgal SYSTEM PRIVATE
                               ${LOCUS_BENCH_CGAL_INCLUDES})
  endif()
  target_compile_definitions(curvature_sweep_cgal PRIVATE LOCUS_BENCH_HAVE_CGAL=1
                                                          CGAL_EIGEN3_ENABLED)
  locus_set_warnings(curvature_sweep_cgal)
endif()

add_executable(curvature_speed curvature_speed.cpp bench_common.cpp)
target_link_libraries(curvature_speed PRIVATE locus::features locus::synth
                                              OpenMP::OpenMP_CXX benchmark::benchmark)
locus_set_warnings(curvature_speed)

# outlier_accuracy: IRLSOutlierRemoval against PCL SOR and ROR (best of a sweep).
# lbfgs_heap: Ceres' own time per L-BFGS iteration with and without the heap
# tuning of a large solve.
add_executable(lbfgs_heap lbfgs_heap.cpp)
target_link_libraries(lbfgs_heap PRIVATE locus::common benchmark::benchmark)
locus_set_warnings(lbfgs_heap)

add_executable(outlier_accuracy outlier_accuracy.cpp)
target_link_libraries(outlier_accuracy PRIVATE locus::filters locus::synth)
locus_set_warnings(outlier_accuracy)

# denoise_accuracy: NormalDrivenDenoising against PCL MovingLeastSquares (best
# radius of a sweep), RMS distance to the true surface overall and near edges.
add_executable(denoise_accuracy denoise_accuracy.cpp)
target_link_libraries(denoise_accuracy PRIVATE locus::filters locus::synth locus::io)
locus_set_warnings(denoise_accuracy)
# denoise_accuracy_cgal: the same program with CGAL jet and bilateral
# smoothing rows; Parallel_tag when CGAL finds TBB, Sequential_tag otherwise.
if(LOCUS_BENCH_WITH_CGAL)
  add_executable(denoise_accuracy_cgal denoise_accuracy.cpp cgal_smoothing.cpp)
  target_link_libraries(denoise_accuracy_cgal PRIVATE locus::filters locus::synth
                                                      locus::io CGAL::CGAL Eigen3::Eigen)
  if(LOCUS_BENCH_CGAL_INCLUDES)
    target_include_directories(denoise_accuracy_cgal SYSTEM PRIVATE
                               ${LOCUS_BENCH_CGAL_INCLUDES})
  endif()
  find_package(TBB QUIET)
  if(TBB_FOUND)
    include(CGAL_TBB_support)
  endif()
  if(TARGET CGAL::TBB_support)
    target_link_libraries(denoise_accuracy_cgal PRIVATE CGAL::TBB_support)
  endif()
  target_compile_definitions(denoise_accuracy_cgal PRIVATE LOCUS_BENCH_HAVE_CGAL=1
                                                           CGAL_EIGEN3_ENABLED)
  locus_set_warnings(denoise_accuracy_cgal)
endif()

# direction_field: PrincipalDirectionField, d1 error and singularity counts
# before and after global smoothing.
add_executable(direction_field direction_field.cpp)
target_link_libraries(direction_field PRIVATE locus::features locus::synth)
locus_set_warnings(direction_field)

# surface_cells: SurfaceCells build time and memory (20k, 200k, 1M points),
# proximity queries per second, and Qhull's full 3D diagram beside them.
find_package(Qhull REQUIRED)
add_executable(surface_cells surface_cells.cpp)
target_link_libraries(surface_cells PRIVATE locus::surface locus::synth Qhull::qhull_r)
locus_set_warnings(surface_cells)

# line_tracer: CurvatureLineTracer's single lines against the exact lines of
# curvature of the test shapes (tangent error, distance, steps).
add_executable(line_tracer line_tracer.cpp)
target_link_libraries(line_tracer PRIVATE locus::surface locus::filters locus::synth
                                          locus_bench_lines)
locus_set_warnings(line_tracer)

# umbilic_flags: the umbilic and flat flags under the ratio and significance
# rules, and the calibration of the fit's covariance (docs/algorithm.md).
add_executable(umbilic_flags umbilic_flags.cpp)
target_link_libraries(umbilic_flags PRIVATE locus::features locus::synth
                                            OpenMP::OpenMP_CXX)
locus_set_warnings(umbilic_flags)

# line_mesh_route: the mesh route to lines of curvature as line_tracer's peer
# (PCL Poisson depth 6/7/8 or greedy projection, libigl-style quadric
# curvature per vertex, face-to-face streamlines), scored like line_tracer.
add_library(locus_bench_lines STATIC mesh_route.cpp line_clouds.cpp)
target_link_libraries(locus_bench_lines PUBLIC locus::synth ${PCL_LIBRARIES}
                                             OpenMP::OpenMP_CXX)
locus_set_warnings(locus_bench_lines)
add_executable(line_mesh_route line_mesh_route.cpp)
target_link_libraries(line_mesh_route PRIVATE locus_bench_lines)
locus_set_warnings(line_mesh_route)

# line_network: the network of lines as `locus lines` makes it (the default
# Pipeline + traceNetwork) beside the mesh route in the same run, one scorer.
add_executable(line_network line_network.cpp)
target_link_libraries(line_network PRIVATE locus::surface locus::filters
                                           locus_bench_lines)
locus_set_warnings(line_network)

# quad_mesh: CurvatureQuadMesher as `locus mesh` runs it beside PCL greedy
# projection and Poisson on the same clouds, scored by synth::meshMetrics.
add_executable(quad_mesh quad_mesh.cpp)
target_link_libraries(quad_mesh PRIVATE locus::surface locus::filters locus::synth
                                        locus::io locus_bench_lines)
target_compile_definitions(quad_mesh PRIVATE LOCUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
locus_set_warnings(quad_mesh)

# peak_rss: a command's seconds and peak resident memory (the larger of
# ru_maxrss and VmRSS sampled every 10 ms), for bench/scale.sh.
add_executable(peak_rss peak_rss.cpp)
locus_set_warnings(peak_rss)
