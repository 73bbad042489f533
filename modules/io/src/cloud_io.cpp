#include <locus/common/point_types.h>
#include <locus/io/cloud_io.h>

#include "io_detail.h"
#include "readers.h"

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_io.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace locus {
namespace io {

namespace {

using detail::checkWritableTarget;
using detail::commit;
using detail::fail;
using detail::temporaryPath;

std::string
lowerExtension(const std::string& path)
{
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return ext;
}

double
readAsDouble(const std::uint8_t* ptr, std::uint8_t datatype)
{
  switch (datatype) {
  case pcl::PCLPointField::INT8: {
    std::int8_t v;
    std::memcpy(&v, ptr, 1);
    return v;
  }
  case pcl::PCLPointField::UINT8:
    return *ptr;
  case pcl::PCLPointField::INT16: {
    std::int16_t v;
    std::memcpy(&v, ptr, 2);
    return v;
  }
  case pcl::PCLPointField::UINT16: {
    std::uint16_t v;
    std::memcpy(&v, ptr, 2);
    return v;
  }
  case pcl::PCLPointField::INT32: {
    std::int32_t v;
    std::memcpy(&v, ptr, 4);
    return v;
  }
  case pcl::PCLPointField::UINT32: {
    std::uint32_t v;
    std::memcpy(&v, ptr, 4);
    return v;
  }
  case pcl::PCLPointField::FLOAT32: {
    float v;
    std::memcpy(&v, ptr, 4);
    return v;
  }
  case pcl::PCLPointField::FLOAT64: {
    double v;
    std::memcpy(&v, ptr, 8);
    return v;
  }
  default:
    return std::numeric_limits<double>::quiet_NaN();
  }
}

const pcl::PCLPointField*
findField(const pcl::PCLPointCloud2& blob, const std::string& name)
{
  for (const auto& f : blob.fields)
    if (f.name == name)
      return &f;
  return nullptr;
}

std::size_t
datatypeSize(std::uint8_t datatype)
{
  const int s = pcl::getFieldSize(datatype);
  return s > 0 ? static_cast<std::size_t>(s) : 0;
}

/// Subtracts the shift chosen for `xyz` (the original frame) and stores the
/// positions in `data.cloud` (already sized); sets `data.shift`.
void
placePositions(const std::vector<Eigen::Vector3d>& xyz,
               const ReadOptions& options,
               const Eigen::Vector3d& file_shift,
               CloudData& data)
{
  Eigen::AlignedBox3d box;
  for (const auto& p : xyz)
    if (p.allFinite())
      box.extend(p);
  data.shift = chooseShift(box, options, file_shift);
  auto& cloud = *data.cloud;
  bool dense = true;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    cloud[i].getVector3fMap() = (xyz[i] - data.shift).cast<float>();
    dense = dense && cloud[i].getVector3fMap().allFinite();
  }
  cloud.is_dense = dense;
}

/// The shift stated by a LOCUS `.pcd`'s sidecar (zero without one). Fails on a
/// sidecar whose `global_shift` is not three finite numbers.
bool
sidecarShift(const std::string& path, Eigen::Vector3d& shift, std::string* error)
{
  shift.setZero();
  std::ifstream in(path + ".json");
  if (!in)
    return true;
  const nlohmann::json side = nlohmann::json::parse(in, nullptr, false);
  if (side.is_discarded() || !side.is_object() || !side.contains("global_shift"))
    return true; // another tool's file, or a sidecar without a shift
  const auto& g = side["global_shift"];
  if (!g.is_array() || g.size() != 3)
    return fail(error, path + ".json: global_shift is not [x, y, z]");
  for (int k = 0; k < 3; ++k) {
    if (!g[static_cast<std::size_t>(k)].is_number())
      return fail(error, path + ".json: global_shift is not [x, y, z]");
    shift[k] = g[static_cast<std::size_t>(k)].get<double>();
  }
  if (!shift.allFinite())
    return fail(error, path + ".json: global_shift is not finite");
  return true;
}

/// Splits a blob into positions/normals and extra fields; the positions are
/// read in double, `file_shift` added and the chosen shift subtracted.
bool
blobToCloudData(const pcl::PCLPointCloud2& blob_in,
                const std::string& path,
                CloudData& data,
                std::string* error,
                const ReadOptions& options = ReadOptions(),
                const Eigen::Vector3d& file_shift = Eigen::Vector3d::Zero())
{
  pcl::PCLPointCloud2 blob = blob_in;
  for (auto& f : blob.fields) {
    if (f.name == "nx")
      f.name = "normal_x";
    else if (f.name == "ny")
      f.name = "normal_y";
    else if (f.name == "nz")
      f.name = "normal_z";
  }
  const pcl::PCLPointField* fx = findField(blob, "x");
  const pcl::PCLPointField* fy = findField(blob, "y");
  const pcl::PCLPointField* fz = findField(blob, "z");
  if (!fx || !fy || !fz)
    return fail(error, path + ": no x, y and z fields");
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (n == 0)
    return fail(error, path + ": the file holds no points");
  if (blob.data.size() < n * blob.point_step)
    return fail(error, path + ": truncated point data");
  const pcl::PCLPointField* fn[3] = {findField(blob, "normal_x"),
                                     findField(blob, "normal_y"),
                                     findField(blob, "normal_z")};
  data.has_normals = fn[0] && fn[1] && fn[2];
  const pcl::PCLPointField* fp[3] = {fx, fy, fz};
  for (const auto* f : fp)
    if (f->offset + datatypeSize(f->datatype) > blob.point_step)
      return fail(error, path + ": inconsistent field layout");

  auto& cloud = *data.cloud;
  cloud.resize(n);
  cloud.width = blob.width;
  cloud.height = blob.height;
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3d> xyz(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* row = blob.data.data() + i * blob.point_step;
    for (int k = 0; k < 3; ++k)
      xyz[i][k] = readAsDouble(row + fp[k]->offset, fp[k]->datatype);
    xyz[i] += file_shift;
    pcl::PointNormal& p = cloud[i];
    if (data.has_normals) {
      p.normal_x =
          static_cast<float>(readAsDouble(row + fn[0]->offset, fn[0]->datatype));
      p.normal_y =
          static_cast<float>(readAsDouble(row + fn[1]->offset, fn[1]->datatype));
      p.normal_z =
          static_cast<float>(readAsDouble(row + fn[2]->offset, fn[2]->datatype));
    } else {
      p.normal_x = p.normal_y = p.normal_z = qnan;
    }
    p.curvature = 0.f;
  }
  placePositions(xyz, options, file_shift, data);
  dropFields(blob, {"x", "y", "z", "normal_x", "normal_y", "normal_z"}, data.extra);
  return true;
}

/// The viewpoint of a file (in its own frame) moved into the local frame.
void
setViewpoint(const Eigen::Vector4f& origin,
             const Eigen::Quaternionf& orientation,
             const Eigen::Vector3d& file_shift,
             CloudData& data)
{
  if (origin.head<3>().isZero()) { // PCL's "no viewpoint": kept as is
    data.cloud->sensor_origin_.setZero();
    data.cloud->sensor_orientation_ = orientation;
    return;
  }
  const Eigen::Vector3d o = origin.head<3>().cast<double>() + file_shift - data.shift;
  data.cloud->sensor_origin_ = Eigen::Vector4f(static_cast<float>(o.x()),
                                               static_cast<float>(o.y()),
                                               static_cast<float>(o.z()),
                                               0.f);
  data.cloud->sensor_orientation_ = orientation;
}

// ---------------------------------------------------------------------------
// Text formats.

/// Parses the numbers of one line (whitespace or commas; `#` starts a comment).
/// Returns false with `bad` set to the offending token when a token is not a
/// finite number.
bool
parseNumbers(const std::string& line, std::vector<double>& values, std::string& bad)
{
  values.clear();
  std::string s = line.substr(0, line.find('#'));
  std::replace(s.begin(), s.end(), ',', ' ');
  std::replace(s.begin(), s.end(), '\t', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  std::istringstream in(s);
  std::string token;
  while (in >> token) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || !std::isfinite(v)) {
      bad = token;
      return false;
    }
    values.push_back(v);
  }
  return true;
}

bool
isBlank(const std::string& line)
{
  const std::string s = line.substr(0, line.find('#'));
  return std::all_of(
      s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); });
}

std::string
lineRef(const std::string& path, std::size_t line)
{
  return path + ":" + std::to_string(line);
}

/// Builds the extra blob from named float columns.
void
makeFloatBlob(const std::vector<std::string>& names,
              const std::vector<std::vector<float>>& columns,
              std::size_t n,
              pcl::PCLPointCloud2& blob)
{
  blob = pcl::PCLPointCloud2();
  if (names.empty())
    return;
  for (std::size_t c = 0; c < names.size(); ++c) {
    pcl::PCLPointField f;
    f.name = names[c];
    f.offset = static_cast<std::uint32_t>(4 * c);
    f.datatype = pcl::PCLPointField::FLOAT32;
    f.count = 1;
    blob.fields.push_back(f);
  }
  blob.point_step = static_cast<std::uint32_t>(4 * names.size());
  blob.width = static_cast<std::uint32_t>(n);
  blob.height = 1;
  blob.row_step = blob.point_step * blob.width;
  blob.is_dense = true;
  blob.data.resize(static_cast<std::size_t>(blob.row_step));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < names.size(); ++c)
      std::memcpy(&blob.data[i * blob.point_step + 4 * c], &columns[c][i], 4);
}

bool
readXyz(const std::string& path,
        CloudData& data,
        const ReadOptions& options,
        std::string* error)
{
  std::ifstream in(path);
  if (!in)
    return fail(error, path + ": cannot open");
  std::string line, bad;
  std::vector<double> v;
  std::size_t line_no = 0, columns = 0;
  bool first = true, count_line_allowed = true;
  auto& cloud = *data.cloud;
  cloud.clear();
  std::vector<std::vector<float>> extra_cols;
  std::vector<std::string> extra_names;
  std::vector<Eigen::Vector3d> xyz;
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  while (std::getline(in, line)) {
    ++line_no;
    if (isBlank(line))
      continue;
    if (!parseNumbers(line, v, bad))
      return fail(error,
                  lineRef(path, line_no) + ": '" + bad + "' is not a finite number");
    if (first) {
      // A .pts file may start with the point count alone.
      if (count_line_allowed && v.size() == 1 && v[0] >= 0 &&
          std::floor(v[0]) == v[0]) {
        count_line_allowed = false;
        continue;
      }
      first = false;
      columns = v.size();
      if (columns != 3 && columns != 4 && columns != 6 && columns != 7)
        return fail(error,
                    lineRef(path, line_no) +
                        ": expected 3 (x y z), 4 (x y z intensity), "
                        "6 (x y z nx ny nz) or 7 (x y z intensity r g "
                        "b) columns, found " +
                        std::to_string(columns));
      data.has_normals = columns == 6;
      if (columns == 4)
        extra_names = {"intensity"};
      else if (columns == 7)
        extra_names = {"intensity", "r", "g", "b"};
      extra_cols.resize(extra_names.size());
    }
    if (v.size() != columns)
      return fail(error,
                  lineRef(path, line_no) + ": expected " + std::to_string(columns) +
                      " columns, found " + std::to_string(v.size()));
    pcl::PointNormal p;
    xyz.emplace_back(v[0], v[1], v[2]);
    if (columns == 6) {
      p.normal_x = static_cast<float>(v[3]);
      p.normal_y = static_cast<float>(v[4]);
      p.normal_z = static_cast<float>(v[5]);
    } else {
      p.normal_x = p.normal_y = p.normal_z = qnan;
    }
    p.curvature = 0.f;
    for (std::size_t c = 0; c < extra_names.size(); ++c)
      extra_cols[c].push_back(static_cast<float>(v[3 + c]));
    cloud.push_back(p);
  }
  if (in.bad())
    return fail(error, path + ": read error");
  if (cloud.empty())
    return fail(error, path + ": the file holds no points");
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  placePositions(xyz, options, Eigen::Vector3d::Zero(), data);
  makeFloatBlob(extra_names, extra_cols, cloud.size(), data.extra);
  return true;
}

/// Parses a 1-based (or negative, relative) OBJ index into 0-based.
bool
objIndex(const std::string& token, std::size_t count, long& out)
{
  if (token.empty())
    return false;
  char* end = nullptr;
  const long v = std::strtol(token.c_str(), &end, 10);
  if (*end != '\0' || v == 0)
    return false;
  out = v > 0 ? v - 1 : static_cast<long>(count) + v;
  return out >= 0 && out < static_cast<long>(count);
}

bool
readObj(const std::string& path,
        CloudData& data,
        const ReadOptions& options,
        std::string* error)
{
  std::ifstream in(path);
  if (!in)
    return fail(error, path + ": cannot open");
  std::string line, bad, tag;
  std::vector<double> v;
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3f> normals_in;
  std::vector<long> normal_of_vertex;
  std::vector<pcl::Vertices> faces;
  bool face_normals = false;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (isBlank(line))
      continue;
    std::istringstream ls(line.substr(0, line.find('#')));
    ls >> tag;
    std::string rest;
    std::getline(ls, rest);
    if (tag == "v" || tag == "vn") {
      if (!parseNumbers(rest, v, bad))
        return fail(error,
                    lineRef(path, line_no) + ": '" + bad + "' is not a finite number");
      if (v.size() < 3)
        return fail(error,
                    lineRef(path, line_no) + ": '" + tag + "' needs 3 coordinates");
      if (tag == "v")
        positions.emplace_back(v[0], v[1], v[2]);
      else
        normals_in.push_back(Eigen::Vector3d(v[0], v[1], v[2]).cast<float>());
    } else if (tag == "f") {
      std::istringstream fs_(rest);
      std::string corner;
      pcl::Vertices face;
      while (fs_ >> corner) {
        const std::string vi = corner.substr(0, corner.find('/'));
        long idx = 0;
        if (!objIndex(vi, positions.size(), idx))
          return fail(error,
                      lineRef(path, line_no) + ": bad vertex index '" + vi + "'");
        face.vertices.push_back(static_cast<pcl::index_t>(idx));
        const auto s2 = corner.rfind('/');
        if (s2 != std::string::npos && corner.find('/') != s2 + 0 &&
            std::count(corner.begin(), corner.end(), '/') == 2) {
          long ni = 0;
          if (objIndex(corner.substr(s2 + 1), normals_in.size(), ni)) {
            if (normal_of_vertex.size() < positions.size())
              normal_of_vertex.resize(positions.size(), -1);
            normal_of_vertex[static_cast<std::size_t>(idx)] = ni;
            face_normals = true;
          }
        }
      }
      if (face.vertices.size() < 3)
        return fail(error, lineRef(path, line_no) + ": a face needs 3 vertices");
      faces.push_back(face);
    }
    // Other tags (vt, g, o, s, usemtl, mtllib, l, ...) carry nothing LOCUS uses.
  }
  if (in.bad())
    return fail(error, path + ": read error");
  if (positions.empty())
    return fail(error, path + ": the file holds no vertices");
  auto& cloud = *data.cloud;
  cloud.resize(positions.size());
  cloud.width = static_cast<std::uint32_t>(positions.size());
  cloud.height = 1;
  cloud.is_dense = true;
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  data.has_normals =
      face_normals || (!normals_in.empty() && normals_in.size() == positions.size());
  normal_of_vertex.resize(positions.size(), -1);
  for (std::size_t i = 0; i < positions.size(); ++i) {
    auto& p = cloud[i];
    Eigen::Vector3f n(qnan, qnan, qnan);
    if (face_normals && normal_of_vertex[i] >= 0)
      n = normals_in[static_cast<std::size_t>(normal_of_vertex[i])];
    else if (!face_normals && data.has_normals)
      n = normals_in[i];
    p.getNormalVector3fMap() = n;
    p.curvature = 0.f;
  }
  placePositions(positions, options, Eigen::Vector3d::Zero(), data);
  data.faces = std::move(faces);
  data.extra = pcl::PCLPointCloud2();
  return true;
}

bool
readOff(const std::string& path,
        CloudData& data,
        const ReadOptions& options,
        std::string* error)
{
  std::ifstream in(path);
  if (!in)
    return fail(error, path + ": cannot open");
  std::string line, bad;
  std::size_t line_no = 0;
  std::vector<double> v;
  // Header keyword.
  std::string keyword;
  std::vector<double> counts;
  while (std::getline(in, line)) {
    ++line_no;
    if (isBlank(line))
      continue;
    std::istringstream ls(line.substr(0, line.find('#')));
    ls >> keyword;
    std::string rest;
    std::getline(ls, rest);
    if (keyword.size() < 3 || keyword.substr(keyword.size() - 3) != "OFF")
      return fail(error, lineRef(path, line_no) + ": not an OFF file (no OFF header)");
    if (!isBlank(rest) && !parseNumbers(rest, counts, bad))
      return fail(error, lineRef(path, line_no) + ": bad counts");
    break;
  }
  if (keyword.empty())
    return fail(error, path + ": empty file");
  const bool with_normals = keyword.find('N') != std::string::npos;
  const bool with_colors = keyword.find('C') != std::string::npos;
  while (counts.empty() && std::getline(in, line)) {
    ++line_no;
    if (isBlank(line))
      continue;
    if (!parseNumbers(line, counts, bad))
      return fail(error, lineRef(path, line_no) + ": bad counts '" + bad + "'");
  }
  if (counts.size() < 2 || counts[0] < 0 || counts[1] < 0)
    return fail(error, lineRef(path, line_no) + ": expected vertex and face counts");
  // Each vertex and face takes at least two bytes of the file: a count beyond
  // that is a lie, refused before anything is allocated (or a double too
  // large for an integer is converted).
  std::error_code size_error;
  const double bytes = double(fs::file_size(path, size_error));
  for (int k = 0; k < 2; ++k)
    if (counts[std::size_t(k)] != std::floor(counts[std::size_t(k)]) ||
        counts[std::size_t(k)] > bytes / 2)
      return fail(error,
                  lineRef(path, line_no) + ": the " + (k == 0 ? "vertex" : "face") +
                      " count is not a whole number the file can hold");
  const auto nv = static_cast<std::size_t>(counts[0]);
  const auto nf = static_cast<std::size_t>(counts[1]);
  if (nv == 0)
    return fail(error, path + ": the file holds no vertices");
  auto& cloud = *data.cloud;
  cloud.clear();
  cloud.reserve(nv);
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  const std::size_t need = with_normals ? 6 : 3;
  std::vector<Eigen::Vector3d> xyz;
  while (cloud.size() < nv && std::getline(in, line)) {
    ++line_no;
    if (isBlank(line))
      continue;
    if (!parseNumbers(line, v, bad))
      return fail(error,
                  lineRef(path, line_no) + ": '" + bad + "' is not a finite number");
    if (v.size() < need)
      return fail(error,
                  lineRef(path, line_no) + ": a vertex needs " + std::to_string(need) +
                      " numbers, found " + std::to_string(v.size()));
    (void)with_colors; // colours after the coordinates are ignored
    pcl::PointNormal p;
    xyz.emplace_back(v[0], v[1], v[2]);
    if (with_normals) {
      p.normal_x = static_cast<float>(v[3]);
      p.normal_y = static_cast<float>(v[4]);
      p.normal_z = static_cast<float>(v[5]);
    } else {
      p.normal_x = p.normal_y = p.normal_z = qnan;
    }
    p.curvature = 0.f;
    cloud.push_back(p);
  }
  if (cloud.size() < nv)
    return fail(error,
                path + ": truncated: " + std::to_string(cloud.size()) + " of " +
                    std::to_string(nv) + " vertices");
  data.faces.clear();
  while (data.faces.size() < nf && std::getline(in, line)) {
    ++line_no;
    if (isBlank(line))
      continue;
    if (!parseNumbers(line, v, bad))
      return fail(error, lineRef(path, line_no) + ": bad face '" + bad + "'");
    if (v.empty() || v[0] < 3 || v[0] != std::floor(v[0]) ||
        double(v.size()) < 1.0 + v[0])
      return fail(error, lineRef(path, line_no) + ": bad face");
    pcl::Vertices face;
    for (std::size_t k = 1; k <= static_cast<std::size_t>(v[0]); ++k) {
      if (v[k] < 0 || v[k] >= static_cast<double>(nv))
        return fail(error, lineRef(path, line_no) + ": face index out of range");
      face.vertices.push_back(static_cast<pcl::index_t>(v[k]));
    }
    data.faces.push_back(face);
  }
  if (data.faces.size() < nf)
    return fail(error,
                path + ": truncated: " + std::to_string(data.faces.size()) + " of " +
                    std::to_string(nf) + " faces");
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  placePositions(xyz, options, Eigen::Vector3d::Zero(), data);
  data.has_normals = with_normals;
  data.extra = pcl::PCLPointCloud2();
  return true;
}

bool
writeXyzText(const std::string& path,
             const pcl::PCLPointCloud2& blob,
             const Eigen::Vector3d& shift,
             std::string* error)
{
  std::vector<double> c[3], nrm[3];
  const char* names[3] = {"x", "y", "z"};
  const char* normal_names[3] = {"normal_x", "normal_y", "normal_z"};
  bool has_normals = true;
  for (int k = 0; k < 3; ++k) {
    if (!readField(blob, names[k], c[k]))
      return fail(error, path + ": no x, y and z fields");
    has_normals = readField(blob, normal_names[k], nrm[k]) && has_normals;
  }
  // The format has no "missing": normals only when every one is finite.
  for (int k = 0; k < 3 && has_normals; ++k)
    has_normals = std::all_of(
        nrm[k].begin(), nrm[k].end(), [](double v) { return std::isfinite(v); });
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f)
    return fail(error, path + ": cannot open for writing");
  // Float coordinates need 9 digits; shifted ones are doubles in the original
  // frame (15 digits: 6e6 to the nanometre).
  const char* fmt = shift.isZero() ? "%.9g %.9g %.9g" : "%.15g %.15g %.15g";
  bool ok = true;
  for (std::size_t i = 0; i < c[0].size() && ok; ++i) {
    int r = std::fprintf(
        f, fmt, c[0][i] + shift.x(), c[1][i] + shift.y(), c[2][i] + shift.z());
    if (r >= 0 && has_normals)
      r = std::fprintf(f, " %.9g %.9g %.9g", nrm[0][i], nrm[1][i], nrm[2][i]);
    if (r >= 0)
      r = std::fprintf(f, "\n");
    ok = r >= 0;
  }
  if (std::fclose(f) != 0)
    ok = false;
  if (!ok)
    return fail(error, path + ": write error");
  return true;
}

const char*
plyTypeName(std::uint8_t datatype)
{
  switch (datatype) {
  case pcl::PCLPointField::INT8:
    return "char";
  case pcl::PCLPointField::UINT8:
    return "uchar";
  case pcl::PCLPointField::INT16:
    return "short";
  case pcl::PCLPointField::UINT16:
    return "ushort";
  case pcl::PCLPointField::INT32:
    return "int";
  case pcl::PCLPointField::UINT32:
    return "uint";
  case pcl::PCLPointField::FLOAT32:
    return "float";
  case pcl::PCLPointField::FLOAT64:
    return "double";
  default:
    return nullptr;
  }
}

/// An ASCII PLY of a packed blob: one vertex property per field (fields with
/// several values as name_0, name_1, ...), every value with its full precision.
bool
writePlyAscii(const std::string& path,
              const pcl::PCLPointCloud2& blob,
              std::string* error)
{
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f)
    return fail(error, path + ": cannot open for writing");
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  std::fprintf(f, "ply\nformat ascii 1.0\ncomment LOCUS generated\n");
  if (blob.height > 1)
    std::fprintf(
        f, "obj_info num_cols %u\nobj_info num_rows %u\n", blob.width, blob.height);
  std::fprintf(f, "element vertex %zu\n", n);
  for (const auto& field : blob.fields) {
    const char* type = plyTypeName(field.datatype);
    const std::uint32_t count = std::max<std::uint32_t>(field.count, 1);
    for (std::uint32_t c = 0; c < count && type; ++c)
      std::fprintf(f,
                   count > 1 ? "property %s %s_%u\n" : "property %s %s\n",
                   type,
                   field.name.c_str(),
                   c);
  }
  bool ok = std::fprintf(f, "end_header\n") >= 0;
  for (std::size_t i = 0; i < n && ok; ++i) {
    const std::uint8_t* row = blob.data.data() + i * blob.point_step;
    bool first = true;
    for (const auto& field : blob.fields) {
      if (!plyTypeName(field.datatype))
        continue;
      const std::size_t size = datatypeSize(field.datatype);
      for (std::uint32_t c = 0; c < std::max<std::uint32_t>(field.count, 1); ++c) {
        const double v = readAsDouble(row + field.offset + c * size, field.datatype);
        const char* fmt = field.datatype == pcl::PCLPointField::FLOAT64   ? "%s%.17g"
                          : field.datatype == pcl::PCLPointField::FLOAT32 ? "%s%.9g"
                                                                          : "%s%.0f";
        ok = ok && std::fprintf(f, fmt, first ? "" : " ", v) >= 0;
        first = false;
      }
    }
    ok = ok && std::fprintf(f, "\n") >= 0;
  }
  if (std::fclose(f) != 0)
    ok = false;
  if (!ok)
    return fail(error, path + ": write error");
  return true;
}

/// Digits of an ASCII PCD: 17 when a field is double (GPS time, far
/// coordinates), else 9 (every float exactly).
int
asciiDigits(const pcl::PCLPointCloud2& blob)
{
  for (const auto& f : blob.fields)
    if (f.datatype == pcl::PCLPointField::FLOAT64)
      return 17;
  return 9;
}

/// `blob` with x y z replaced by double coordinates plus `shift` (first).
bool
shiftedCoordinates(const pcl::PCLPointCloud2& blob,
                   const Eigen::Vector3d& shift,
                   pcl::PCLPointCloud2& out,
                   std::string* error)
{
  std::vector<double> c[3];
  const char* names[3] = {"x", "y", "z"};
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  BlobBuilder b(n);
  int f[3];
  for (int k = 0; k < 3; ++k) {
    if (!readField(blob, names[k], c[k]))
      return fail(error, "no x, y and z fields to shift");
    f[k] = b.addField(names[k], pcl::PCLPointField::FLOAT64);
  }
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k)
      b.set(i, f[k], c[k][i] + shift[k]);
  pcl::PCLPointCloud2 xyz = b.release(), rest;
  xyz.width = blob.width;
  xyz.height = blob.height;
  xyz.row_step = xyz.point_step * xyz.width;
  dropFields(blob, {"x", "y", "z"}, rest);
  if (rest.fields.empty()) {
    out = xyz;
    return true;
  }
  rest.width = blob.width;
  rest.height = blob.height;
  rest.row_step = rest.point_step * rest.width;
  if (!pcl::concatenateFields(xyz, rest, out))
    return fail(error, "cannot shift the coordinates");
  return true;
}

/// Writes (or updates) the sidecar `path.json` with the global shift of a
/// `.pcd`; a zero shift removes the key (and a sidecar left empty).
bool
writeShiftSidecar(const std::string& path,
                  const Eigen::Vector3d& shift,
                  std::string* error)
{
  const std::string side_path = path + ".json";
  nlohmann::json side = nlohmann::json::object();
  {
    std::ifstream in(side_path);
    if (in) {
      side = nlohmann::json::parse(in, nullptr, false);
      if (side.is_discarded() || !side.is_object())
        side = nlohmann::json::object();
    } else if (shift.isZero()) {
      return true;
    }
  }
  std::error_code ec;
  if (shift.isZero()) {
    if (!side.contains("global_shift"))
      return true;
    side.erase("global_shift");
    side.erase("global_shift_note");
    if (side.empty()) {
      fs::remove(side_path, ec);
      return true;
    }
  } else {
    side["global_shift"] = {shift.x(), shift.y(), shift.z()};
    side["global_shift_note"] =
        "x y z of the .pcd are local: add global_shift for the original coordinates";
  }
  const std::string tmp = side_path + ".locus-tmp";
  {
    std::ofstream out(tmp);
    out << side.dump(2) << "\n";
    if (!out)
      return fail(error, side_path + ": cannot write the sidecar");
  }
  fs::rename(tmp, side_path, ec);
  if (ec)
    return fail(error, side_path + ": cannot write the sidecar (" + ec.message() + ")");
  return true;
}

} // namespace

// ---------------------------------------------------------------------------

Format
formatFromPath(const std::string& path)
{
  const std::string ext = lowerExtension(path);
  if (ext == ".pcd")
    return Format::Pcd;
  if (ext == ".ply")
    return Format::Ply;
  if (ext == ".xyz" || ext == ".pts" || ext == ".txt")
    return Format::Xyz;
  if (ext == ".obj")
    return Format::Obj;
  if (ext == ".off")
    return Format::Off;
  if (ext == ".vtk")
    return Format::Vtk;
  if (ext == ".las")
    return Format::Las;
  if (ext == ".laz")
    return Format::Laz;
  if (ext == ".dxf")
    return Format::Dxf;
  return Format::Unknown;
}

const char*
formatName(Format format)
{
  switch (format) {
  case Format::Pcd:
    return "pcd";
  case Format::Ply:
    return "ply";
  case Format::Xyz:
    return "xyz";
  case Format::Obj:
    return "obj";
  case Format::Off:
    return "off";
  case Format::Vtk:
    return "vtk";
  case Format::Las:
    return "las";
  case Format::Laz:
    return "laz";
  case Format::Dxf:
    return "dxf";
  default:
    return "unknown";
  }
}

Eigen::Vector3d
chooseShift(const Eigen::AlignedBox3d& bounds,
            const ReadOptions& options,
            const Eigen::Vector3d& file_shift)
{
  switch (options.shift_mode) {
  case ShiftMode::None:
    return Eigen::Vector3d::Zero();
  case ShiftMode::Given:
    return options.shift;
  default:
    break;
  }
  if (!file_shift.isZero())
    return file_shift; // the file is already local: keep its frame exactly
  if (bounds.isEmpty())
    return Eigen::Vector3d::Zero();
  const double far =
      std::max(bounds.min().cwiseAbs().maxCoeff(), bounds.max().cwiseAbs().maxCoeff());
  if (!(far > options.auto_threshold))
    return Eigen::Vector3d::Zero();
  const double unit = options.auto_round > 0 ? options.auto_round : 1.0;
  Eigen::Vector3d shift;
  for (int k = 0; k < 3; ++k) // halves first: the sum may overflow
    shift[k] =
        std::round((0.5 * bounds.min()[k] + 0.5 * bounds.max()[k]) / unit) * unit;
  // Coordinates near the double range's end give no usable shift: none (the
  // points beyond float's range become non-finite points).
  return shift.allFinite() ? shift : Eigen::Vector3d::Zero();
}

bool
readCloud(const std::string& path, CloudData& data, std::string* error)
{
  return readCloud(path, data, ReadOptions(), error);
}

namespace {

bool
readPcd(const std::string& path,
        CloudData& data,
        const ReadOptions& options,
        std::string* error)
{
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  Eigen::Vector3d file_shift;
  if (!sidecarShift(path, file_shift, error))
    return false;
  if (!detail::readPcd(path, blob, origin, orientation, error))
    return false;
  if (!blobToCloudData(blob, path, data, error, options, file_shift))
    return false;
  setViewpoint(origin, orientation, file_shift, data);
  return true;
}

bool
readPlyCloud(const std::string& path,
             CloudData& data,
             const ReadOptions& options,
             std::string* error)
{
  detail::PlyContent ply;
  if (!detail::readPly(path, ply, error))
    return false;
  if (!blobToCloudData(ply.vertices, path, data, error, options))
    return false;
  data.faces = std::move(ply.faces);
  setViewpoint(ply.origin, ply.orientation, Eigen::Vector3d::Zero(), data);
  return true;
}

} // namespace

bool
readCloud(const std::string& path,
          CloudData& data,
          const ReadOptions& options,
          std::string* error)
{
  data = CloudData();
  const Format format = formatFromPath(path);
  if (format == Format::Unknown || format == Format::Vtk || format == Format::Dxf)
    return fail(error,
                path + ": unknown input extension '" + lowerExtension(path) +
                    "' (expected .pcd .ply .xyz .pts .txt .las .obj .off)");
  if (format == Format::Laz)
    return fail(error,
                path + ": compressed LAS is not supported; decompress with laszip");
  if (options.shift_mode == ShiftMode::Given && !options.shift.allFinite())
    return fail(error, path + ": the given shift is not finite");
  std::error_code ec;
  if (!fs::exists(path, ec))
    return fail(error, path + ": no such file");
  if (fs::is_directory(path, ec))
    return fail(error, path + ": is a folder");
  const auto size = fs::file_size(path, ec);
  if (ec || size == 0)
    return fail(error, path + ": empty file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe)
      return fail(error, path + ": cannot open (permission denied?)");
  }
  data.format = format;
  switch (format) {
  case Format::Pcd:
    return readPcd(path, data, options, error);
  case Format::Ply:
    return readPlyCloud(path, data, options, error);
  case Format::Las: {
    pcl::PCLPointCloud2 blob;
    return detail::readLas(path, blob, error) &&
           blobToCloudData(blob, path, data, error, options);
  }
  case Format::Xyz:
    return readXyz(path, data, options, error);
  case Format::Obj:
    return readObj(path, data, options, error);
  case Format::Off:
    return readOff(path, data, options, error);
  default:
    return fail(error, path + ": unsupported format");
  }
}

std::vector<std::string>
fieldNames(const pcl::PCLPointCloud2& blob)
{
  std::vector<std::string> names;
  for (const auto& f : blob.fields)
    if (f.name != "_" && !f.name.empty())
      names.push_back(f.name);
  return names;
}

namespace {
void
copyFields(const pcl::PCLPointCloud2& in,
           const std::vector<const pcl::PCLPointField*>& keep,
           pcl::PCLPointCloud2& out)
{
  out = pcl::PCLPointCloud2();
  out.header = in.header;
  out.width = in.width;
  out.height = in.height;
  out.is_bigendian = in.is_bigendian;
  out.is_dense = in.is_dense;
  if (keep.empty()) {
    out.width = 0;
    out.height = 0;
    return;
  }
  std::uint32_t offset = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> copies; // src offset, size
  for (const auto* f : keep) {
    pcl::PCLPointField g = *f;
    g.offset = offset;
    const auto bytes = static_cast<std::uint32_t>(datatypeSize(f->datatype) *
                                                  std::max<std::uint32_t>(f->count, 1));
    out.fields.push_back(g);
    copies.emplace_back(f->offset, bytes);
    offset += bytes;
  }
  out.point_step = offset;
  out.row_step = out.point_step * out.width;
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  out.data.resize(n * out.point_step);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* src = in.data.data() + i * in.point_step;
    std::uint8_t* dst = out.data.data() + i * out.point_step;
    std::uint32_t o = 0;
    for (const auto& c : copies) {
      if (c.first + c.second <= in.point_step)
        std::memcpy(dst + o, src + c.first, c.second);
      o += c.second;
    }
  }
}
} // namespace

void
selectFields(const pcl::PCLPointCloud2& in,
             const std::vector<std::string>& names,
             pcl::PCLPointCloud2& out)
{
  std::vector<const pcl::PCLPointField*> keep;
  for (const auto& name : names)
    if (const auto* f = findField(in, name))
      keep.push_back(f);
  copyFields(in, keep, out);
}

void
dropFields(const pcl::PCLPointCloud2& in,
           const std::vector<std::string>& names,
           pcl::PCLPointCloud2& out)
{
  std::vector<const pcl::PCLPointField*> keep;
  for (const auto& f : in.fields) {
    if (f.name == "_" || f.name.empty() || datatypeSize(f.datatype) == 0)
      continue;
    if (std::find(names.begin(), names.end(), f.name) != names.end())
      continue;
    keep.push_back(&f);
  }
  copyFields(in, keep, out);
}

bool
writeBlob(const std::string& path,
          const pcl::PCLPointCloud2& blob,
          std::string* error,
          bool binary,
          const Eigen::Vector4f& origin,
          const Eigen::Quaternionf& orientation,
          const Eigen::Vector3d& shift)
{
  const Format format = formatFromPath(path);
  if (format != Format::Pcd && format != Format::Ply && format != Format::Xyz)
    return fail(error,
                path + ": unknown output extension '" + lowerExtension(path) +
                    "' (expected .pcd .ply .xyz)");
  if (static_cast<std::size_t>(blob.width) * blob.height == 0)
    return fail(error, path + ": refusing to write an empty cloud");
  if (!checkWritableTarget(path, error))
    return false;
  const std::string tmp = temporaryPath(path);
  bool ok = false;
  // Packed, without padding fields: PCL's typed-to-blob conversion of some
  // types (PointXYZRGBNormal) yields padding with negative counts otherwise.
  pcl::PCLPointCloud2 packed;
  dropFields(blob, {}, packed);
  if (!shift.allFinite())
    return fail(error, path + ": the shift is not finite");
  if (format == Format::Ply && !shift.isZero()) {
    pcl::PCLPointCloud2 original;
    if (!shiftedCoordinates(packed, shift, original, error))
      return false;
    packed = std::move(original);
  }
  if (format == Format::Pcd) {
    pcl::PCDWriter writer;
    ok = (binary ? writer.writeBinary(tmp, packed, origin, orientation)
                 : writer.writeASCII(
                       tmp, packed, origin, orientation, asciiDigits(packed))) == 0;
  } else if (format == Format::Ply) {
    pcl::PCLPointCloud2& renamed = packed;
    for (auto& f : renamed.fields) {
      if (f.name == "normal_x")
        f.name = "nx";
      else if (f.name == "normal_y")
        f.name = "ny";
      else if (f.name == "normal_z")
        f.name = "nz";
    }
    pcl::PLYWriter writer;
    // PCL 1.13's ASCII writer prints 6 digits whatever the precision asked:
    // LOCUS writes ASCII PLY itself, 9 digits for floats, 17 for doubles.
    ok = binary ? writer.writeBinary(tmp, renamed, origin, orientation, false) == 0
                : writePlyAscii(tmp, renamed, error);
  } else {
    ok = writeXyzText(tmp, blob, shift, error);
  }
  if (!ok && (!error || error->empty()))
    fail(error, path + ": write failed");
  if (!commit(tmp, path, ok, error))
    return false;
  return format != Format::Pcd || writeShiftSidecar(path, shift, error);
}

bool
mergeFields(const pcl::PCLPointCloud2& base,
            const pcl::PCLPointCloud2& extra,
            pcl::PCLPointCloud2& out,
            std::string* error)
{
  const std::size_t rows = static_cast<std::size_t>(base.width) * base.height;
  if (extra.fields.empty()) {
    out = base;
    return true;
  }
  if (static_cast<std::size_t>(extra.width) * extra.height != rows)
    return fail(
        error,
        "extra fields have " +
            std::to_string(static_cast<std::size_t>(extra.width) * extra.height) +
            " rows for " + std::to_string(rows) + " points");
  // A clash of another type is a foreign field: kept as input_<name>.
  pcl::PCLPointCloud2 renamed = extra;
  for (auto& f : renamed.fields) {
    const pcl::PCLPointField* own = findField(base, f.name);
    if (own && (own->datatype != f.datatype || own->count != f.count)) {
      std::string name = "input_" + f.name;
      while (findField(base, name) || findField(extra, name))
        name = "input_" + name;
      f.name = name;
    }
  }
  pcl::PCLPointCloud2 extra_only;
  dropFields(renamed, fieldNames(base), extra_only);
  if (extra_only.fields.empty()) {
    out = base;
    return true;
  }
  extra_only.width = base.width;
  extra_only.height = base.height;
  extra_only.row_step = extra_only.point_step * extra_only.width;
  // PCL's concatenateFields lays out its second argument's fields first: with
  // base second, LOCUS's own fields (x y z first) lead and the carried ones
  // follow, the order pcl_viewer numbers its colour handlers in.
  if (!pcl::concatenateFields(extra_only, base, out))
    return fail(error, "cannot merge extra fields");
  out.header = base.header;
  out.is_dense = base.is_dense;
  return true;
}

template <typename PointT>
bool
toBlob(const pcl::PointCloud<PointT>& cloud,
       const pcl::PCLPointCloud2* extra,
       pcl::PCLPointCloud2& blob,
       std::string* error)
{
  pcl::PCLPointCloud2 own;
  {
    pcl::PCLPointCloud2 raw;
    pcl::toPCLPointCloud2(cloud, raw);
    dropFields(raw, {}, own); // packed, no padding
    own.header = raw.header;
  }
  if (!extra || extra->fields.empty()) {
    blob = own;
    return true;
  }
  return mergeFields(own, *extra, blob, error);
}

template <typename PointT>
bool
writeCloud(const std::string& path,
           const pcl::PointCloud<PointT>& cloud,
           const pcl::PCLPointCloud2* extra,
           std::string* error,
           bool binary,
           const Eigen::Vector3d& shift)
{
  pcl::PCLPointCloud2 blob;
  if (!toBlob(cloud, extra, blob, error))
    return false;
  return writeBlob(path,
                   blob,
                   error,
                   binary,
                   cloud.sensor_origin_,
                   cloud.sensor_orientation_,
                   shift);
}

#define LOCUS_INSTANTIATE_IO(T)                                         \
  template LOCUS_EXPORTS bool toBlob<T>(const pcl::PointCloud<T>&,      \
                                        const pcl::PCLPointCloud2*,     \
                                        pcl::PCLPointCloud2&,           \
                                        std::string*);                  \
  template LOCUS_EXPORTS bool writeCloud<T>(const std::string&,         \
                                            const pcl::PointCloud<T>&,  \
                                            const pcl::PCLPointCloud2*, \
                                            std::string*,               \
                                            bool,                       \
                                            const Eigen::Vector3d&);

LOCUS_INSTANTIATE_IO(pcl::PointXYZ)
LOCUS_INSTANTIATE_IO(pcl::PointNormal)
LOCUS_INSTANTIATE_IO(pcl::PointXYZRGBNormal)
LOCUS_INSTANTIATE_IO(locus::PointCurvature)

} // namespace io
} // namespace locus

namespace locus {
namespace io {

BlobBuilder::BlobBuilder(std::size_t rows) : rows_(rows)
{
  blob_.width = static_cast<std::uint32_t>(rows);
  blob_.height = 1;
  blob_.is_dense = true;
}

int
BlobBuilder::addField(const std::string& name, std::uint8_t datatype)
{
  pcl::PCLPointField f;
  f.name = name;
  f.datatype = datatype;
  f.count = 1;
  f.offset = blob_.point_step;
  blob_.point_step += static_cast<std::uint32_t>(datatypeSize(datatype));
  blob_.fields.push_back(f);
  laid_out_ = false;
  return static_cast<int>(blob_.fields.size()) - 1;
}

void
BlobBuilder::layout()
{
  if (laid_out_)
    return;
  blob_.row_step = blob_.point_step * blob_.width;
  blob_.data.assign(rows_ * blob_.point_step, 0);
  laid_out_ = true;
}

void
BlobBuilder::set(std::size_t row, int field, double value)
{
  layout();
  const auto& f = blob_.fields[static_cast<std::size_t>(field)];
  std::uint8_t* ptr = blob_.data.data() + row * blob_.point_step + f.offset;
  switch (f.datatype) {
  case pcl::PCLPointField::INT8: {
    const auto v = static_cast<std::int8_t>(value);
    std::memcpy(ptr, &v, 1);
    break;
  }
  case pcl::PCLPointField::UINT8: {
    const auto v = static_cast<std::uint8_t>(value);
    std::memcpy(ptr, &v, 1);
    break;
  }
  case pcl::PCLPointField::INT16: {
    const auto v = static_cast<std::int16_t>(value);
    std::memcpy(ptr, &v, 2);
    break;
  }
  case pcl::PCLPointField::UINT16: {
    const auto v = static_cast<std::uint16_t>(value);
    std::memcpy(ptr, &v, 2);
    break;
  }
  case pcl::PCLPointField::INT32: {
    const auto v = static_cast<std::int32_t>(value);
    std::memcpy(ptr, &v, 4);
    break;
  }
  case pcl::PCLPointField::UINT32: {
    const auto v = static_cast<std::uint32_t>(value);
    std::memcpy(ptr, &v, 4);
    break;
  }
  case pcl::PCLPointField::FLOAT32: {
    const auto v = static_cast<float>(value);
    std::memcpy(ptr, &v, 4);
    break;
  }
  case pcl::PCLPointField::FLOAT64:
    std::memcpy(ptr, &value, 8);
    break;
  default:
    break;
  }
}

pcl::PCLPointCloud2
BlobBuilder::release()
{
  layout();
  pcl::PCLPointCloud2 out;
  std::swap(out, blob_);
  blob_ = pcl::PCLPointCloud2();
  rows_ = 0;
  laid_out_ = false;
  return out;
}

bool
hasLocusFlags(const pcl::PCLPointCloud2& blob)
{
  const pcl::PCLPointField* f = findField(blob, "flags");
  return f && f->datatype == pcl::PCLPointField::UINT32 && f->count == 1;
}

bool
readField(const pcl::PCLPointCloud2& blob,
          const std::string& name,
          std::vector<double>& values)
{
  const pcl::PCLPointField* f = findField(blob, name);
  values.clear();
  if (!f)
    return false;
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step ||
      f->offset + datatypeSize(f->datatype) > blob.point_step)
    return false;
  values.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    values[i] =
        readAsDouble(blob.data.data() + i * blob.point_step + f->offset, f->datatype);
  return true;
}

} // namespace io
} // namespace locus
