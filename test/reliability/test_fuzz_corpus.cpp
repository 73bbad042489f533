// Replays the committed fuzz corpus (test/fuzz/corpus/<target>/: the seeds and
// the regression inputs of every finding, regress-*) through the fuzz
// targets' bodies in the regular suite, so a fixed finding stays fixed on any
// compiler. A broken invariant aborts (the test then fails with its message).
#include "../fuzz/fuzz_targets.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

std::vector<std::uint8_t>
bytesOf(const fs::path& p)
{
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Every file of the target's corpus folder, in name order.
std::vector<fs::path>
corpus(const std::string& target)
{
  std::vector<fs::path> files;
  const fs::path dir = fs::path(LOCUS_SOURCE_DIR) / "test/fuzz/corpus" / target;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file())
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

} // namespace

class FuzzCorpus : public ::testing::TestWithParam<std::string>
{
};

TEST_P(FuzzCorpus, EveryInputKeepsTheContract)
{
  const std::string format = GetParam();
  const auto files =
      corpus(format == "chain" ? "fuzz_stage_chain" : "fuzz_read_" + format);
  ASSERT_GE(files.size(), 1u);
  for (const auto& f : files) {
    SCOPED_TRACE(f.filename().string());
    const auto bytes = bytesOf(f);
    if (format == "chain")
      locus_fuzz::chainOne(bytes.data(), bytes.size());
    else
      locus_fuzz::readOne(format, bytes.data(), bytes.size());
  }
}

INSTANTIATE_TEST_SUITE_P(
    Targets,
    FuzzCorpus,
    ::testing::Values("pcd", "ply", "xyz", "obj", "off", "las", "vtk", "chain"),
    [](const auto& info) { return info.param; });
