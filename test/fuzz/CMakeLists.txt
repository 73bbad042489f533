# libFuzzer targets (docs/reliability.md): built with clang when
# LOCUS_BUILD_FUZZERS=ON; run by scripts/fuzz.sh (corpus replay and a short
# fixed-seed run in CI, open-ended in scripts/slow-checks.sh).
set(LOCUS_FUZZ_TARGETS "")
foreach(format pcd ply xyz obj off las vtk)
  add_executable(fuzz_read_${format} fuzz_read.cpp)
  target_compile_definitions(fuzz_read_${format} PRIVATE LOCUS_FUZZ_FORMAT="${format}")
  target_link_libraries(fuzz_read_${format} PRIVATE locus::io)
  list(APPEND LOCUS_FUZZ_TARGETS fuzz_read_${format})
endforeach()
add_executable(fuzz_stage_chain fuzz_stage_chain.cpp)
target_compile_definitions(fuzz_stage_chain PRIVATE LOCUS_FUZZ_ENTRY)
target_link_libraries(fuzz_stage_chain PRIVATE locus::surface)
list(APPEND LOCUS_FUZZ_TARGETS fuzz_stage_chain)
foreach(t IN LISTS LOCUS_FUZZ_TARGETS)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  locus_set_warnings(${t})
endforeach()
add_custom_target(fuzz_targets DEPENDS ${LOCUS_FUZZ_TARGETS})
