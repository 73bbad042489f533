# The filters module: stage 2 (and, later, the other filter classes).
# Other filter classes append their sources to LOCUS_FILTERS_SOURCES.
set(LOCUS_FILTERS_SOURCES src/irls_outlier_removal.cpp)
locus_add_module(filters
  SOURCES ${LOCUS_FILTERS_SOURCES}
  DEPENDS locus::features)
