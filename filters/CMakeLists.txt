# The filters module: stage 2 (IRLSOutlierRemoval) and stage 3
# (NormalDrivenDenoising, minimised with Ceres).
set(LOCUS_FILTERS_SOURCES src/irls_outlier_removal.cpp src/normal_driven_denoising.cpp
    src/normal_denoising_energy.cpp src/crease_targets.cpp
    src/normal_driven_denoising_options.cpp)
locus_add_module(filters
  SOURCES ${LOCUS_FILTERS_SOURCES}
  DEPENDS locus::features Ceres::ceres)
# The energy's triangle loop is vectorised (an `omp simd` loop, with an AVX2
# clone): sqrt without errno and FP operations assumed not to trap, so that
# the compiler may evaluate both sides of a select. Neither changes a value
# (IEEE operations give the same digits in any vector width; no contraction:
# neither target has FMA).
# The same for the crease choice's candidate bound (crease_targets.cpp).
set_source_files_properties(src/normal_denoising_energy.cpp src/crease_targets.cpp
  PROPERTIES
  COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU,Clang>:-fno-math-errno;-fno-trapping-math;-ffp-contract=off>")
