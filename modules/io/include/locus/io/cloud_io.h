/// \file cloud_io.h
/// \brief Reading and writing clouds in every format LOCUS accepts.
/// \ingroup io
///
/// Inputs: `.pcd` (any PCL layout, binary_compressed included), `.ply` (ASCII or
/// binary of either byte order, any elements before and after `vertex`: points
/// with or without normals, or mesh vertices and faces), `.xyz` / `.pts` /
/// `.txt` (`x y z [nx ny nz]` per line, whitespace or commas, `#` comments),
/// uncompressed `.las` (LAS 1.0 to 1.4, point formats 0 to 10), and the
/// vertices (and vertex normals) of `.obj` and `.off`. Outputs: `.pcd` (binary
/// by default), `.ply` (normals as `nx ny nz`) and `.xyz`. Every write goes to a
/// temporary file in the target folder that is renamed on success, so a failed
/// write never leaves a half-written file under the requested name.
///
/// Coordinates far from the origin (survey grids, LiDAR): every reader takes
/// the coordinates in double precision and subtracts a global shift (a round
/// local origin, as CloudCompare does) before they become the cloud's float
/// coordinates; `CloudData::shift` says which. Writers add it back: `.ply` and
/// `.xyz` get double coordinates in the original frame, `.pcd` keeps float local
/// coordinates (pcl_viewer reads x y z as float) and states the shift in the
/// sidecar `OUT.pcd.json` (`"global_shift": [x, y, z]`), which readCloud reads
/// back. A non-zero VIEWPOINT is moved into the local frame too (a zero one is
/// PCL's "none" and stays zero).
///
/// Errors are reported as PCL does (`PCL_ERROR`, return false) and, when an
/// `error` string is given, as one line naming the file (and the line for text
/// formats).
#pragma once

#include <locus/common/export.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/PolygonMesh.h>
#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace locus {
namespace io {

/// File formats known by extension.
enum class Format
{
  Unknown,
  Pcd,
  Ply,
  Xyz,
  Obj,
  Off,
  Vtk,
  Las,
  Laz,
  Dxf ///< polylines only (polyline_io.h)
};

/// The format of `path` by its (case-insensitive) extension; `.pts` and `.txt`
/// are Xyz.
LOCUS_EXPORTS Format formatFromPath(const std::string& path);

/// Name of a format ("pcd", "ply", ...).
LOCUS_EXPORTS const char* formatName(Format format);

/// \brief A cloud as read from a file.
struct CloudData
{
  /// Positions and normals, in file order; organized clouds keep width/height.
  /// Normals are NaN when the file had none.
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud{new pcl::PointCloud<pcl::PointNormal>};
  /// True when the file had normals (normal_x/y/z, nx/ny/nz, `vn`, NOFF, ...).
  bool has_normals{false};
  /// Every other per-point field of the file (rgb, intensity, LOCUS fields,
  /// ...), one row per point of `cloud`; empty (no fields) when there are none.
  pcl::PCLPointCloud2 extra;
  /// Faces of mesh inputs (.obj, .off, .ply), 0-based vertex indices.
  std::vector<pcl::Vertices> faces;
  /// The format read.
  Format format{Format::Unknown};
  /// The global shift: the file's coordinates are `cloud` + `shift` (in double
  /// precision). Zero unless the reader shifted (see ReadOptions).
  Eigen::Vector3d shift{Eigen::Vector3d::Zero()};
};

/// How readCloud chooses the global shift.
enum class ShiftMode
{
  Auto,  ///< a round shift when a coordinate is far from the origin (default)
  Given, ///< ReadOptions::shift
  None   ///< no shift: the original frame, in float
};

/// \brief Options of readCloud.
struct ReadOptions
{
  ShiftMode shift_mode{ShiftMode::Auto};
  /// The shift of ShiftMode::Given (subtracted from every coordinate).
  Eigen::Vector3d shift{Eigen::Vector3d::Zero()};
  /// Auto: shift when any finite coordinate's magnitude exceeds this (float
  /// steps by 1/128 at 1e5).
  double auto_threshold{1e5};
  /// Auto: the shift is the centre of the bounds rounded to a multiple of this.
  double auto_round{100.0};
};

/// \brief The shift readCloud applies to a cloud with these bounds (in the
/// original frame) whose file states `file_shift` (a LOCUS `.pcd` sidecar, else
/// zero). Auto keeps a stated shift (the file is already local), otherwise
/// rounds the bounds' centre to `auto_round` when a coordinate exceeds
/// `auto_threshold`, else zero.
LOCUS_EXPORTS Eigen::Vector3d chooseShift(const Eigen::AlignedBox3d& bounds,
                                          const ReadOptions& options,
                                          const Eigen::Vector3d& file_shift);

/// \brief Reads a cloud. Returns false (with a one-line `error` naming the file,
/// and the line for text formats) for a missing, empty, truncated or malformed
/// file, non-finite coordinates in a text format, or an unknown extension.
/// PCD files may hold NaN points (organized scans): they are kept, and
/// `cloud->is_dense` is false.
LOCUS_EXPORTS bool
readCloud(const std::string& path, CloudData& data, std::string* error = nullptr);

/// \brief readCloud with the global shift chosen by `options` (the other
/// overload uses the defaults: ShiftMode::Auto). `.laz` is refused with
/// "compressed LAS is not supported; decompress with laszip".
/// \code
/// locus::io::ReadOptions ro;                  // auto shift
/// locus::io::CloudData in;
/// if (!locus::io::readCloud("tile.las", in, ro, &err)) return 1;
/// // in.cloud is local; in.shift = (500000, 5000000, 0), say
/// locus::io::writeCloud("tile.ply", *in.cloud, &in.extra, &err, true, in.shift);
/// \endcode
LOCUS_EXPORTS bool readCloud(const std::string& path,
                             CloudData& data,
                             const ReadOptions& options,
                             std::string* error = nullptr);

/// \brief Writes a blob (any fields) as `.pcd`, `.ply` or `.xyz` by extension.
/// \details PCD: binary by default (`binary = false` gives ASCII), VIEWPOINT
/// from `origin` and `orientation`. PLY: binary little-endian (or ASCII),
/// `normal_x/y/z` renamed `nx ny nz`. XYZ: `x y z [nx ny nz]` as text (the
/// normals when every one is finite).
/// A non-zero `shift` (CloudData::shift) is added back: PLY and XYZ get double
/// x y z in the original frame; PCD keeps the float local coordinates and
/// writes the sidecar `path + ".json"` with `"global_shift"` (a zero shift
/// removes that key from an existing sidecar, keeping the others).
LOCUS_EXPORTS bool
writeBlob(const std::string& path,
          const pcl::PCLPointCloud2& blob,
          std::string* error = nullptr,
          bool binary = true,
          const Eigen::Vector4f& origin = Eigen::Vector4f::Zero(),
          const Eigen::Quaternionf& orientation = Eigen::Quaternionf::Identity(),
          const Eigen::Vector3d& shift = Eigen::Vector3d::Zero());

/// \brief Converts a typed cloud to a blob and appends the `extra` fields whose
/// names the cloud does not already have (row counts must match; pass nullptr
/// for none). Fails when the row counts differ.
template <typename PointT>
LOCUS_EXPORTS bool toBlob(const pcl::PointCloud<PointT>& cloud,
                          const pcl::PCLPointCloud2* extra,
                          pcl::PCLPointCloud2& blob,
                          std::string* error = nullptr);

/// \brief Writes a typed cloud with optional extra fields (see toBlob and
/// writeBlob); the VIEWPOINT is the cloud's sensor origin and orientation;
/// `shift` is the global shift of the input (CloudData::shift).
/// \code
/// locus::io::CloudData in;
/// if (!locus::io::readCloud("scan.ply", in, &err)) return 1;
/// pcl::PointCloud<locus::PointCurvature> out = ...;
/// locus::io::writeCloud("scan_curvature.pcd", out, &in.extra, &err); // rgb kept
/// \endcode
template <typename PointT>
LOCUS_EXPORTS bool writeCloud(const std::string& path,
                              const pcl::PointCloud<PointT>& cloud,
                              const pcl::PCLPointCloud2* extra = nullptr,
                              std::string* error = nullptr,
                              bool binary = true,
                              const Eigen::Vector3d& shift = Eigen::Vector3d::Zero());

/// \brief `base` plus the fields of `extra` that `base` does not have (row by
/// row; `base`'s fields first, in their order, then `extra`'s). On a name clash a field
/// of the same type and count is the stage's own (an earlier run's `k1`, `flags`, ...):
/// `base` wins. One of another type is foreign (MeshLab's `int flags`, say): it is kept
/// as `input_<name>`. Fails, with `error`, when the row counts differ.
LOCUS_EXPORTS bool mergeFields(const pcl::PCLPointCloud2& base,
                               const pcl::PCLPointCloud2& extra,
                               pcl::PCLPointCloud2& out,
                               std::string* error = nullptr);

/// Names of the fields of a blob, padding excluded.
LOCUS_EXPORTS std::vector<std::string> fieldNames(const pcl::PCLPointCloud2& blob);

/// \brief A copy of `in` with only the named fields that exist in it, packed.
LOCUS_EXPORTS void selectFields(const pcl::PCLPointCloud2& in,
                                const std::vector<std::string>& names,
                                pcl::PCLPointCloud2& out);

/// \brief A copy of `in` without the named fields (and without padding), packed.
LOCUS_EXPORTS void dropFields(const pcl::PCLPointCloud2& in,
                              const std::vector<std::string>& names,
                              pcl::PCLPointCloud2& out);

/// \brief Reads a polygon mesh from `.ply`, `.obj`, `.off` or `.vtk` (ASCII
/// legacy POLYDATA) by extension, with LOCUS's own readers: `mesh.cloud` holds
/// the positions as stored (`x y z`, no shift; other vertex attributes are
/// not read), `mesh.polygons` the faces. False (with a one-line `error`) for
/// a malformed, truncated or lying file, a file without faces, or a face
/// that refers to a missing vertex.
LOCUS_EXPORTS bool
readMesh(const std::string& path, pcl::PolygonMesh& mesh, std::string* error = nullptr);

/// \brief Writes a mesh as `.ply`, `.obj` or `.vtk` by extension.
LOCUS_EXPORTS bool writeMesh(const std::string& path,
                             const pcl::PolygonMesh& mesh,
                             std::string* error = nullptr);

/// \brief Builds a blob with arbitrary named scalar fields, row by row.
/// \details For files whose fields no registered point type has (the ground
/// truth written by `locus synth`, reports of per-point scores).
/// \code
/// locus::io::BlobBuilder b(n);
/// const int fk = b.addField("gt_k1", pcl::PCLPointField::FLOAT32);
/// for (std::size_t i = 0; i < n; ++i) b.set(i, fk, k1[i]);
/// pcl::PCLPointCloud2 blob = b.release();
/// \endcode
class LOCUS_EXPORTS BlobBuilder
{
public:
  explicit BlobBuilder(std::size_t rows);
  /// Adds a field (all rows zero) and returns its handle.
  int addField(const std::string& name, std::uint8_t datatype);
  /// Sets a value, converted to the field's type.
  void set(std::size_t row, int field, double value);
  /// The finished blob (the builder is empty afterwards).
  pcl::PCLPointCloud2 release();

private:
  void layout();
  std::size_t rows_;
  pcl::PCLPointCloud2 blob_;
  bool laid_out_{false};
};

/// \brief True when `blob` has a `flags` field of LOCUS's type (uint32, one
/// value): LOCUS's flag bits. A `flags` of another type (MeshLab's is int32)
/// is foreign and never read as LOCUS's bits.
LOCUS_EXPORTS bool hasLocusFlags(const pcl::PCLPointCloud2& blob);

/// \brief Reads one field of every row as double; false if the field is absent.
LOCUS_EXPORTS bool readField(const pcl::PCLPointCloud2& blob,
                             const std::string& name,
                             std::vector<double>& values);

} // namespace io
} // namespace locus
