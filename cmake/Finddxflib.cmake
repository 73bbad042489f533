# Finddxflib.cmake: dxflib (Debian's libdxflib-dev), the DXF writer of locus::io.
#   find_package(dxflib REQUIRED)
#   target_link_libraries(t PRIVATE dxflib::dxflib)   # #include <dl_dxf.h>
# Takes its hints from dxflib's pkg-config file (dxflib.pc) when pkg-config is
# there, and otherwise searches for dl_dxf.h (in include/dxflib) and libdxflib.
# Defines dxflib_FOUND, dxflib_VERSION (from pkg-config) and dxflib::dxflib.
find_package(PkgConfig QUIET)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(PC_DXFLIB QUIET dxflib)
endif()
find_path(dxflib_INCLUDE_DIR dl_dxf.h HINTS ${PC_DXFLIB_INCLUDE_DIRS} PATH_SUFFIXES dxflib)
find_library(dxflib_LIBRARY NAMES dxflib HINTS ${PC_DXFLIB_LIBRARY_DIRS})
set(dxflib_VERSION "${PC_DXFLIB_VERSION}")

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(dxflib
  REQUIRED_VARS dxflib_LIBRARY dxflib_INCLUDE_DIR
  VERSION_VAR dxflib_VERSION)

if(dxflib_FOUND AND NOT TARGET dxflib::dxflib)
  add_library(dxflib::dxflib UNKNOWN IMPORTED)
  set_target_properties(dxflib::dxflib PROPERTIES
    IMPORTED_LOCATION "${dxflib_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${dxflib_INCLUDE_DIR}")
endif()
mark_as_advanced(dxflib_INCLUDE_DIR dxflib_LIBRARY)
