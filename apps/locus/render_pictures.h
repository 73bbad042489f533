// The pictures of `locus render` and `locus run` (modules/render underneath).
#pragma once

#include "app.h"

#include <locus/common/curvature_model.h>
#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>
#include <locus/render/render.h>
#include <locus/surface/curvature_line_tracer.h>

#include <pcl/PolygonMesh.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace locus {
namespace app {

/// True when `path` ends in .png (any case).
bool isPng(const std::string& path);

/// \brief One picture's scene, put together from files or from a run. Every
/// coordinate is local (the input's global shift taken off). Throws Error.
class Picture
{
public:
  /// The cloud of `data`, valued by `field` from its extra fields (Error
  /// naming `input` when it lacks them).
  void setCloud(const io::CloudData& data,
                render::ColorField field,
                const std::string& input);
  /// A cloud and its values (empty for none).
  void setCloud(const pcl::PointCloud<pcl::PointNormal>& cloud,
                std::vector<double> values);
  /// Lines from a file in the input's frame (`shift` taken off).
  void readLines(const std::string& path, const Eigen::Vector3d& shift);
  void setLines(std::vector<io::Polyline> lines) { scene_lines_ = std::move(lines); }
  /// A mesh from a file in the input's frame (`shift` taken off).
  void readMesh(const std::string& path, const Eigen::Vector3d& shift);
  void setMesh(pcl::PolygonMesh mesh);
  /// The input's own faces as the mesh (the cloud then only colours it).
  void meshOfInput(const io::CloudData& data);
  /// Draw the points (default true).
  void drawPoints(bool on) { draw_points_ = on; }
  /// Renders into `path`; throws Error when rendering fails.
  render::RenderReport write(const std::string& path,
                             const render::RenderOptions& options);

private:
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_;
  pcl::PointCloud<pcl::Normal>::Ptr normals_; ///< null when the input has none
  std::vector<double> values_;
  std::vector<io::Polyline> scene_lines_;
  pcl::PolygonMesh mesh_;
  bool has_mesh_{false};
  bool draw_points_{true};
};

/// \brief `locus run`'s pictures in `dir`: curvature.png (the cleaned cloud by
/// mean curvature), lines.png (the lines over the grey cloud; when `lines` is
/// given), mesh.png (the mesh by mean curvature, with its edges; when `mesh` is given).
/// Without a display (and no Xvfb) they are skipped with a warning; report["pictures"]
/// says which were written and why not.
void writeRunPictures(const std::filesystem::path& dir,
                      const pcl::PointCloud<pcl::PointNormal>& cloud,
                      const CurvatureModel& model,
                      const CurvatureLines* lines,
                      const pcl::PolygonMesh* mesh,
                      const Common& common,
                      int up_axis,
                      nlohmann::json& report);

} // namespace app
} // namespace locus
