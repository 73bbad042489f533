/// \file render.h
/// \brief Pictures of clouds, lines and meshes: VTK off-screen rendering to
/// PNG (an X display is needed by Debian's VTK; Xvfb is started when there is
/// none).
/// \ingroup render
///
/// What `locus render` and `locus run` draw: the cloud coloured by a
/// curvature field (a robust range from percentiles, with a colour bar), the
/// lines of curvature over it in one colour per family, the mesh with its
/// edges. Measurements and the choice of colours: docs/render.md.
#pragma once

#include <locus/common/export.h>
#include <locus/io/polyline_io.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/PolygonMesh.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace locus {
namespace render {

/// \brief What colours the points (and the mesh's vertices).
enum class ColorField
{
  None,       ///< one grey
  K1,         ///< k1 (the larger principal curvature)
  K2,         ///< k2
  Mean,       ///< (k1 + k2) / 2
  Gauss,      ///< k1 k2
  Confidence, ///< the estimate's confidence in [0, 1]
  Flags       ///< the LOCUS flag classes (regular, umbilic, flat, boundary, ...)
};

/// The name of a field as the tool spells it ("k1", "mean", ...).
LOCUS_EXPORTS const char* colorFieldName(ColorField field);
/// The field named `name`; false when there is none.
LOCUS_EXPORTS bool parseColorField(const std::string& name, ColorField& field);

/// \brief Where the camera looks from (with z up; RenderOptions::up_axis
/// turns the axes).
enum class View
{
  Iso,  ///< from (+x, -y, +z), perspective
  Top,  ///< down the -z axis, +y up, parallel projection
  Front ///< along +y, +z up, parallel projection
};

LOCUS_EXPORTS const char* viewName(View view);
LOCUS_EXPORTS bool parseView(const std::string& name, View& view);

/// \brief Options of renderPng().
struct RenderOptions
{
  ColorField color{ColorField::None};
  View view{View::Iso};
  /// The axis that points up in the picture (0 = x, 1 = y, 2 = z): scans
  /// are often z-up, meshes of the graphics world (the Stanford bunny) y-up.
  /// The views' axes turn with it (top looks down this axis).
  int up_axis{2};
  int width{1200}; ///< pixels
  int height{900}; ///< pixels
  /// The colour range is [p_low, p_high] of the values (percentiles, so a few
  /// wild estimates do not wash the picture out); a range that straddles zero
  /// is made symmetric, so zero is white.
  double low_percentile{2.0};
  double high_percentile{98.0};
  /// Point size in pixels; 0 = from the image size and the point count.
  double point_size{0.0};
  bool colour_bar{true};  ///< a colour bar (or the flags' legend)
  bool mesh_edges{true};  ///< the mesh's edges drawn over its faces
  double line_width{2.0}; ///< pixels
};

/// Checks every option (sizes 16 to 8192, percentiles 0 <= low < high <= 100,
/// non-negative point size, positive line width); false with the message.
LOCUS_EXPORTS bool validate(const RenderOptions& options,
                            std::string* message = nullptr);

/// \brief What to draw (each part optional; at least one must be present).
struct Scene
{
  /// Points (non-finite ones are skipped).
  pcl::PointCloud<pcl::PointXYZ>::ConstPtr cloud;
  /// Optional normals, one per point of `cloud`: the points are then lit
  /// like a surface (flat splats, two-sided light); without them they are
  /// drawn as shaded spheres.
  pcl::PointCloud<pcl::Normal>::ConstPtr normals;
  /// Draw the points (false: the cloud only colours the mesh).
  bool draw_points{true};
  /// One value per point of `cloud` for the colour field (flags: the flag
  /// bits), empty for ColorField::None.
  std::vector<double> values;
  /// Lines of curvature: family 0 and family 1 get their own colours.
  std::vector<io::Polyline> lines;
  /// A mesh (xyz fields; any polygons); drawn grey with its edges, or coloured
  /// by `values` of the nearest cloud point when both are given.
  const pcl::PolygonMesh* mesh{nullptr};
};

/// \brief What renderPng() drew.
struct RenderReport
{
  std::size_t points{0}; ///< finite points drawn
  std::size_t lines{0};
  std::size_t faces{0};
  double range_low{0.0}; ///< the colour range (NaN-free values only)
  double range_high{0.0};
  double point_size{0.0};
  bool started_xvfb{false}; ///< no display was usable: Xvfb was started
  std::string message;      ///< why it failed
};

/// The RGB colour (0-255) of family `family`'s lines: blue for family 0 (d1),
/// orange for family 1 (d2), grey otherwise.
LOCUS_EXPORTS std::array<std::uint8_t, 3> lineColour(int family);

/// \brief The colour of `value` for `field` within [low, high] (RGB 0-255):
/// cool-to-warm (blue, white, red) for the curvatures, a dark-to-yellow ramp
/// for the confidence, one colour per class for the flags.
LOCUS_EXPORTS std::array<std::uint8_t, 3>
fieldColour(ColorField field, double value, double low, double high);

/// \brief The robust colour range of `values` (non-finite ones ignored):
/// [p_low, p_high], made symmetric about zero when it straddles zero; a
/// constant field gets a small range around its value. False when no value is
/// finite.
LOCUS_EXPORTS bool robustRange(const std::vector<double>& values,
                               const RenderOptions& options,
                               double& low,
                               double& high);

/// \brief The values of `field` for each row of `fields` (a blob with the
/// LOCUS curvature fields: `k1`, `k2`, `confidence`, `flags`). False, with a
/// message naming the missing field, when `fields` lacks one.
LOCUS_EXPORTS bool fieldValues(const pcl::PCLPointCloud2& fields,
                               ColorField field,
                               std::vector<double>& values,
                               std::string* error = nullptr);

/// \brief Makes sure VTK can open an X display: the current `DISPLAY` when it
/// opens, else a private Xvfb started once per process (stopped at exit).
/// False, with the reason, when neither works. renderPng() calls it.
LOCUS_EXPORTS bool ensureDisplay(std::string* error = nullptr, bool* started = nullptr);

/// \brief Renders `scene` off-screen into the PNG `path` (written to a
/// temporary file and renamed, so a failure leaves no picture). False, with
/// `report.message` (and PCL_ERROR), on bad options, an empty scene, no
/// display, or a write failure.
LOCUS_EXPORTS bool renderPng(const Scene& scene,
                             const RenderOptions& options,
                             const std::string& path,
                             RenderReport& report);

} // namespace render
} // namespace locus
