locus_add_module(io
  SOURCES src/cloud_io.cpp src/geometry_io.cpp src/ply_reader.cpp src/las_reader.cpp
  DEPENDS locus::common)
