/// \file polyline_io.h
/// \brief Writing and reading polylines (lines of curvature) as `.vtk`, `.obj`
/// and `.dxf`.
/// \ingroup io
///
/// The formats, by extension (case-insensitive):
/// - `.vtk`: ASCII legacy VTK 4.2 POLYDATA (what `pcl_viewer`, ParaView and
///   vtkPolyDataReader open): POINTS, one LINES cell per polyline, and
///   POINT_DATA arrays, in this order: `family` (int; `SCALARS` with
///   `LOOKUP_TABLE default`, the active scalars) and the FIELD arrays
///   `curvature` (float), `confidence` (float) and `line_id` (unsigned_int),
///   which vtkPolyDataReader keeps by default (of several SCALARS it keeps only
///   the first). An empty `curvature` or `confidence` is written as zeros; a
///   non-finite value is an error (VTK's ASCII reader stops at `nan`).
/// - `.obj`: `v x y z` lines, then one `l i j k ...` element per polyline
///   (1-based), grouped by family (`g d1_lines`, `g d2_lines`, ...). The ids
///   and per-point arrays are not stored.
/// - `.dxf`: DXF R12 (AC1009) 3D polylines (POLYLINE, VERTEX, SEQEND) written
///   with dxflib, one layer per family (polylineLayerName()). The ids and
///   per-point arrays are not stored.
///
/// A closed line repeats its first point at its end, so that every viewer
/// draws it closed: the VTK cell and the OBJ element repeat the first index,
/// the DXF polyline the first vertex (and sets the closed flag). Lines of fewer
/// than two points are left out. Numbers are written as the shortest text that
/// reads back as the same float (DXF: fixed-point): a round trip is exact.
///
/// Errors are reported as PCL does (`PCL_ERROR`, return false) and, when an
/// `error` string is given, as one line naming the file (and the line for
/// text formats). No exception escapes.
#pragma once

#include <locus/common/export.h>

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace locus {
namespace io {

/// \brief One polyline with per-point attributes: a line of curvature as the
/// files hold it (independent of the surface module's CurvatureLine).
struct Polyline
{
  /// 0: follows `d1` (curvature `k1`); 1: follows `d2` (as CurvatureLine).
  /// Any value is accepted; it names the DXF layer and OBJ group.
  int family{0};
  /// The line's identifier, written as `line_id` (VTK only).
  std::uint32_t id{0};
  /// The last point joins the first. `points` holds the first point once; the
  /// files repeat it at the end.
  bool closed{false};
  /// #P positions, in order along the line.
  std::vector<Eigen::Vector3f> points;
  /// Curvature along the line: empty (VTK: written as 0) or #P values.
  std::vector<float> curvature;
  /// Fit confidence in [0, 1]: empty (VTK: written as 0) or #P values.
  std::vector<float> confidence;
};

/// \brief The DXF layer and OBJ group of a family: "d1_lines" (0), "d2_lines"
/// (1), "family_<n>" otherwise.
LOCUS_EXPORTS std::string polylineLayerName(int family);

/// \brief The family of a layer or group name (the inverse of
/// polylineLayerName()); false for any other name.
LOCUS_EXPORTS bool polylineFamilyFromName(const std::string& name, int& family);

/// \brief Writes polylines as `.vtk`, `.obj` or `.dxf` by extension.
/// \details The file is written to a temporary sibling renamed on success (a
/// failed write never leaves a half-written file under `path`); a target that
/// exists and is not a regular file (`/dev/stdout`, a FIFO) is written in place.
/// An empty list writes a valid empty file. Returns false, with a one-line
/// `error`, for an unknown extension, a missing or unwritable folder, a write
/// error (a full disk: the stream is checked after flush and close), a
/// non-finite coordinate, a `curvature` / `confidence` array that is neither
/// empty nor one value per point, or (`.vtk`) a non-finite array value.
/// \code
/// std::vector<locus::io::Polyline> lines(1);
/// lines[0].points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}};
/// lines[0].closed = true;                  // the file repeats (0, 0, 0)
/// if (!locus::io::writePolylines("lines.dxf", lines, &err)) return 1;
/// \endcode
LOCUS_EXPORTS bool writePolylines(const std::string& path,
                                  const std::vector<Polyline>& lines,
                                  std::string* error = nullptr);

/// \brief Reads `.vtk` or `.obj` polylines, as writePolylines writes them.
/// \details A cell (element) whose last index is its first is read as a closed
/// line without the repeat. VTK: ASCII legacy POLYDATA with POINTS and LINES
/// (the 4.2 layout, or 5.1's OFFSETS and CONNECTIVITY); `family`, `curvature`,
/// `confidence` and `line_id` are read from SCALARS or FIELD arrays of
/// POINT_DATA when present (family and id of a line: those of its first point;
/// otherwise family 0 and the line's position; absent arrays stay empty).
/// OBJ: `v` and `l` (indices 1-based or negative, `i/vt` forms accepted), the
/// family from `g` group names (polylineFamilyFromName, else 0), ids by
/// position. A file with LOCUS's VTK title or OBJ header line
/// must hold all it states (every array, the stated counts, a final newline),
/// so that a cut file is caught. Returns false, with a one-line `error` naming
/// the file and the line, for a missing, truncated or malformed file
/// (counts that do not match the data, bad numbers, indices out of range,
/// binary VTK, other datasets or cell types) or another extension.
LOCUS_EXPORTS bool readPolylines(const std::string& path,
                                 std::vector<Polyline>& lines,
                                 std::string* error = nullptr);

} // namespace io
} // namespace locus
