// locus mesh IN OUT: a curvature-aligned quad-dominant mesh from the network of
// lines of curvature (Kalogerakis et al. 2009, sections 5.2 and 6), on the same
// chain as `locus lines`.
#include "app.h"
#include "chain.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/io/cloud_io.h>
#include <locus/surface/curvature_quad_mesher.h>

#include <pcl/PCLPointField.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

namespace locus {
namespace app {

void
unshift(pcl::PolygonMesh& mesh, const Eigen::Vector3d& shift)
{
  if (shift.isZero())
    return;
  auto& blob = mesh.cloud;
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    for (const auto& f : blob.fields) {
      if (f.name != names[a] || f.datatype != pcl::PCLPointField::FLOAT32)
        continue;
      for (std::size_t r = 0; r < std::size_t(blob.width) * blob.height; ++r) {
        float v;
        std::uint8_t* at = blob.data.data() + r * blob.point_step + f.offset;
        std::memcpy(&v, at, sizeof v);
        v = static_cast<float>(v + shift[a]);
        std::memcpy(at, &v, sizeof v);
      }
    }
}

CurvatureQuadMesherReport
meshLines(const std::string& input,
          const CurvatureQuadMesherOptions& options,
          const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
          const std::shared_ptr<const CurvatureLines>& lines,
          const Common& common,
          pcl::PolygonMesh& mesh)
{
  CurvatureQuadMesher<pcl::PointNormal> mesher(
      static_cast<unsigned int>(common.threads));
  mesher.setOptions(options);
  mesher.setInputCloud(cloud);
  mesher.setLines(lines);
  mesher.reconstruct(mesh);
  const CurvatureQuadMesherReport& r = mesher.getReport();
  if (!r.success)
    throw Error(input + ": mesh failed: " + r.message);
  if (mesh.polygons.empty())
    throw Error(input + ": no mesh: the lines do not cross (" +
                std::to_string(r.lines) + " lines)");
  unshift(mesh, common.shift);
  return r;
}

namespace {

struct MeshOptions
{
  std::string input, output;
  CurvatureQuadMesherOptions stage; ///< the defaults are the mesher's
  PipelineOptions chain;            ///< the defaults are the pipeline's
  /// Given (not NaN): the tolerance mode with this tolerance instead.
  double line_tolerance{std::numeric_limits<double>::quiet_NaN()};
  /// Given (not NaN): this constant spacing instead.
  double spacing{std::numeric_limits<double>::quiet_NaN()};
  bool raw{false};
  Common common;
};

/// The tracer's options for the mesh: the mesher's constant spacing, or the
/// spacing or tolerance given.
CurvatureLineTracerOptions
lineOptions(const MeshOptions& opt)
{
  CurvatureLineTracerOptions o = opt.stage.line_options;
  if (!std::isnan(opt.spacing)) {
    o.spacing = opt.spacing;
    o.spacing_turn = 0.0; // exactly the spacing asked for
  } else if (!std::isnan(opt.line_tolerance)) {
    o.spacing = 0.0;
    o.line_tolerance = opt.line_tolerance;
  }
  return o;
}

void
run(MeshOptions& opt)
{
  applyCommon(opt.common);
  if (!std::isnan(opt.spacing) && !(opt.spacing > 0.0))
    throw UsageError(
        "--spacing (line_options.spacing) = " + std::to_string(opt.spacing) +
        ": must be > 0 (the tolerance mode is --line-tolerance)");
  opt.stage.line_options = lineOptions(opt);
  detail::OptionCheck check("mesh");
  detail::checkOptions(opt.stage, check);
  requireValid(check,
               {{"line_options.line_tolerance", "--line-tolerance"},
                {"line_options.spacing", "--spacing"}});
  const io::Format format = io::formatFromPath(opt.output);
  if (format != io::Format::Ply && format != io::Format::Obj &&
      format != io::Format::Vtk)
    throw UsageError(opt.output + ": the mesh is written as .ply, .obj or .vtk");
  io::CloudData data = readInput(opt.input, opt.common);
  requireMemory(opt.input, data.cloud->size(), "mesh", opt.common.memory_limit_gb);
  const auto start = std::chrono::steady_clock::now();
  nlohmann::json report;
  pcl::PointCloud<pcl::PointNormal>::ConstPtr cloud;
  auto lines = std::make_shared<CurvatureLines>(chainAndLines(opt.input,
                                                              data,
                                                              opt.stage.line_options,
                                                              opt.chain,
                                                              opt.raw,
                                                              opt.common,
                                                              1.0,
                                                              report,
                                                              cloud));
  pcl::PolygonMesh mesh;
  const CurvatureQuadMesherReport r =
      meshLines(opt.input, opt.stage, cloud, lines, opt.common, mesh);
  std::string err;
  const OutputGuard output_guard(opt.output); // its temporary file, if stopped
  if (!io::writeMesh(opt.output, mesh, &err))
    throw Error(err);
  std::size_t gaps = 0;
  for (const QuadMeshHole& h : r.holes)
    gaps += !h.scan_boundary;
  std::printf("%s: %zu faces, %.1f%% quads, %zu irregular vertices, %zu boundary "
              "loops (%zu gaps in the surface), Euler characteristic %ld, %zu "
              "non-manifold edges (%.2f s)\n",
              opt.output.c_str(),
              r.output_faces,
              100.0 * r.quad_ratio,
              r.irregular_vertices,
              r.boundary_loops,
              gaps,
              r.euler_characteristic,
              r.non_manifold_edges,
              secondsSince(start));
  report["mesher"] = toJson(r);
  report.update({{"command", "mesh"},
                 {"input", opt.input},
                 {"output", opt.output},
                 {"raw", opt.raw},
                 {"seconds", secondsSince(start)},
                 {"options", toJson(opt.stage)},
                 {"chain_options", toJson(opt.chain)}});
  writeReport(opt.common, report);
}

} // namespace

void
registerMesh(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<MeshOptions>();
  CLI::App* cmd = root.add_subcommand(
      "mesh",
      "a quad-dominant mesh whose edges follow the lines of curvature (Kalogerakis "
      "et al. 2009, sections 5.2 and 6), on the chain of `locus lines`");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option("OUT",
                  opt->output,
                  "output mesh: .ply, .obj or .vtk (vertices with normals; "
                  "pcl_viewer opens .ply and .vtk)")
      ->required();
  auto* spacing =
      cmd->add_option("--spacing",
                      opt->spacing,
                      "evenly spaced lines at this spacing S (in h); "
                      "default: chosen from the curvature, 5 to 10 h (the mesher's "
                      "spacing_turn)");
  cmd->add_option("--line-tolerance",
                  opt->line_tolerance,
                  "the density rule's tolerance eps (a fraction of the bounding-box "
                  "diagonal) instead of a constant spacing: denser lines where the "
                  "curvature across is high")
      ->excludes(spacing);
  cmd->add_flag("--triangulate",
                opt->stage.triangulate,
                "split quads along their shorter diagonal, larger faces by ear "
                "clipping");
  cmd->add_flag("--raw",
                opt->raw,
                "mesh the input as given (no outlier removal or denoising; the "
                "field is computed on it)");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() { action = [opt]() { run(*opt); }; });
}

} // namespace app
} // namespace locus
