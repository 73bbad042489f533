# The filters module: stage 2 (IRLSOutlierRemoval) and stage 3
# (NormalDrivenDenoising, minimised with Ceres).
set(LOCUS_FILTERS_SOURCES src/irls_outlier_removal.cpp src/normal_driven_denoising.cpp
    src/normal_denoising_energy.cpp src/crease_targets.cpp
    src/normal_driven_denoising_options.cpp)
locus_add_module(filters
  SOURCES ${LOCUS_FILTERS_SOURCES}
  DEPENDS locus::features Ceres::ceres)
