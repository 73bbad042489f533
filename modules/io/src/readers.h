// Internal readers of the I/O module that PCL has no working equivalent of:
// PLY (PCL's PLYReader rejects or mis-sizes files with elements it does not
// expect, and loops on some malformed ones) and LAS (no library on Debian 12).
#pragma once

#include <pcl/PCLPointCloud2.h>
#include <pcl/Vertices.h>

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace locus {
namespace io {
namespace detail {

/// What a PLY file holds that LOCUS uses.
struct PlyContent
{
  /// Every scalar property of the `vertex` element under its own name and type
  /// (host byte order); organized as `obj_info num_cols / num_rows` say.
  pcl::PCLPointCloud2 vertices;
  /// The `vertex_indices` (or `vertex_index`) lists of the `face` element.
  std::vector<pcl::Vertices> faces;
  /// The `camera` element's `view_px/py/pz` and axes, when present.
  Eigen::Vector4f origin{Eigen::Vector4f::Zero()};
  Eigen::Quaternionf orientation{Eigen::Quaternionf::Identity()};
};

/// \brief Reads a PLY file (ascii, binary_little_endian, binary_big_endian) by
/// its header: every element is sized from its properties (lists included) and
/// skipped unless it is `vertex`, `face` or `camera`. Fails with one line when
/// the header is malformed or the data does not match the elements' sizes.
bool readPly(const std::string& path, PlyContent& out, std::string* error);

/// \brief Reads an uncompressed LAS file (1.0 to 1.4, point formats 0 to 10):
/// `x y z` (double, scale and offset applied), `intensity`, `return_number`,
/// `number_of_returns`, `classification`, and `gps_time`, `red green blue`,
/// `nir` where the point format has them. Fails with one line on a bad header,
/// a compressed file, or a point count the file does not hold.
bool readLas(const std::string& path, pcl::PCLPointCloud2& out, std::string* error);

/// \brief Reads a PCD file: the header parsed and checked against itself and
/// the file's size (before anything is allocated), ASCII and binary bodies
/// read here, binary_compressed decompressed by PCL once its sizes are
/// checked. `origin` and `orientation` from VIEWPOINT. Fails with one line.
bool readPcd(const std::string& path,
             pcl::PCLPointCloud2& blob,
             Eigen::Vector4f& origin,
             Eigen::Quaternionf& orientation,
             std::string* error);
/// \brief Reads the POINTS and POLYGONS of an ASCII legacy VTK POLYDATA file
/// (4.2 or 5.1 cell layout; VERTICES, POINT_DATA and CELL_DATA arrays are
/// read and dropped; LINES or strips refused). Fails with one line on any
/// malformed, truncated or lying content (LOCUS's parser: VTK's own reader
/// crashes on some).
bool readVtkMesh(const std::string& path,
                 std::vector<Eigen::Vector3f>& points,
                 std::vector<pcl::Vertices>& faces,
                 std::string* error);
} // namespace detail
} // namespace io
} // namespace locus
