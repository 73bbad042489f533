# Sanitizer and fuzzer instrumentation of LOCUS's own targets (the prebuilt
# PCL, VTK and Ceres libraries are not instrumented). See docs/reliability.md.
#   -DLOCUS_SANITIZE=address,undefined   ASan + UBSan (GCC or clang)
#   -DLOCUS_SANITIZE=thread              TSan (clang with libomp: scripts/slow-checks.sh)
#   -DLOCUS_BUILD_FUZZERS=ON             libFuzzer targets (clang), ASan + UBSan
if(LOCUS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LOCUS_BUILD_FUZZERS needs clang (CXX=clang++ CC=clang)")
  endif()
  if(NOT LOCUS_SANITIZE)
    set(LOCUS_SANITIZE "address,undefined")
  endif()
  # Coverage feedback for libFuzzer in every LOCUS object; the fuzz
  # executables link the fuzzer's main (test/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(LOCUS_SANITIZE)
  # Every finding fails: UBSan does not recover, ASan aborts on the first.
  add_compile_options(-fsanitize=${LOCUS_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${LOCUS_SANITIZE})
  if(LOCUS_SANITIZE MATCHES "address")
    # Under ASan Eigen stops trusting malloc's 16-byte alignment and offsets
    # its aligned blocks by hand; the uninstrumented PCL frees with plain
    # free(): a point cloud allocated on one side and freed on the other
    # would be a bad free. Keep the uninstrumented libraries' scheme.
    add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
  if(LOCUS_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=all)
  endif()
endif()
