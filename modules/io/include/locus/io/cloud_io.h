/// \file cloud_io.h
/// \brief Reading and writing clouds in every format LOCUS accepts.
/// \ingroup io
///
/// Inputs: `.pcd` (any PCL layout, binary_compressed included), `.ply` (points
/// with or without normals, or mesh vertices), `.xyz` / `.pts` / `.txt`
/// (`x y z [nx ny nz]` per line, whitespace or commas, `#` comments), and the
/// vertices (and vertex normals) of `.obj` and `.off`. Outputs: `.pcd` (binary
/// by default), `.ply` (normals as `nx ny nz`) and `.xyz`. Every write goes to a
/// temporary file in the target folder that is renamed on success, so a failed
/// write never leaves a half-written file under the requested name.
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
  Vtk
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
};

/// \brief Reads a cloud. Returns false (with a one-line `error` naming the file,
/// and the line for text formats) for a missing, empty, truncated or malformed
/// file, non-finite coordinates in a text format, or an unknown extension.
/// PCD files may hold NaN points (organized scans): they are kept, and
/// `cloud->is_dense` is false.
LOCUS_EXPORTS bool
readCloud(const std::string& path, CloudData& data, std::string* error = nullptr);

/// \brief Writes a blob (any fields) as `.pcd`, `.ply` or `.xyz` by extension.
/// \details PCD: binary by default (`binary = false` gives ASCII), VIEWPOINT
/// from `origin` and `orientation`. PLY: binary little-endian (or ASCII),
/// `normal_x/y/z` renamed `nx ny nz`. XYZ: `x y z [nx ny nz]` as text.
LOCUS_EXPORTS bool
writeBlob(const std::string& path,
          const pcl::PCLPointCloud2& blob,
          std::string* error = nullptr,
          bool binary = true,
          const Eigen::Vector4f& origin = Eigen::Vector4f::Zero(),
          const Eigen::Quaternionf& orientation = Eigen::Quaternionf::Identity());

/// \brief Converts a typed cloud to a blob and appends the `extra` fields whose
/// names the cloud does not already have (row counts must match; pass nullptr
/// for none). Fails when the row counts differ.
template <typename PointT>
LOCUS_EXPORTS bool toBlob(const pcl::PointCloud<PointT>& cloud,
                          const pcl::PCLPointCloud2* extra,
                          pcl::PCLPointCloud2& blob,
                          std::string* error = nullptr);

/// \brief Writes a typed cloud with optional extra fields (see toBlob and
/// writeBlob); the VIEWPOINT is the cloud's sensor origin and orientation.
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
                              bool binary = true);

/// \brief `base` plus the fields of `extra` that `base` does not have (row by
/// row; `base` wins on a name clash). Fails, with `error`, when the row counts
/// differ.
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

/// \brief One polyline with per-sample attributes.
struct Polyline
{
  std::vector<Eigen::Vector3f> points;
  /// 1 follows d1, 2 follows d2.
  int family{1};
  /// Curvature along the line per sample (empty: written as NaN).
  std::vector<float> curvature;
  /// Identifier written as `line_id` (negative: the line's position).
  int id{-1};
};

/// \brief Writes polylines as legacy ASCII VTK 4.2 polydata: POINTS, LINES
/// cells (never POLYGONS), POINT_DATA arrays `family`, `curvature`, `line_id`.
/// Lines with fewer than two points are skipped.
LOCUS_EXPORTS bool writePolylines(const std::string& path,
                                  const std::vector<Polyline>& lines,
                                  std::string* error = nullptr);

/// \brief Reads polylines written by writePolylines (for tests and tools).
LOCUS_EXPORTS bool readPolylines(const std::string& path,
                                 std::vector<Polyline>& lines,
                                 std::string* error = nullptr);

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

/// \brief Reads one field of every row as double; false if the field is absent.
LOCUS_EXPORTS bool readField(const pcl::PCLPointCloud2& blob,
                             const std::string& name,
                             std::vector<double>& values);

} // namespace io
} // namespace locus
