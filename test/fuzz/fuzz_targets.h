// The fuzz targets' bodies, shared by the libFuzzer executables (built with
// clang, LOCUS_BUILD_FUZZERS) and the corpus replay test of the regular suite
// (test/reliability/test_fuzz_corpus.cpp, any compiler). A broken invariant
// prints what and aborts.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>

namespace locus_fuzz {

/// One input of a reader target: `format` is pcd, ply, xyz (the first byte
/// picks .xyz, .pts or .txt), obj, off, las or vtk.
int readOne(const std::string& format, const std::uint8_t* data, std::size_t size);

/// One input of the stage chain target (layout: fuzz_stage_chain.cpp).
int chainOne(const std::uint8_t* data, std::size_t size);

} // namespace locus_fuzz
