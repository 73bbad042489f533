// The LAS reader, written against the ASPRS LAS specification 1.2 to 1.4:
// public header block, then fixed-length point data records at the header's
// offset. Variable-length records (the CRS, extra-byte descriptions) and
// waveform packets are skipped. See readers.h.
#include "readers.h"

#include "io_detail.h"

#include <locus/io/cloud_io.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

namespace locus {
namespace io {
namespace detail {

namespace {

/// Little-endian value of type T at `offset` of `bytes` (LAS is little-endian).
template <typename T>
T
le(const unsigned char* bytes, std::size_t offset)
{
  T v;
  std::memcpy(&v, bytes + offset, sizeof(T)); // the host is little-endian
  return v;
}

/// Where a point format keeps its fields (byte offsets in the record; -1 when
/// absent) and its minimum record length (LAS 1.4, table of formats 0 to 10).
struct PointLayout
{
  std::size_t min_length;
  int gps, rgb, nir;
  bool extended; ///< formats 6-10: 4-bit returns, a full classification byte
};

const PointLayout kLayouts[11] = {
    {20, -1, -1, -1, false}, // 0
    {28, 20, -1, -1, false}, // 1: + GPS time
    {26, -1, 20, -1, false}, // 2: + RGB
    {34, 20, 28, -1, false}, // 3: + GPS time, RGB
    {57, 20, -1, -1, false}, // 4: 1 + wave packet
    {63, 20, 28, -1, false}, // 5: 3 + wave packet
    {30, 22, -1, -1, true},  // 6
    {36, 22, 30, -1, true},  // 7: + RGB
    {38, 22, 30, 36, true},  // 8: + RGB, NIR
    {59, 22, -1, -1, true},  // 9: 6 + wave packet
    {67, 22, 30, 36, true},  // 10: 8 + wave packet
};

/// The header fields the reader uses.
struct LasHeader
{
  int major{0}, minor{0};
  std::size_t header_size{0}, point_offset{0}, record_length{0};
  int format{0};
  std::uint64_t points{0};
  double scale[3]{1, 1, 1}, offset[3]{0, 0, 0};
};

bool
parseHeader(const std::string& path,
            const std::vector<unsigned char>& head,
            std::uintmax_t file_size,
            LasHeader& h,
            std::string* error)
{
  const unsigned char* b = head.data();
  if (file_size < 227 || std::memcmp(b, "LASF", 4) != 0)
    return fail(error, path + ": not a LAS file (no 'LASF' signature)");
  h.major = b[24];
  h.minor = b[25];
  if (h.major != 1 || h.minor > 4)
    return fail(error,
                path + ": LAS version " + std::to_string(h.major) + "." +
                    std::to_string(h.minor) + " is not supported (1.0 to 1.4)");
  h.header_size = le<std::uint16_t>(b, 94);
  const std::size_t need = h.minor >= 4 ? 375 : h.minor == 3 ? 235 : 227;
  if (h.header_size < need || h.header_size > file_size)
    return fail(error,
                path + ": bad LAS header size " + std::to_string(h.header_size) +
                    " (LAS 1." + std::to_string(h.minor) + " needs " +
                    std::to_string(need) + " bytes)");
  h.point_offset = le<std::uint32_t>(b, 96);
  const int format_byte = b[104];
  h.record_length = le<std::uint16_t>(b, 105);
  if (format_byte & 0xC0) // LASzip marks compressed point formats with bit 7 (and 6)
    return fail(error,
                path + ": compressed LAS is not supported; decompress with laszip");
  h.format = format_byte;
  if (h.format > 10)
    return fail(error,
                path + ": LAS point format " + std::to_string(h.format) +
                    " is not supported (0 to 10)");
  if (h.format > 5 && h.minor < 4)
    return fail(error,
                path + ": LAS point format " + std::to_string(h.format) +
                    " needs LAS 1.4 (the header says 1." + std::to_string(h.minor) +
                    ")");
  if (h.record_length < kLayouts[h.format].min_length)
    return fail(error,
                path + ": LAS point record length " + std::to_string(h.record_length) +
                    " is too short for point format " + std::to_string(h.format) +
                    " (at least " + std::to_string(kLayouts[h.format].min_length) +
                    ")");
  if (h.point_offset < h.header_size || h.point_offset > file_size)
    return fail(error,
                path + ": bad offset to point data " + std::to_string(h.point_offset));
  const std::uint32_t legacy = le<std::uint32_t>(b, 107);
  h.points = legacy;
  if (h.minor >= 4) {
    const std::uint64_t count = le<std::uint64_t>(b, 247);
    if (count != 0)
      h.points = count;
    if (legacy != 0 && count != 0 && legacy != count)
      return fail(error,
                  path + ": LAS header point counts disagree (legacy " +
                      std::to_string(legacy) + ", 64-bit " + std::to_string(count) +
                      ")");
  }
  for (int k = 0; k < 3; ++k) {
    h.scale[k] = le<double>(b, 131 + 8 * static_cast<std::size_t>(k));
    h.offset[k] = le<double>(b, 155 + 8 * static_cast<std::size_t>(k));
    if (!std::isfinite(h.scale[k]) || h.scale[k] == 0.0 || !std::isfinite(h.offset[k]))
      return fail(error, path + ": bad LAS scale or offset");
  }
  if (h.points == 0)
    return fail(error, path + ": the file holds no points");
  const std::uintmax_t available = (file_size - h.point_offset) / h.record_length;
  if (h.points > available)
    return fail(error,
                path + ": the LAS header says " + std::to_string(h.points) +
                    " points of " + std::to_string(h.record_length) +
                    " bytes, the file holds " + std::to_string(available));
  return true;
}

} // namespace

bool
readLas(const std::string& path, pcl::PCLPointCloud2& out, std::string* error)
{
  std::error_code ec;
  const std::uintmax_t file_size = std::filesystem::file_size(path, ec);
  if (ec)
    return fail(error, path + ": cannot open");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return fail(error, path + ": cannot open");
  std::vector<unsigned char> head(375, 0);
  in.read(reinterpret_cast<char*>(head.data()), 375);
  LasHeader h;
  if (!parseHeader(path, head, file_size, h, error))
    return false;
  const PointLayout& layout = kLayouts[h.format];
  const auto n = static_cast<std::size_t>(h.points);
  BlobBuilder b(n);
  const int fx = b.addField("x", pcl::PCLPointField::FLOAT64);
  const int fy = b.addField("y", pcl::PCLPointField::FLOAT64);
  const int fz = b.addField("z", pcl::PCLPointField::FLOAT64);
  const int fi = b.addField("intensity", pcl::PCLPointField::UINT16);
  const int fr = b.addField("return_number", pcl::PCLPointField::UINT8);
  const int fn = b.addField("number_of_returns", pcl::PCLPointField::UINT8);
  const int fc = b.addField("classification", pcl::PCLPointField::UINT8);
  const int fg =
      layout.gps >= 0 ? b.addField("gps_time", pcl::PCLPointField::FLOAT64) : -1;
  int frgb[3] = {-1, -1, -1};
  if (layout.rgb >= 0) {
    frgb[0] = b.addField("red", pcl::PCLPointField::UINT16);
    frgb[1] = b.addField("green", pcl::PCLPointField::UINT16);
    frgb[2] = b.addField("blue", pcl::PCLPointField::UINT16);
  }
  const int fnir = layout.nir >= 0 ? b.addField("nir", pcl::PCLPointField::UINT16) : -1;
  in.clear();
  in.seekg(static_cast<std::streamoff>(h.point_offset));
  // About 4 MB of records at a time, whatever the record length says.
  const std::size_t kChunk =
      std::max<std::size_t>(1, (std::size_t{1} << 22) / h.record_length);
  std::vector<unsigned char> buffer(std::min(kChunk, n) * h.record_length);
  for (std::size_t first = 0; first < n; first += kChunk) {
    const std::size_t count = std::min(kChunk, n - first);
    if (!in.read(reinterpret_cast<char*>(buffer.data()),
                 static_cast<std::streamsize>(count * h.record_length)))
      return fail(error, path + ": read error in the LAS point data");
    for (std::size_t j = 0; j < count; ++j) {
      const unsigned char* r = buffer.data() + j * h.record_length;
      const std::size_t i = first + j;
      const double xyz[3] = {le<std::int32_t>(r, 0) * h.scale[0] + h.offset[0],
                             le<std::int32_t>(r, 4) * h.scale[1] + h.offset[1],
                             le<std::int32_t>(r, 8) * h.scale[2] + h.offset[2]};
      b.set(i, fx, xyz[0]);
      b.set(i, fy, xyz[1]);
      b.set(i, fz, xyz[2]);
      b.set(i, fi, le<std::uint16_t>(r, 12));
      const unsigned char returns = r[14];
      if (layout.extended) {
        b.set(i, fr, returns & 0x0F);
        b.set(i, fn, returns >> 4);
        b.set(i, fc, r[16]);
      } else {
        b.set(i, fr, returns & 0x07);
        b.set(i, fn, (returns >> 3) & 0x07);
        b.set(i, fc, r[15] & 0x1F); // bits 5-7: synthetic, key-point, withheld
      }
      if (fg >= 0)
        b.set(i, fg, le<double>(r, static_cast<std::size_t>(layout.gps)));
      for (int c = 0; c < 3 && layout.rgb >= 0; ++c)
        b.set(i,
              frgb[c],
              le<std::uint16_t>(r, static_cast<std::size_t>(layout.rgb + 2 * c)));
      if (fnir >= 0)
        b.set(i, fnir, le<std::uint16_t>(r, static_cast<std::size_t>(layout.nir)));
    }
  }
  out = b.release();
  return true;
}

} // namespace detail
} // namespace io
} // namespace locus
