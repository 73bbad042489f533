# Helpers shared by the module folders.

set(LOCUS_MODULE_TARGETS "" CACHE INTERNAL "LOCUS library targets")

# Compiler warnings for LOCUS's own targets.
function(locus_set_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra)
    if(LOCUS_WARNINGS_AS_ERRORS)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  endif()
endfunction()

# locus_add_module(NAME SOURCES a.cpp ... [DEPENDS targets...])
# Builds library locus_<NAME> (alias locus::<NAME>) from the module folder's
# include/ and the given sources, exports and installs it.
function(locus_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS" ${ARGN})
  set(target locus_${name})
  add_library(${target} ${ARG_SOURCES})
  add_library(locus::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name}
                                             OUTPUT_NAME locus_${name})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PUBLIC ${ARG_DEPENDS})
  target_compile_definitions(${target} PRIVATE LOCUS_BUILDING_LIBRARY)
  locus_set_warnings(${target})
  if(LOCUS_SANITIZE)
    # Instrumented objects need the sanitizer runtime wherever they are
    # linked, an installed consumer's executable included.
    target_link_options(${target} INTERFACE -fsanitize=${LOCUS_SANITIZE})
  endif()
  if(LOCUS_BUILD_FUZZERS AND NOT name MATCHES "^(common|io)$")
    # The numeric stages keep edge coverage but not comparison tracing, which
    # costs 3x in their loops and guides only the parsers' fuzzing.
    target_compile_options(${target} PRIVATE -fno-sanitize-coverage=trace-cmp)
  endif()
  install(TARGETS ${target} EXPORT locusTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(LOCUS_MODULE_TARGETS ${LOCUS_MODULE_TARGETS} ${target} CACHE INTERNAL "")
endfunction()

# locus_add_test(NAME SOURCES a.cpp ... [DEPENDS targets...] [LABELS ...])
function(locus_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPENDS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    LOCUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LOCUS_BINARY_DIR="${PROJECT_BINARY_DIR}")
  locus_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "${ARG_LABELS}")
endfunction()
