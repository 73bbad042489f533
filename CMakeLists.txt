cmake_minimum_required(VERSION 3.16)

# C is enabled as well as CXX: Debian's VTK 9 CMake config (pulled in by PCL)
# needs MPI's C target, and find_package(PCL) fails without it.
project(locus VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Lines Of Curvature on Unorganized Scans")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LOCUS_BUILD_TESTS "Build the gtest suite" ON)
option(LOCUS_BUILD_APPS "Build the locus command-line tool" ON)
option(LOCUS_BUILD_EXAMPLES "Build the example programs (examples/)" ON)
option(LOCUS_BUILD_BENCHMARKS "Build the benchmarks" OFF)
option(LOCUS_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(LOCUS_USE_CCACHE "Use ccache when it is installed" ON)
# Reliability builds (docs/reliability.md): sanitizers on LOCUS's own code
# (e.g. "address,undefined" or "thread"), and the libFuzzer targets (clang).
set(LOCUS_SANITIZE "" CACHE STRING "Sanitizers for LOCUS's targets (-fsanitize=...)")
option(LOCUS_BUILD_FUZZERS "Build the libFuzzer targets of test/fuzz (clang only)" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(LocusHelpers)

if(LOCUS_USE_CCACHE)
  find_program(LOCUS_CCACHE ccache)
  if(LOCUS_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER "${LOCUS_CCACHE}")
    set(CMAKE_C_COMPILER_LAUNCHER "${LOCUS_CCACHE}")
  endif()
endif()

include(LocusSanitizers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# Only the PCL components LOCUS uses: fewer VTK/Qt modules to configure.
find_package(PCL 1.10 REQUIRED COMPONENTS common io kdtree search features filters
             sample_consensus segmentation surface)
find_package(Ceres REQUIRED)
# DXF output of locus::io (cmake/Finddxflib.cmake; Debian: libdxflib-dev).
find_package(dxflib REQUIRED)

include(GNUInstallDirs)
set(LOCUS_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/locus")

# Version header, generated.
configure_file(cmake/version.h.in
               "${CMAKE_CURRENT_BINARY_DIR}/include/locus/version.h" @ONLY)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/include/locus/version.h"
        DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/locus")

add_subdirectory(modules/common)
add_subdirectory(modules/io)
add_subdirectory(modules/synth)
add_subdirectory(features)
add_subdirectory(filters)
add_subdirectory(surface)
add_subdirectory(modules/render)

# The umbrella target: everything.
add_library(locus INTERFACE)
add_library(locus::locus ALIAS locus)
target_link_libraries(locus INTERFACE ${LOCUS_MODULE_TARGETS})
install(TARGETS locus EXPORT locusTargets)

if(LOCUS_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(LOCUS_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(LOCUS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(LOCUS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(LOCUS_BUILD_FUZZERS)
  add_subdirectory(test/fuzz)
endif()

# Package config for find_package(locus).
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/locusConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/locusConfig.cmake"
  INSTALL_DESTINATION "${LOCUS_INSTALL_CMAKEDIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/locusConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(EXPORT locusTargets NAMESPACE locus:: DESTINATION "${LOCUS_INSTALL_CMAKEDIR}")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/locusConfig.cmake"
              "${CMAKE_CURRENT_BINARY_DIR}/locusConfigVersion.cmake"
              cmake/Finddxflib.cmake
        DESTINATION "${LOCUS_INSTALL_CMAKEDIR}")
