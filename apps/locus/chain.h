// The default chain and the network of lines, shared by `locus lines` and
// `locus mesh` (cmd_lines.cpp).
#pragma once

#include "app.h"

#include <locus/common/point_types.h>
#include <locus/io/polyline_io.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/PolygonMesh.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <nlohmann/json.hpp>

#include <memory>
#include <string>

namespace locus {
namespace app {

/// \brief The default chain on `data` (Pipeline, said on stderr), unless
/// `raw`, then the network of lines with `stage`. Fills report["pipeline"] and
/// report["tracer"]; `cloud` is the cloud the lines were traced on (the
/// chain's output, or the input with normals). Progress runs to
/// `progress_end` of the display (finished there when it is 1). Throws Error
/// when a step fails.
/// `result` (optional) receives the chain's result (not filled with `raw`).
CurvatureLines chainAndLines(const std::string& input,
                             io::CloudData& data,
                             const CurvatureLineTracerOptions& stage,
                             const PipelineOptions& chain,
                             bool raw,
                             Common& common,
                             double progress_end,
                             nlohmann::json& report,
                             pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
                             PipelineResult* result = nullptr);

/// The lines as polylines, in the input's coordinates (the shift added back).
std::vector<io::Polyline> polylinesOf(const std::vector<CurvatureLine>& lines,
                                      const Eigen::Vector3d& shift);

/// Adds `shift` back to the float x, y, z fields of the mesh's vertices.
void unshift(pcl::PolygonMesh& mesh, const Eigen::Vector3d& shift);

/// The quad mesh of `lines` on `cloud` (CurvatureQuadMesher with `options`),
/// in the input's coordinates (the shift added back). Throws Error when the
/// mesher fails or the lines make no face.
CurvatureQuadMesherReport
meshLines(const std::string& input,
          const CurvatureQuadMesherOptions& options,
          const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
          const std::shared_ptr<const CurvatureLines>& lines,
          const Common& common,
          pcl::PolygonMesh& mesh);

/// The model's values on `cloud` as PointCurvature (the file contract).
pcl::PointCloud<PointCurvature>
curvatureCloudOf(const pcl::PointCloud<pcl::PointNormal>& cloud,
                 const CurvatureModel& model);

/// One INT32 field `umbilic_region` per point (-1 = none).
pcl::PCLPointCloud2
regionBlob(const CurvatureModel& model, std::uint32_t width, std::uint32_t height);

} // namespace app
} // namespace locus
