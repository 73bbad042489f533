# Installs the build tree into a scratch prefix, checks what the prefix holds
# (libraries, headers, the package config, the tool), then configures, builds
# and runs test/consumer/project against it with find_package(locus): every
# stage class in one PCL pipeline on a small noisy cloud with outliers.
# Variables: BINARY_DIR, SOURCE_DIR, WORK_DIR, GENERATOR, VERSION (the
# project's), TOOL (ON when the tool is built: LOCUS_BUILD_APPS).
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/out")
set(prefix "${WORK_DIR}/prefix")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BINARY_DIR}" --prefix "${prefix}"
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()

# The installed files: the package config (lib or lib64, as GNUInstallDirs
# chose), one library per module, the public headers of every module.
file(GLOB config_dirs "${prefix}/lib*/cmake/locus")
if(NOT config_dirs)
  message(FATAL_ERROR "no lib*/cmake/locus under ${prefix}")
endif()
list(GET config_dirs 0 config_dir)
foreach(f locusConfig.cmake locusConfigVersion.cmake locusTargets.cmake)
  if(NOT EXISTS "${config_dir}/${f}")
    message(FATAL_ERROR "not installed: ${config_dir}/${f}")
  endif()
endforeach()
get_filename_component(lib_dir "${config_dir}/../.." ABSOLUTE)
foreach(m common io synth features filters surface render)
  file(GLOB libs "${lib_dir}/liblocus_${m}.*")
  if(NOT libs)
    message(FATAL_ERROR "not installed: ${lib_dir}/liblocus_${m}.*")
  endif()
endforeach()
foreach(h version.h
          common/point_types.h common/curvature_model.h common/stage.h
          io/cloud_io.h io/polyline_io.h synth/generator.h
          features/normal_orientation.h features/robust_curvature_estimation.h
          features/principal_direction_field.h
          features/impl/robust_curvature_estimation.hpp
          filters/irls_outlier_removal.h filters/normal_driven_denoising.h
          surface/surface_cells.h surface/curvature_line_tracer.h
          surface/curvature_quad_mesher.h surface/pipeline.h render/render.h)
  if(NOT EXISTS "${prefix}/include/locus/${h}")
    message(FATAL_ERROR "not installed: ${prefix}/include/locus/${h}")
  endif()
endforeach()

# The input: a noisy torus with 2% outliers from the installed tool, or, when
# the tool is not built, the bundled kitten as an ASCII PCD (points only).
set(cloud "${WORK_DIR}/cloud.pcd")
if(TOOL)
  set(tool "${prefix}/bin/locus")
  if(NOT EXISTS "${tool}")
    message(FATAL_ERROR "not installed: ${tool}")
  endif()
  execute_process(COMMAND "${tool}" --version
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT out MATCHES "${VERSION}")
    message(FATAL_ERROR "the installed 'locus --version' failed (${rc}): ${out} ${err}")
  endif()
  execute_process(COMMAND "${tool}" synth torus "${cloud}" --points 4000 --noise 0.25h
                          --outliers 0.02 --quiet
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT EXISTS "${cloud}")
    message(FATAL_ERROR "the installed 'locus synth' failed (${rc}): ${out} ${err}")
  endif()
else()
  file(STRINGS "${SOURCE_DIR}/data/kitten.xyz" rows REGEX "^[-0-9.eE+]")
  list(LENGTH rows n)
  set(text "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n")
  string(APPEND text "WIDTH ${n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS ${n}\nDATA ascii\n")
  foreach(row IN LISTS rows)
    string(REGEX MATCH "^[^ \t]+[ \t]+[^ \t]+[ \t]+[^ \t]+" xyz "${row}")
    string(APPEND text "${xyz}\n")
  endforeach()
  file(WRITE "${cloud}" "${text}")
endif()

execute_process(COMMAND "${CMAKE_COMMAND}" -S "${SOURCE_DIR}/test/consumer/project"
                        -B "${WORK_DIR}/build" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=Release
                        "-DCMAKE_PREFIX_PATH=${prefix}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer failed:\n${out}\n${err}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${WORK_DIR}/build"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the consumer failed:\n${out}\n${err}")
endif()
execute_process(COMMAND "${WORK_DIR}/build/consumer" "${cloud}" "${WORK_DIR}/out"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(CONCAT summary "locus ${VERSION}: [0-9]+ points, [0-9]+ removed, [1-9][0-9]* "
                     "cells, [0-9]+ singularities, [1-9][0-9]* lines, [1-9][0-9]* "
                     "faces \\([0-9]+% quads\\). pipeline: [1-9][0-9]* points, "
                     "[1-9][0-9]* faces")
if(NOT rc EQUAL 0 OR NOT out MATCHES "${summary}")
  message(FATAL_ERROR "the consumer failed (${rc}): ${out} ${err}")
endif()
foreach(f mesh.ply curvature.pcd)
  if(NOT EXISTS "${WORK_DIR}/out/${f}")
    message(FATAL_ERROR "the consumer wrote no ${WORK_DIR}/out/${f}")
  endif()
endforeach()
file(READ "${WORK_DIR}/out/mesh.ply" head LIMIT 4)
if(NOT head MATCHES "^ply[\r\n]")
  message(FATAL_ERROR "${WORK_DIR}/out/mesh.ply is not a PLY file")
endif()
message(STATUS "consumer: ${out}")
