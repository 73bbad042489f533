// LOCUS's PCD reader (readers.h). PCL's PCDReader keeps parsing header lines
// after DATA: binary points whose bytes happen to spell a header keyword
// ("VERSION", "FIELDS", ...) are read as a second header and crash it (a
// fuzz finding of issue 27). The header is parsed and checked here, and ASCII
// and binary bodies are read here; binary_compressed is checked here and
// decompressed by PCL (its header parsing stops at DATA for that kind only
// when the compressed sizes, checked first, are sane).
#include "readers.h"

#include "io_detail.h"

#include <pcl/PCLPointField.h>
#include <pcl/io/pcd_io.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace locus {
namespace io {
namespace detail {

namespace {

namespace fs = std::filesystem;

/// What a PCD header says.
struct PcdHeader
{
  std::vector<std::string> names;
  std::vector<char> types;
  std::vector<long long> sizes, counts;
  long long points{-1}, width{-1}, height{1};
  std::string kind;
  std::streamoff data_offset{0};
  std::size_t point_step{0};
  std::vector<double> viewpoint; ///< tx ty tz qw qx qy qz, when given
  bool have_fields{false}, have_size{false}, have_type{false};
};

std::string
lineRef(const std::string& path, std::size_t line)
{
  return path + ":" + std::to_string(line);
}

bool
integers(const std::vector<std::string>& values, std::vector<long long>& out)
{
  out.clear();
  for (const auto& v : values) {
    char* end = nullptr;
    errno = 0;
    const long long x = std::strtoll(v.c_str(), &end, 10);
    if (*end != '\0' || errno == ERANGE)
      return false;
    out.push_back(x);
  }
  return true;
}

/// The header lines up to DATA (at most 100 lines).
bool
parseHeader(const std::string& path, std::istream& in, PcdHeader& h, std::string* error)
{
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line) && ++line_no <= 100) {
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    if (line.empty() || line[0] == '#')
      continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    std::vector<std::string> values;
    for (std::string v; ls >> v;)
      values.push_back(v);
    const auto one = [&](long long& out) {
      std::vector<long long> v;
      if (values.size() != 1 || !integers(values, v))
        return false;
      out = v[0];
      return true;
    };
    if (key == "VERSION")
      continue;
    if (key == "FIELDS" || key == "COLUMNS") {
      h.have_fields = true;
      h.names = values;
    } else if (key == "SIZE") {
      h.have_size = integers(values, h.sizes);
      if (!h.have_size)
        return fail(error, lineRef(path, line_no) + ": bad SIZE line");
    } else if (key == "TYPE") {
      h.have_type = true;
      for (const auto& v : values)
        h.types.push_back(v.size() == 1 ? v[0] : '?');
    } else if (key == "COUNT") {
      if (!integers(values, h.counts))
        return fail(error, lineRef(path, line_no) + ": bad COUNT line");
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      if (!one(key == "WIDTH" ? h.width : key == "HEIGHT" ? h.height : h.points))
        return fail(error, lineRef(path, line_no) + ": bad " + key + " line");
    } else if (key == "VIEWPOINT") {
      for (const auto& v : values)
        h.viewpoint.push_back(std::strtod(v.c_str(), nullptr));
    } else if (key == "DATA" && values.size() == 1) {
      h.kind = values[0];
      h.data_offset = in.tellg();
      return true;
    } else
      return fail(error,
                  lineRef(path, line_no) + ": not a valid PCD header ('" + key + "')");
  }
  return fail(error,
              path + ": not a valid PCD header (FIELDS, SIZE, TYPE, POINTS "
                     "and DATA are required)");
}

/// The header agrees with itself and with the file's size.
bool
checkHeader(const std::string& path, std::istream& in, PcdHeader& h, std::string* error)
{
  const std::size_t n = h.names.size();
  if (!h.have_fields || !h.have_size || !h.have_type || h.kind.empty() || h.points < 0)
    return fail(error,
                path + ": not a valid PCD header (FIELDS, SIZE, TYPE, POINTS "
                       "and DATA are required)");
  if (h.sizes.size() != n || h.types.size() != n ||
      (!h.counts.empty() && h.counts.size() != n))
    return fail(error, path + ": not a valid PCD header (field counts disagree)");
  if (h.counts.empty())
    h.counts.assign(n, 1);
  for (std::size_t i = 0; i < n; ++i) {
    // SIZE is 1, 2, 4 or 8 bytes; a COUNT beyond 2^24 is no real field (and
    // the products below must not overflow).
    if (h.sizes[i] <= 0 || h.sizes[i] > 8 || h.counts[i] <= 0 ||
        h.counts[i] > (1ll << 24))
      return fail(error, path + ": not a valid PCD header (bad SIZE or COUNT)");
    h.point_step += static_cast<std::size_t>(h.sizes[i] * h.counts[i]);
  }
  // PCL keeps WIDTH and HEIGHT in 32 bits: larger is a lie (and the product of
  // two such values cannot overflow).
  const long long k32 = 1ll << 32;
  if (h.width >= k32 || h.height < 0 || h.height >= k32)
    return fail(error,
                path + ": not a valid PCD header (WIDTH or HEIGHT out of range)");
  if (h.width >= 0 && static_cast<unsigned long long>(h.width) *
                              static_cast<unsigned long long>(h.height) !=
                          static_cast<unsigned long long>(h.points))
    return fail(error, path + ": not a valid PCD header (WIDTH x HEIGHT != POINTS)");
  if (h.points == 0)
    return fail(error, path + ": the file holds no points");
  if (h.kind != "ascii" && h.kind != "binary" && h.kind != "binary_compressed")
    return fail(error, path + ": unknown PCD DATA kind '" + h.kind + "'");
  std::error_code ec;
  const auto file_size = static_cast<std::streamoff>(fs::file_size(path, ec));
  if (h.kind == "binary") {
    // points < 2^64 / point_step: a product beyond the file is refused first.
    if (double(h.point_step) * double(h.points) > double(file_size - h.data_offset))
      return fail(error,
                  path + ": truncated: binary data needs " +
                      std::to_string(static_cast<double>(h.point_step) * h.points) +
                      " bytes, the file has " +
                      std::to_string(file_size - h.data_offset));
  } else if (h.kind == "binary_compressed") {
    std::uint32_t sizes2[2] = {0, 0};
    in.clear();
    in.seekg(h.data_offset);
    if (!in.read(reinterpret_cast<char*>(sizes2), 8))
      return fail(error, path + ": truncated: no compressed data");
    if (file_size - h.data_offset - 8 < static_cast<std::streamoff>(sizes2[0]))
      return fail(error, path + ": truncated compressed data");
    if (double(sizes2[1]) != double(h.point_step) * double(h.points))
      return fail(error, path + ": corrupt compressed data (size mismatch)");
  } else if (double(h.points) * 2.0 > double(file_size - h.data_offset) + 1.0) {
    return fail(error,
                path + ": truncated: " + std::to_string(h.points) +
                    " ASCII rows cannot fit in the file");
  }
  return true;
}

/// PCL's datatype of a TYPE and SIZE (0 when there is none).
std::uint8_t
datatypeOf(char type, long long size)
{
  using F = pcl::PCLPointField;
  switch (type) {
  case 'F':
    return size == 4 ? F::FLOAT32 : size == 8 ? F::FLOAT64 : 0;
  case 'I':
    return size == 1   ? F::INT8
           : size == 2 ? F::INT16
           : size == 4 ? F::INT32
           : size == 8 ? F::INT64
                       : 0;
  case 'U':
    return size == 1   ? F::UINT8
           : size == 2 ? F::UINT16
           : size == 4 ? F::UINT32
           : size == 8 ? F::UINT64
                       : 0;
  default:
    return 0;
  }
}

/// One ASCII value into its slot, as its type.
bool
storeValue(const std::string& token, std::uint8_t datatype, std::uint8_t* at)
{
  using F = pcl::PCLPointField;
  char* end = nullptr;
  errno = 0;
  if (datatype == F::FLOAT32 || datatype == F::FLOAT64) {
    const double v = std::strtod(token.c_str(), &end);
    if (*end != '\0' || end == token.c_str())
      return false;
    if (datatype == F::FLOAT32) {
      const float f = static_cast<float>(v);
      std::memcpy(at, &f, 4);
    } else {
      std::memcpy(at, &v, 8);
    }
    return true;
  }
  const bool is_signed = datatype == F::INT8 || datatype == F::INT16 ||
                         datatype == F::INT32 || datatype == F::INT64;
  const std::size_t size = pcl::getFieldSize(datatype);
  if (is_signed) {
    const long long v = std::strtoll(token.c_str(), &end, 10);
    const long long hi = size == 8 ? INT64_MAX : (1ll << (8 * size - 1)) - 1;
    if (*end != '\0' || end == token.c_str() || errno == ERANGE || v > hi ||
        v < -hi - 1)
      return false;
    std::memcpy(at, &v, size); // little-endian: the low bytes
    return true;
  }
  const unsigned long long v = std::strtoull(token.c_str(), &end, 10);
  const unsigned long long hi = size == 8 ? UINT64_MAX : (1ull << (8 * size)) - 1;
  if (*end != '\0' || end == token.c_str() || errno == ERANGE || v > hi ||
      token[0] == '-')
    return false;
  std::memcpy(at, &v, size);
  return true;
}

bool
readAscii(const std::string& path,
          std::istream& in,
          const PcdHeader& h,
          pcl::PCLPointCloud2& blob,
          std::string* error)
{
  in.clear();
  in.seekg(h.data_offset);
  std::string line, token;
  long long row = 0;
  while (row < h.points && std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos)
      continue;
    std::istringstream ls(line);
    std::uint8_t* at =
        blob.data.data() + static_cast<std::size_t>(row) * blob.point_step;
    for (const auto& f : blob.fields)
      for (std::uint32_t c = 0; c < f.count; ++c)
        if (!(ls >> token) ||
            !storeValue(
                token, f.datatype, at + f.offset + c * pcl::getFieldSize(f.datatype)))
          return fail(error,
                      path + ": ASCII row " + std::to_string(row + 1) +
                          ": bad or missing '" + f.name + "' value");
    ++row;
  }
  if (row < h.points)
    return fail(error,
                path + ": truncated: " + std::to_string(row) + " of " +
                    std::to_string(h.points) + " ASCII rows");
  return true;
}

} // namespace

bool
readPcd(const std::string& path,
        pcl::PCLPointCloud2& blob,
        Eigen::Vector4f& origin,
        Eigen::Quaternionf& orientation,
        std::string* error)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return fail(error, path + ": cannot open");
  PcdHeader h;
  if (!parseHeader(path, in, h, error) || !checkHeader(path, in, h, error))
    return false;
  if (h.kind == "binary_compressed") {
    int version = 0;
    pcl::PCDReader reader;
    if (reader.read(path, blob, origin, orientation, version) < 0)
      return fail(error, path + ": cannot read PCD data (truncated or corrupt)");
    return true;
  }
  blob = pcl::PCLPointCloud2();
  std::uint32_t offset = 0;
  for (std::size_t i = 0; i < h.names.size(); ++i) {
    pcl::PCLPointField f;
    f.name = h.names[i];
    f.offset = offset;
    f.datatype = datatypeOf(h.types[i], h.sizes[i]);
    f.count = static_cast<std::uint32_t>(h.counts[i]);
    if (f.datatype == 0)
      return fail(error,
                  path + ": field '" + f.name + "': unsupported TYPE " +
                      std::string(1, h.types[i]) + " of SIZE " +
                      std::to_string(h.sizes[i]));
    offset += static_cast<std::uint32_t>(h.sizes[i] * h.counts[i]);
    blob.fields.push_back(f);
  }
  blob.width = static_cast<std::uint32_t>(h.width >= 0 ? h.width : h.points);
  blob.height = static_cast<std::uint32_t>(h.width >= 0 ? h.height : 1);
  blob.point_step = static_cast<std::uint32_t>(h.point_step);
  blob.row_step = blob.point_step * blob.width;
  blob.is_bigendian = false;
  blob.data.assign(h.point_step * static_cast<std::size_t>(h.points), 0);
  if (h.kind == "binary") {
    in.clear();
    in.seekg(h.data_offset);
    if (!in.read(reinterpret_cast<char*>(blob.data.data()),
                 static_cast<std::streamsize>(blob.data.size())))
      return fail(error, path + ": truncated binary data");
  } else if (!readAscii(path, in, h, blob, error)) {
    return false;
  }
  // Dense when every x, y and z is finite, as PCL's reader says.
  blob.is_dense = true;
  for (const auto& f : blob.fields) {
    if ((f.name != "x" && f.name != "y" && f.name != "z") ||
        f.datatype != pcl::PCLPointField::FLOAT32)
      continue;
    for (std::size_t r = 0; r < blob.data.size() && blob.is_dense;
         r += blob.point_step) {
      float v = 0.f;
      std::memcpy(&v, blob.data.data() + r + f.offset, 4);
      blob.is_dense = std::isfinite(v);
    }
  }
  origin = Eigen::Vector4f::Zero();
  orientation = Eigen::Quaternionf::Identity();
  const auto& v = h.viewpoint;
  if (v.size() == 7 && std::isfinite(v[0] + v[1] + v[2] + v[3] + v[4] + v[5] + v[6])) {
    origin = Eigen::Vector4f(float(v[0]), float(v[1]), float(v[2]), 0.f);
    orientation =
        Eigen::Quaternionf(float(v[3]), float(v[4]), float(v[5]), float(v[6]));
  }
  return true;
}

} // namespace detail
} // namespace io
} // namespace locus
