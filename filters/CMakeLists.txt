# The filters module: stage 2 (IRLSOutlierRemoval), stage 3
# (NormalDrivenDenoising, minimised with Ceres) and, later, the direction field.
set(LOCUS_FILTERS_SOURCES src/irls_outlier_removal.cpp src/normal_driven_denoising.cpp
    src/principal_direction_field.cpp src/lbfgs.cpp)
locus_add_module(filters
  SOURCES ${LOCUS_FILTERS_SOURCES}
  DEPENDS locus::features Ceres::ceres)
