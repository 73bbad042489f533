locus_add_module(io
  SOURCES src/cloud_io.cpp src/geometry_io.cpp src/polyline_io.cpp src/ply_reader.cpp
          src/las_reader.cpp src/pcd_reader.cpp
  DEPENDS locus::common)
# dxflib writes the .dxf polylines; private: no dxflib header is public.
target_link_libraries(locus_io PRIVATE dxflib::dxflib)
