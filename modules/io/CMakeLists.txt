locus_add_module(io
  SOURCES src/cloud_io.cpp src/geometry_io.cpp
  DEPENDS locus::common)
