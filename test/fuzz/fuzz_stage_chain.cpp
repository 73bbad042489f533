// libFuzzer target for the stage chain on small random clouds
// (docs/reliability.md): Pipeline (normals, robust curvature, outlier removal,
// denoising, re-estimation, direction field), then the line tracer and the
// quad mesher on its result. Any cloud, any option bytes: each stage either
// refuses (false, a message) or returns a consistent result; a crash, a
// sanitizer report or a broken invariant is a finding.
//
// Input layout: byte 0 = flags (bit 0: give normals, bit 1: remove outliers,
// bit 2: denoise, bit 3: duplicate the first points, bit 4: a NaN point,
// bits 5-7: scale exponent), byte 1 = points per lattice row, then 6 bytes
// per point (x, y, z as little-endian int16, on a 1/256 grid), then 3 bytes per
// normal when given.
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>

#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>

#include "fuzz_targets.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>

namespace {

#define LOCUS_FUZZ_CHECK(cond)                                 \
  do {                                                         \
    if (!(cond)) {                                             \
      std::fprintf(stderr,                                     \
                   "fuzz_stage_chain: violated: %s (%s:%d)\n", \
                   #cond,                                      \
                   __FILE__,                                   \
                   __LINE__);                                  \
      std::abort();                                            \
    }                                                          \
  } while (0)

constexpr std::size_t kMaxPoints = 120; // keeps one run in milliseconds

std::int16_t
int16At(const std::uint8_t* p)
{
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(p[0]) |
                                   (static_cast<std::uint16_t>(p[1]) << 8));
}

pcl::PointCloud<pcl::PointNormal>::Ptr
cloudFrom(const std::uint8_t* data, std::size_t size, std::uint8_t flags)
{
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  const bool normals = flags & 1;
  const std::size_t stride = normals ? 9 : 6;
  const double scale = std::ldexp(1.0 / 256.0, 2 * ((flags >> 5) & 7) - 6);
  for (std::size_t i = 0; i + stride <= size && cloud->size() < kMaxPoints;
       i += stride) {
    pcl::PointNormal p;
    p.x = static_cast<float>(scale * int16At(data + i));
    p.y = static_cast<float>(scale * int16At(data + i + 2));
    p.z = static_cast<float>(scale * int16At(data + i + 4));
    p.normal_x = p.normal_y = p.normal_z = 0.f;
    if (normals) {
      p.normal_x = static_cast<float>(static_cast<std::int8_t>(data[i + 6]));
      p.normal_y = static_cast<float>(static_cast<std::int8_t>(data[i + 7]));
      p.normal_z = static_cast<float>(static_cast<std::int8_t>(data[i + 8]));
    }
    cloud->push_back(p);
  }
  if ((flags & 8) && !cloud->empty())
    for (std::size_t i = 0, n = cloud->size(); i < n && i < 8; ++i)
      cloud->push_back((*cloud)[i]);
  if (flags & 16) {
    pcl::PointNormal p;
    p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
    cloud->push_back(p);
    cloud->is_dense = false;
  }
  cloud->width = static_cast<std::uint32_t>(cloud->size());
  cloud->height = 1;
  return cloud;
}

void
checkResult(const pcl::PointCloud<pcl::PointNormal>& input,
            const locus::PipelineResult& out)
{
  LOCUS_FUZZ_CHECK(out.cloud && out.model);
  LOCUS_FUZZ_CHECK(out.cloud->size() == out.survivors.size());
  LOCUS_FUZZ_CHECK(out.model->matches(*out.cloud));
  for (std::size_t k = 0; k < out.survivors.size(); ++k) {
    LOCUS_FUZZ_CHECK(out.survivors[k] >= 0 &&
                     static_cast<std::size_t>(out.survivors[k]) < input.size());
    LOCUS_FUZZ_CHECK(k == 0 || out.survivors[k - 1] < out.survivors[k]);
  }
}

} // namespace

int
locus_fuzz::chainOne(const std::uint8_t* data, std::size_t size)
{
  static const bool quiet = [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    return true;
  }();
  (void)quiet;
  if (size < 2)
    return 0;
  const std::uint8_t flags = data[0];
  const auto cloud = cloudFrom(data + 2, size - 2, flags);

  locus::Pipeline pipeline(1);
  locus::PipelineOptions options;
  options.remove_outliers = flags & 2;
  options.denoise = flags & 4;
  options.denoising_options.outer_iterations = 1;
  pipeline.setOptions(options);
  locus::PipelineResult out;
  if (!pipeline.run(cloud, out)) {
    LOCUS_FUZZ_CHECK(!pipeline.getReport().message.empty());
    LOCUS_FUZZ_CHECK(!out.cloud);
    return 0;
  }
  checkResult(*cloud, out);

  locus::CurvatureLineTracer<pcl::PointNormal> tracer;
  tracer.setNumberOfThreads(1);
  tracer.setInputCloud(out.cloud);
  auto lines = std::make_shared<locus::CurvatureLines>();
  const bool traced =
      tracer.setCurvatureModel(out.model) && tracer.traceNetwork(*lines);
  if (traced) {
    for (const auto& line : lines->lines)
      for (const auto& s : line.samples)
        LOCUS_FUZZ_CHECK(s.position.allFinite());
  } else {
    LOCUS_FUZZ_CHECK(!tracer.getReport().message.empty());
  }

  locus::CurvatureQuadMesher<pcl::PointNormal> mesher(1);
  mesher.setInputCloud(out.cloud);
  mesher.setCurvatureModel(out.model);
  if (traced)
    mesher.setLines(lines);
  pcl::PolygonMesh mesh;
  mesher.reconstruct(mesh);
  if (mesher.getReport().success) {
    const std::size_t n =
        static_cast<std::size_t>(mesh.cloud.width) * mesh.cloud.height;
    for (const auto& face : mesh.polygons) {
      LOCUS_FUZZ_CHECK(face.vertices.size() >= 3);
      for (const auto v : face.vertices)
        LOCUS_FUZZ_CHECK(v >= 0 && static_cast<std::size_t>(v) < n);
    }
  } else {
    LOCUS_FUZZ_CHECK(!mesher.getReport().message.empty());
  }
  return 0;
}

#ifdef LOCUS_FUZZ_ENTRY
extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  return locus_fuzz::chainOne(data, size);
}
#endif
