// libFuzzer target for LOCUS's readers (docs/reliability.md). One executable
// per format: LOCUS_FUZZ_FORMAT names it (pcd, ply, xyz, obj, off, las, vtk);
// without it, only locus_fuzz::readOne() (the corpus replay test).
// The input is written to a private temporary file with the format's
// extension and read by every public reader that takes it (cloud, mesh,
// polylines). A reader may refuse the file (false and a one-line message);
// what it accepts must be consistent, or the target aborts (a finding).
#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>

#include <pcl/PolygonMesh.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>
#include <vector>

#include "fuzz_targets.h"

namespace {

#define LOCUS_FUZZ_CHECK(cond)                                                     \
  do {                                                                             \
    if (!(cond)) {                                                                 \
      std::fprintf(                                                                \
          stderr, "fuzz_read: violated: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                \
    }                                                                              \
  } while (0)

std::string
scratchPath(const std::string& ext)
{
  const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  return std::string(dir) + "/locus_fuzz_" + std::to_string(getpid()) + ext;
}

bool
writeFile(const std::string& path, const std::uint8_t* data, std::size_t size)
{
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f)
    return false;
  const bool ok = std::fwrite(data, 1, size, f) == size;
  return std::fclose(f) == 0 && ok;
}

void
checkError(bool ok, const std::string& error)
{
  // A refusal says why, on one line.
  if (!ok) {
    LOCUS_FUZZ_CHECK(!error.empty());
    LOCUS_FUZZ_CHECK(error.find('\n') == std::string::npos);
  }
}

void
readAsCloud(const std::string& path)
{
  locus::io::CloudData data;
  std::string error;
  const bool ok = locus::io::readCloud(path, data, &error);
  checkError(ok, error);
  if (!ok)
    return;
  const auto& c = *data.cloud;
  LOCUS_FUZZ_CHECK(c.size() == static_cast<std::size_t>(c.width) * c.height);
  if (!data.extra.fields.empty()) {
    LOCUS_FUZZ_CHECK(static_cast<std::size_t>(data.extra.width) * data.extra.height ==
                     c.size());
    LOCUS_FUZZ_CHECK(data.extra.data.size() ==
                     static_cast<std::size_t>(data.extra.row_step) * data.extra.height);
  }
  for (const auto& face : data.faces)
    for (const auto v : face.vertices)
      LOCUS_FUZZ_CHECK(v >= 0 && static_cast<std::size_t>(v) < c.size());
  if (c.is_dense)
    for (const auto& p : c.points)
      LOCUS_FUZZ_CHECK(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  LOCUS_FUZZ_CHECK(data.shift.allFinite());
}

void
readAsMesh(const std::string& path)
{
  pcl::PolygonMesh mesh;
  std::string error;
  const bool ok = locus::io::readMesh(path, mesh, &error);
  checkError(ok, error);
  if (!ok)
    return;
  const std::size_t n = static_cast<std::size_t>(mesh.cloud.width) * mesh.cloud.height;
  LOCUS_FUZZ_CHECK(mesh.cloud.data.size() >=
                   static_cast<std::size_t>(mesh.cloud.row_step) * mesh.cloud.height);
  for (const auto& face : mesh.polygons)
    for (const auto v : face.vertices)
      LOCUS_FUZZ_CHECK(v >= 0 && static_cast<std::size_t>(v) < n);
}

void
readAsPolylines(const std::string& path)
{
  std::vector<locus::io::Polyline> lines;
  std::string error;
  const bool ok = locus::io::readPolylines(path, lines, &error);
  checkError(ok, error);
  if (!ok)
    return;
  for (const auto& line : lines) {
    LOCUS_FUZZ_CHECK(line.curvature.empty() ||
                     line.curvature.size() == line.points.size());
    LOCUS_FUZZ_CHECK(line.confidence.empty() ||
                     line.confidence.size() == line.points.size());
    for (const auto& p : line.points)
      LOCUS_FUZZ_CHECK(p.allFinite());
  }
}

} // namespace

int
locus_fuzz::readOne(const std::string& format,
                    const std::uint8_t* data,
                    std::size_t size)
{
  std::string ext = "." + format;
  if (format == "xyz" && size > 0) { // the first byte picks the text flavour
    static const char* const kText[] = {".xyz", ".pts", ".txt"};
    ext = kText[data[0] % 3];
    ++data;
    --size;
  }
  const std::string path = scratchPath(ext);
  if (!writeFile(path, data, size))
    return 0;
  if (format != "vtk")
    readAsCloud(path);
  if (format == "ply" || format == "obj" || format == "off" || format == "vtk")
    readAsMesh(path);
  if (format == "obj" || format == "vtk")
    readAsPolylines(path);
  std::remove(path.c_str());
  return 0;
}

#ifdef LOCUS_FUZZ_FORMAT
extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  return locus_fuzz::readOne(LOCUS_FUZZ_FORMAT, data, size);
}
#endif
