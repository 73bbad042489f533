// The default chain and the network of lines, shared by `locus lines` and
// `locus mesh` (cmd_lines.cpp).
#pragma once

#include "app.h"

#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/pipeline.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <nlohmann/json.hpp>

#include <string>

namespace locus {
namespace app {

/// \brief The default chain on `data` (Pipeline, said on stderr), unless
/// `raw`, then the network of lines with `stage`. Fills report["pipeline"] and
/// report["tracer"]; `cloud` is the cloud the lines were traced on (the
/// chain's output, or the input with normals). Progress runs to
/// `progress_end` of the display (finished there when it is 1). Throws Error
/// when a step fails.
CurvatureLines chainAndLines(const std::string& input,
                             io::CloudData& data,
                             const CurvatureLineTracerOptions& stage,
                             const PipelineOptions& chain,
                             bool raw,
                             Common& common,
                             double progress_end,
                             nlohmann::json& report,
                             pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud);

} // namespace app
} // namespace locus
