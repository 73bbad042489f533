// The PLY reader: header, then every element in file order, sized from its
// properties. See readers.h.
#include "readers.h"

#include "io_detail.h"

#include <pcl/PCLPointField.h>
#include <pcl/common/io.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

namespace locus {
namespace io {
namespace detail {

namespace {

struct PlyProperty
{
  std::string name;
  std::uint8_t type{0};       ///< pcl::PCLPointField datatype of a scalar / list item
  std::uint8_t count_type{0}; ///< list count datatype; 0 for a scalar
};

struct PlyElement
{
  std::string name;
  std::size_t count{0};
  std::vector<PlyProperty> properties;
};

struct PlyHeader
{
  std::string format;
  std::vector<PlyElement> elements;
  long long num_cols{-1}, num_rows{-1}; ///< obj_info, as PCL writes them
  std::size_t data_start{0};
};

/// The PCL datatype of a PLY type name (0 when unknown).
std::uint8_t
plyType(const std::string& t)
{
  if (t == "char" || t == "int8")
    return pcl::PCLPointField::INT8;
  if (t == "uchar" || t == "uint8")
    return pcl::PCLPointField::UINT8;
  if (t == "short" || t == "int16")
    return pcl::PCLPointField::INT16;
  if (t == "ushort" || t == "uint16")
    return pcl::PCLPointField::UINT16;
  if (t == "int" || t == "int32")
    return pcl::PCLPointField::INT32;
  if (t == "uint" || t == "uint32")
    return pcl::PCLPointField::UINT32;
  if (t == "float" || t == "float32")
    return pcl::PCLPointField::FLOAT32;
  if (t == "double" || t == "float64")
    return pcl::PCLPointField::FLOAT64;
  return 0;
}

bool
isIntegerType(std::uint8_t type)
{
  return type != pcl::PCLPointField::FLOAT32 && type != pcl::PCLPointField::FLOAT64;
}

std::string
lineRef(const std::string& path, std::size_t line)
{
  return path + ":" + std::to_string(line);
}

/// One `property` line into `element`.
bool
parseProperty(std::istringstream& ls,
              const std::string& where,
              PlyElement& element,
              std::string* error)
{
  PlyProperty p;
  std::string type;
  ls >> type;
  if (type == "list") {
    std::string ctype, itype;
    ls >> ctype >> itype >> p.name;
    p.count_type = plyType(ctype);
    p.type = plyType(itype);
    if (!p.count_type || !p.type || !isIntegerType(p.count_type))
      return fail(error, where + ": unknown list type '" + ctype + " " + itype + "'");
  } else {
    ls >> p.name;
    p.type = plyType(type);
    if (!p.type)
      return fail(error, where + ": unknown property type '" + type + "'");
  }
  if (p.name.empty())
    return fail(error, where + ": property without a name");
  for (const auto& q : element.properties)
    if (q.name == p.name)
      return fail(error,
                  where + ": property '" + p.name + "' twice in element '" +
                      element.name + "'");
  element.properties.push_back(p);
  return true;
}

bool
parseHeader(const std::string& path,
            const std::string& bytes,
            PlyHeader& h,
            std::string* error)
{
  std::size_t pos = 0, line_no = 0;
  bool ended = false;
  while (pos < bytes.size() && pos < (1u << 20)) {
    const std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos)
      break;
    std::string line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    const std::string where = lineRef(path, line_no);
    if (line_no == 1) {
      if (word != "ply")
        return fail(error, where + ": not a PLY file (no 'ply' magic)");
      continue;
    }
    if (word == "format") {
      std::string version;
      ls >> h.format >> version;
      if (h.format != "ascii" && h.format != "binary_little_endian" &&
          h.format != "binary_big_endian")
        return fail(error, where + ": unknown PLY format '" + h.format + "'");
    } else if (word == "element") {
      PlyElement e;
      long long count = -1;
      ls >> e.name >> count;
      if (e.name.empty() || count < 0)
        return fail(error, where + ": bad element line");
      e.count = static_cast<std::size_t>(count);
      h.elements.push_back(e);
    } else if (word == "property") {
      if (h.elements.empty())
        return fail(error, where + ": property before any element");
      if (!parseProperty(ls, where, h.elements.back(), error))
        return false;
    } else if (word == "obj_info") {
      std::string key;
      long long value = -1;
      ls >> key >> value;
      if (key == "num_cols")
        h.num_cols = value;
      else if (key == "num_rows")
        h.num_rows = value;
    } else if (word == "end_header") {
      ended = true;
      break;
    } else if (word != "comment" && !word.empty()) {
      return fail(error, where + ": unexpected header line '" + word + "'");
    }
  }
  if (!ended)
    return fail(error, path + ": PLY header has no end_header");
  if (h.format.empty())
    return fail(error, path + ": PLY header has no format line");
  h.data_start = pos;
  return true;
}

/// Reads the values of the body one by one, in ASCII or binary of either order.
class Cursor
{
public:
  Cursor(const std::string& bytes, std::size_t pos, const std::string& format) :
      bytes_(bytes),
      pos_(pos),
      ascii_(format == "ascii"),
      swap_(format == "binary_big_endian")
  {}

  /// The next value of `type`; false at the end of the data. `bad` is set when
  /// an ASCII token is not a number.
  bool next(std::uint8_t type, double& value, bool& bad)
  {
    bad = false;
    return ascii_ ? nextText(type, value, bad) : nextBinary(type, value);
  }

  /// True when only whitespace is left.
  bool atEnd() const
  {
    for (std::size_t i = pos_; i < bytes_.size(); ++i)
      if (!std::isspace(static_cast<unsigned char>(bytes_[i])))
        return false;
    return true;
  }
  std::size_t position() const { return pos_; }
  std::size_t size() const { return bytes_.size(); }
  bool ascii() const { return ascii_; }
  std::string token() const { return token_; }

private:
  bool nextText(std::uint8_t type, double& value, bool& bad)
  {
    while (pos_ < bytes_.size() &&
           std::isspace(static_cast<unsigned char>(bytes_[pos_])))
      ++pos_;
    if (pos_ >= bytes_.size())
      return false;
    std::size_t end = pos_;
    while (end < bytes_.size() &&
           !std::isspace(static_cast<unsigned char>(bytes_[end])))
      ++end;
    token_ = bytes_.substr(pos_, end - pos_);
    pos_ = end;
    char* stop = nullptr;
    errno = 0;
    value = isIntegerType(type)
                ? static_cast<double>(std::strtoll(token_.c_str(), &stop, 10))
                : std::strtod(token_.c_str(), &stop);
    if (*stop != '\0' && isIntegerType(type)) // "1.0" for an int property
      value = std::strtod(token_.c_str(), &stop);
    bad = *stop != '\0' || errno == ERANGE ||
          (isIntegerType(type) && !(std::abs(value) < 1e15)); // an integer, stored
    return true;
  }

  bool nextBinary(std::uint8_t type, double& value)
  {
    const auto size = static_cast<std::size_t>(pcl::getFieldSize(type));
    if (pos_ + size > bytes_.size())
      return false;
    unsigned char raw[8];
    std::memcpy(raw, bytes_.data() + pos_, size);
    pos_ += size;
    if (swap_)
      std::reverse(raw, raw + size);
    value = decode(raw, type);
    return true;
  }

  static double decode(const unsigned char* raw, std::uint8_t type)
  {
    switch (type) {
    case pcl::PCLPointField::INT8:
      return static_cast<std::int8_t>(raw[0]);
    case pcl::PCLPointField::UINT8:
      return raw[0];
    case pcl::PCLPointField::INT16:
      return as<std::int16_t>(raw);
    case pcl::PCLPointField::UINT16:
      return as<std::uint16_t>(raw);
    case pcl::PCLPointField::INT32:
      return as<std::int32_t>(raw);
    case pcl::PCLPointField::UINT32:
      return as<std::uint32_t>(raw);
    case pcl::PCLPointField::FLOAT32:
      return as<float>(raw);
    default:
      return as<double>(raw);
    }
  }

  template <typename T>
  static double as(const unsigned char* raw)
  {
    T v;
    std::memcpy(&v, raw, sizeof(T));
    return static_cast<double>(v);
  }

  const std::string& bytes_;
  std::size_t pos_;
  bool ascii_, swap_;
  std::string token_;
};

/// `value` clamped to the range of the integer type T (NaN gives 0).
template <typename T>
T
clampTo(double value)
{
  if (!(value == value))
    return T(0);
  return static_cast<T>(
      std::min<double>(std::max<double>(value, std::numeric_limits<T>::lowest()),
                       std::numeric_limits<T>::max()));
}

/// Stores `value` as `type` at `dst` (host order); integers clamped to the
/// type (an ASCII value out of range never overflows).
void
store(std::uint8_t* dst, std::uint8_t type, double value)
{
  switch (type) {
  case pcl::PCLPointField::INT8: {
    const auto v = clampTo<std::int8_t>(value);
    std::memcpy(dst, &v, 1);
    break;
  }
  case pcl::PCLPointField::UINT8: {
    const auto v = clampTo<std::uint8_t>(value);
    std::memcpy(dst, &v, 1);
    break;
  }
  case pcl::PCLPointField::INT16: {
    const auto v = clampTo<std::int16_t>(value);
    std::memcpy(dst, &v, 2);
    break;
  }
  case pcl::PCLPointField::UINT16: {
    const auto v = clampTo<std::uint16_t>(value);
    std::memcpy(dst, &v, 2);
    break;
  }
  case pcl::PCLPointField::INT32: {
    const auto v = clampTo<std::int32_t>(value);
    std::memcpy(dst, &v, 4);
    break;
  }
  case pcl::PCLPointField::UINT32: {
    const auto v = clampTo<std::uint32_t>(value);
    std::memcpy(dst, &v, 4);
    break;
  }
  case pcl::PCLPointField::FLOAT32: {
    const auto v = static_cast<float>(value);
    std::memcpy(dst, &v, 4);
    break;
  }
  default:
    std::memcpy(dst, &value, 8);
  }
}

/// The blob layout of the vertex element's scalar properties.
void
layoutVertices(const PlyElement& e, const PlyHeader& h, pcl::PCLPointCloud2& blob)
{
  blob = pcl::PCLPointCloud2();
  for (const auto& p : e.properties) {
    if (p.count_type)
      continue; // a list per vertex carries nothing a point field can hold
    pcl::PCLPointField f;
    f.name = p.name;
    f.datatype = p.type;
    f.count = 1;
    f.offset = blob.point_step;
    blob.point_step += static_cast<std::uint32_t>(pcl::getFieldSize(p.type));
    blob.fields.push_back(f);
  }
  const auto count = static_cast<long long>(e.count);
  const bool organized = h.num_cols > 0 && h.num_rows > 1 && h.num_cols <= count &&
                         h.num_rows <= count && h.num_cols * h.num_rows == count;
  blob.width = static_cast<std::uint32_t>(organized ? h.num_cols : e.count);
  blob.height = organized ? static_cast<std::uint32_t>(h.num_rows) : 1;
  blob.row_step = blob.point_step * blob.width;
  blob.is_dense = true;
  blob.data.assign(static_cast<std::size_t>(blob.point_step) * e.count, 0);
}

/// The camera element's viewpoint: origin and, when the axes form a rotation,
/// the orientation (axes as the columns).
void
cameraPose(const PlyElement& e,
           const std::vector<double>& values,
           Eigen::Vector4f& origin,
           Eigen::Quaternionf& orientation)
{
  auto value = [&](const char* name, double& v) {
    for (std::size_t i = 0; i < e.properties.size(); ++i)
      if (e.properties[i].name == name && i < values.size()) {
        v = values[i];
        return true;
      }
    return false;
  };
  double p[3];
  if (value("view_px", p[0]) && value("view_py", p[1]) && value("view_pz", p[2]) &&
      std::isfinite(p[0] + p[1] + p[2]))
    origin = Eigen::Vector4f(static_cast<float>(p[0]),
                             static_cast<float>(p[1]),
                             static_cast<float>(p[2]),
                             0.f);
  const char* axes[3][3] = {{"x_axisx", "x_axisy", "x_axisz"},
                            {"y_axisx", "y_axisy", "y_axisz"},
                            {"z_axisx", "z_axisy", "z_axisz"}};
  Eigen::Matrix3d r;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k)
      if (!value(axes[c][k], r(k, c)))
        return;
  if (r.allFinite() &&
      (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() < 1e-3 &&
      r.determinant() > 0)
    orientation = Eigen::Quaternionf(r.cast<float>()).normalized();
}

/// Reads one element's items; the vertex, face and camera ones are kept.
bool
readElement(const std::string& path,
            const PlyHeader& h,
            const PlyElement& e,
            Cursor& cursor,
            PlyContent& out,
            std::string* error)
{
  const bool is_vertex = e.name == "vertex";
  const bool is_face = e.name == "face";
  const bool is_camera = e.name == "camera";
  if (is_vertex)
    layoutVertices(e, h, out.vertices);
  std::vector<std::uint32_t> offsets; // per scalar vertex property
  for (const auto& f : out.vertices.fields)
    offsets.push_back(f.offset);
  std::vector<double> camera_values;
  double v = 0.0;
  bool bad = false;
  auto truncated = [&](std::size_t item) {
    std::string m = path + ": truncated: element '" + e.name + "' ends at item " +
                    std::to_string(item) + " of " + std::to_string(e.count);
    if (!cursor.ascii())
      m += " (the header's elements need more than the file's " +
           std::to_string(cursor.size()) + " bytes)";
    return fail(error, m);
  };
  auto badToken = [&](std::size_t item) {
    return fail(error,
                path + ": '" + cursor.token() + "' is not a number (element '" +
                    e.name + "' item " + std::to_string(item) + ")");
  };
  for (std::size_t i = 0; i < e.count && !e.properties.empty(); ++i) {
    std::size_t scalar = 0;
    std::uint8_t* row =
        is_vertex ? out.vertices.data.data() + i * out.vertices.point_step : nullptr;
    for (const auto& p : e.properties) {
      if (!p.count_type) {
        if (!cursor.next(p.type, v, bad))
          return truncated(i);
        if (bad)
          return badToken(i);
        if (is_vertex)
          store(row + offsets[scalar++], p.type, v);
        if (is_camera && i == 0)
          camera_values.push_back(v);
        continue;
      }
      if (is_camera && i == 0)
        camera_values.push_back(std::numeric_limits<double>::quiet_NaN());
      if (!cursor.next(p.count_type, v, bad))
        return truncated(i);
      if (bad || v < 0 || std::floor(v) != v || v > double(cursor.size()))
        return fail(error,
                    path + ": bad list length in element '" + e.name + "' item " +
                        std::to_string(i));
      const auto n = static_cast<std::size_t>(v);
      // A length the file cannot hold ends here rather than in a huge loop.
      if (!cursor.ascii() && n * static_cast<std::size_t>(pcl::getFieldSize(p.type)) >
                                 cursor.size() - cursor.position())
        return truncated(i);
      const bool indices =
          is_face && (p.name == "vertex_indices" || p.name == "vertex_index");
      pcl::Vertices face;
      for (std::size_t k = 0; k < n; ++k) {
        if (!cursor.next(p.type, v, bad))
          return truncated(i);
        if (bad)
          return badToken(i);
        if (indices) {
          if (!(v >= 0 && v < static_cast<double>(out.vertices.width) *
                                  std::max<std::uint32_t>(out.vertices.height, 1)))
            return fail(error,
                        path + ": face " + std::to_string(i) +
                            ": vertex index out of range");
          face.vertices.push_back(static_cast<pcl::index_t>(v));
        }
      }
      if (indices)
        out.faces.push_back(std::move(face));
    }
  }
  if (is_camera && e.count > 0)
    cameraPose(e, camera_values, out.origin, out.orientation);
  return true;
}

} // namespace

bool
readPly(const std::string& path, PlyContent& out, std::string* error)
{
  out = PlyContent();
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return fail(error, path + ": cannot open");
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  PlyHeader h;
  if (!parseHeader(path, bytes, h, error))
    return false;
  const PlyElement* vertex = nullptr;
  for (const auto& e : h.elements)
    if (e.name == "vertex")
      vertex = &e;
  if (!vertex || vertex->count == 0)
    return fail(error, path + ": the file holds no vertices");
  // Faces may come before the vertices: size the index check from the header.
  out.vertices.width = static_cast<std::uint32_t>(vertex->count);
  out.vertices.height = 1;
  // Each item needs at least its scalars and list counts (binary) or one
  // character and a separator per property (ASCII): a header that promises
  // more than the file holds is refused before anything is allocated.
  const std::size_t available = bytes.size() - h.data_start;
  double least = 0.0;
  for (const auto& e : h.elements) {
    std::size_t item = 0;
    for (const auto& p : e.properties)
      item += h.format == "ascii" ? 2
                                  : static_cast<std::size_t>(pcl::getFieldSize(
                                        p.count_type ? p.count_type : p.type));
    least += double(item) * double(e.count);
  }
  if (least > double(available) + 1.0) {
    char need[32]; // may exceed every integer type: printed as a double
    std::snprintf(need, sizeof(need), "%.0f", least);
    return fail(error,
                path + ": truncated: the header's elements need at least " + need +
                    " bytes of data, the file has " + std::to_string(available) +
                    " (element counts or sizes do not add up)");
  }
  Cursor cursor(bytes, h.data_start, h.format);
  for (const auto& e : h.elements)
    if (!readElement(path, h, e, cursor, out, error))
      return false;
  if (!cursor.atEnd())
    return fail(error,
                path + ": the header's elements end at byte " +
                    std::to_string(cursor.position()) + " of " +
                    std::to_string(bytes.size()) +
                    " (element counts or sizes do not add up)");
  return true;
}

} // namespace detail
} // namespace io
} // namespace locus
