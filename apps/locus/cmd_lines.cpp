// locus lines IN OUT: the network of lines of curvature (Kalogerakis et al.
// 2009, section 5.1), after the default chain on raw input (Pipeline).
#include "app.h"
#include "chain.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/io/polyline_io.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/pipeline.h>

#include <cmath>
#include <cstdio>

namespace locus {
namespace app {

std::vector<io::Polyline>
polylinesOf(const std::vector<CurvatureLine>& lines, const Eigen::Vector3d& shift)
{
  std::vector<io::Polyline> out;
  for (const CurvatureLine& line : lines) {
    if (line.samples.size() < 2)
      continue;
    io::Polyline p;
    p.family = line.family;
    p.id = line.id;
    p.closed = line.closed;
    for (const LineSample& s : line.samples) {
      p.points.push_back((s.position.cast<double>() + shift).cast<float>());
      p.curvature.push_back(std::isfinite(s.k_along) ? s.k_along : 0.f);
      p.confidence.push_back(std::isfinite(s.confidence) ? s.confidence : 0.f);
    }
    out.push_back(std::move(p));
  }
  return out;
}

namespace {

struct LinesOptions
{
  std::string input, output;
  CurvatureLineTracerOptions stage; ///< the defaults are the tracer's
  PipelineOptions chain;            ///< the defaults are the pipeline's
  bool raw{false};
  Common common;
};

} // namespace

CurvatureLines
chainAndLines(const std::string& input,
              io::CloudData& data,
              const CurvatureLineTracerOptions& stage,
              const PipelineOptions& chain,
              bool raw,
              Common& common,
              double progress_end,
              nlohmann::json& report,
              pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
              PipelineResult* chain_result)
{
  const auto threads = static_cast<unsigned int>(common.threads);
  Progress progress(common, "lines");
  auto cb = progress.callback();
  CurvatureLineTracer<pcl::PointNormal> tracer(threads);
  tracer.setOptions(stage);
  double begin = 0.0;
  if (raw) {
    ensureNormals(data, common, input);
    cloud = data.cloud;
    tracer.setInputCloud(data.cloud);
  } else {
    if (!common.quiet)
      std::fprintf(stderr,
                   "locus: %s: running the default chain first (outlier removal, "
                   "denoising, curvature, direction field); --raw takes the input as "
                   "given\n",
                   input.c_str());
    Pipeline pipeline(threads);
    pipeline.setOptions(chain);
    begin = 0.7 * progress_end;
    pipeline.setProgressCallback([cb, begin](double f) { return cb(begin * f); });
    PipelineResult result;
    if (!pipeline.run(data.cloud, result))
      throw Error(input + ": " + pipeline.getReport().message);
    report["pipeline"] = toJson(pipeline.getReport());
    cloud = result.cloud;
    tracer.setInputCloud(result.cloud);
    if (!tracer.setCurvatureModel(result.model))
      throw Error(input + ": the chain's model does not match its cloud");
    if (chain_result)
      *chain_result = result;
  }
  tracer.setProgressCallback([cb, begin, progress_end](double f) {
    return cb(begin + (progress_end - begin) * f);
  });
  CurvatureLines lines;
  if (!tracer.traceNetwork(lines))
    throw Error(input + ": lines failed: " + tracer.getReport().message);
  if (progress_end >= 1.0)
    progress.done();
  report["tracer"] = toJson(tracer.getReport());
  return lines;
}

void
registerLines(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<LinesOptions>();
  CLI::App* cmd = root.add_subcommand(
      "lines",
      "lines of curvature over the whole cloud (Kalogerakis et al. 2009, section 5.1), "
      "after outlier removal, denoising and the direction field unless --raw");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option(
         "OUT",
         opt->output,
         "output lines: .vtk (POLYDATA LINES with family, curvature, "
         "confidence, line_id; pcl_viewer opens it), .obj (l elements) or .dxf "
         "(3D polylines, one layer per family)")
      ->required();
  auto* eps = cmd->add_option("--line-tolerance",
                              opt->stage.line_tolerance,
                              "the density rule's tolerance eps, a fraction of the "
                              "bounding-box diagonal: lines of a family stop within "
                              "d(kappa) = 2 sqrt(eps (2/|kappa| - eps)) of each other")
                  ->capture_default_str();
  cmd->add_option("--spacing",
                  opt->stage.spacing,
                  "evenly spaced lines at this constant spacing S (in h) instead "
                  "(Jobard-Lefer; a line stops within 0.4 S of another)")
      ->excludes(eps);
  cmd->add_flag("--raw",
                opt->raw,
                "trace the input as given (no outlier removal or "
                "denoising; the field is computed on it)");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      detail::OptionCheck check("lines");
      detail::checkOptions(opt->stage, check);
      requireValid(check,
                   {{"line_tolerance", "--line-tolerance"}, {"spacing", "--spacing"}});
      const io::Format format = io::formatFromPath(opt->output);
      if (format != io::Format::Vtk && format != io::Format::Obj &&
          format != io::Format::Dxf)
        throw UsageError(opt->output + ": the lines are written as .vtk, .obj or .dxf");
      io::CloudData data = readInput(opt->input, opt->common);
      requireMemory(
          opt->input, data.cloud->size(), "lines", opt->common.memory_limit_gb);
      const auto start = std::chrono::steady_clock::now();
      nlohmann::json report;
      pcl::PointCloud<pcl::PointNormal>::ConstPtr cloud;
      const CurvatureLines lines = chainAndLines(opt->input,
                                                 data,
                                                 opt->stage,
                                                 opt->chain,
                                                 opt->raw,
                                                 opt->common,
                                                 1.0,
                                                 report,
                                                 cloud);
      std::string err;
      const OutputGuard output_guard(opt->output); // its temporary file, if stopped
      if (!io::writePolylines(
              opt->output, polylinesOf(lines.lines, opt->common.shift), &err))
        throw Error(err);
      const auto& tr = report["tracer"];
      std::printf("%s: %zu lines (%zu / %zu by family), length %.4g, coverage %.3f / "
                  "%.3f (%.2f s)\n",
                  opt->output.c_str(),
                  tr["lines"].get<std::size_t>(),
                  tr["lines_per_family"][0].get<std::size_t>(),
                  tr["lines_per_family"][1].get<std::size_t>(),
                  tr["total_length"].get<double>(),
                  lines.coverage[0],
                  lines.coverage[1],
                  secondsSince(start));
      report.update({{"command", "lines"},
                     {"input", opt->input},
                     {"output", opt->output},
                     {"raw", opt->raw},
                     {"seconds", secondsSince(start)},
                     {"options", toJson(opt->stage)},
                     {"chain_options", toJson(opt->chain)}});
      writeReport(opt->common, report);
    };
  });
}

} // namespace app
} // namespace locus
