// locus run IN OUTDIR: the whole chain in one folder (the cleaned cloud, the
// curvature, the removed points, the lines, the mesh, the report), written to
// OUTDIR.partial and renamed to OUTDIR only when every file is written.
#include "app.h"
#include "chain.h"
#include "render_pictures.h"
#include "report_json.h"

#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <system_error>

namespace locus {
namespace app {

namespace {

namespace fs = std::filesystem;

struct RunOptions
{
  std::string input, outdir;
  CurvatureQuadMesherOptions stage; ///< the defaults are the mesher's
  PipelineOptions chain;            ///< the defaults are the pipeline's
  /// Given (not NaN): this constant line spacing (h) instead of the
  /// mesher's curvature-chosen one.
  double spacing{std::numeric_limits<double>::quiet_NaN()};
  bool force{false};
  bool pictures{true}; ///< curvature.png, lines.png, mesh.png
  Common common;
};

/// Removes the work folder unless release() was called (a failed run leaves
/// nothing that looks complete).
class WorkFolder
{
public:
  explicit WorkFolder(fs::path path) : path_(std::move(path)) {}
  ~WorkFolder()
  {
    std::error_code ec;
    if (!released_)
      fs::remove_all(path_, ec);
  }
  WorkFolder(const WorkFolder&) = delete;
  WorkFolder& operator=(const WorkFolder&) = delete;
  const fs::path& path() const { return path_; }
  void release() { released_ = true; }

private:
  fs::path path_;
  bool released_{false};
};

/// OUTDIR must not exist, or be an empty folder, or --force replaces it.
void
checkOutdir(const RunOptions& opt)
{
  std::error_code ec;
  const fs::path out(opt.outdir);
  if (!fs::exists(out, ec) || opt.force)
    return;
  if (!fs::is_directory(out, ec))
    throw UsageError(opt.outdir + ": exists and is not a folder");
  if (!fs::is_empty(out, ec))
    throw UsageError(opt.outdir + ": exists and is not empty (--force replaces it)");
}

/// The input indices the chain dropped (not in `survivors`), one per line.
void
writeRemoved(const fs::path& path,
             std::size_t input_points,
             const pcl::Indices& survivors)
{
  std::vector<std::uint8_t> kept(input_points, 0);
  for (const auto i : survivors)
    if (i >= 0 && static_cast<std::size_t>(i) < input_points)
      kept[static_cast<std::size_t>(i)] = 1;
  std::ofstream f(path);
  for (std::size_t i = 0; i < input_points; ++i)
    if (!kept[i])
      f << i << '\n';
  f.flush();
  if (!f)
    throw Error(path.string() + ": cannot write");
}

/// Every file of the run into `dir`.
void
writeRun(const RunOptions& opt,
         const fs::path& dir,
         const io::CloudData& data,
         const PipelineResult& chain,
         const CurvatureLines& lines,
         const pcl::PolygonMesh& mesh)
{
  std::string err;
  const Eigen::Vector3d& shift = opt.common.shift;
  if (!io::writeCloud(
          (dir / "cleaned.pcd").string(), *chain.cloud, nullptr, &err, true, shift))
    throw Error(err);
  const auto curvature = curvatureCloudOf(*chain.cloud, *chain.model);
  const pcl::PCLPointCloud2 labels =
      regionBlob(*chain.model, curvature.width, curvature.height);
  if (!io::writeCloud(
          (dir / "curvature.pcd").string(), curvature, &labels, &err, true, shift))
    throw Error(err);
  writeRemoved(dir / "removed_indices.txt", data.cloud->size(), chain.survivors);
  if (!io::writePolylines(
          (dir / "lines.vtk").string(), polylinesOf(lines.lines, shift), &err))
    throw Error(err);
  for (const char* name : {"mesh.ply", "mesh.vtk"})
    if (!io::writeMesh((dir / name).string(), mesh, &err))
      throw Error(err);
}

void
run(RunOptions& opt)
{
  applyCommon(opt.common);
  if (!std::isnan(opt.spacing)) {
    opt.stage.line_options.spacing = opt.spacing;
    opt.stage.line_options.spacing_turn = 0.0;
  }
  detail::OptionCheck check("run");
  detail::checkOptions(opt.stage, check);
  requireValid(check, {{"line_options.spacing", "--spacing"}});
  if (!std::isnan(opt.spacing) && !(opt.spacing > 0.0))
    throw UsageError("--spacing must be positive");
  checkOutdir(opt);
  io::CloudData data = readInput(opt.input, opt.common);
  const auto start = std::chrono::steady_clock::now();
  const fs::path out(opt.outdir);
  WorkFolder work(out.string() + ".partial");
  std::error_code ec;
  fs::remove_all(work.path(), ec);
  if (!fs::create_directories(work.path(), ec))
    throw Error(work.path().string() + ": cannot create (" + ec.message() + ")");

  nlohmann::json report;
  pcl::PointCloud<pcl::PointNormal>::ConstPtr cloud;
  PipelineResult chain;
  auto lines = std::make_shared<CurvatureLines>(chainAndLines(opt.input,
                                                              data,
                                                              opt.stage.line_options,
                                                              opt.chain,
                                                              false,
                                                              opt.common,
                                                              1.0,
                                                              report,
                                                              cloud,
                                                              &chain));
  pcl::PolygonMesh mesh;
  report["mesher"] =
      toJson(meshLines(opt.input, opt.stage, cloud, lines, opt.common, mesh));
  writeRun(opt, work.path(), data, chain, *lines, mesh);
  if (opt.pictures)
    writeRunPictures(
        work.path(), *chain.cloud, *chain.model, *lines, mesh, opt.common, report);
  report.update({{"command", "run"},
                 {"input", opt.input},
                 {"output", opt.outdir},
                 {"success", true},
                 {"seconds", secondsSince(start)},
                 {"options", toJson(opt.stage)},
                 {"chain_options", toJson(opt.chain)}});
  Common in_folder = opt.common; // threads and shift stated as in --report
  in_folder.report = (work.path() / "report.json").string();
  writeReport(in_folder, report);
  if (fs::exists(out, ec))
    fs::remove_all(out, ec); // empty, or --force
  fs::rename(work.path(), out, ec);
  if (ec)
    throw Error(opt.outdir + ": cannot rename the finished run into place (" +
                ec.message() + ")");
  work.release();
  const auto& m = report["mesher"];
  std::printf("%s: cleaned.pcd (%zu points, %zu removed), curvature.pcd, "
              "removed_indices.txt, lines.vtk (%zu lines), mesh.ply and mesh.vtk "
              "(%zu faces, %.1f%% quads), report.json (%.2f s)\n",
              opt.outdir.c_str(),
              chain.cloud->size(),
              data.cloud->size() - chain.cloud->size(),
              lines->lines.size(),
              m["output_faces"].get<std::size_t>(),
              100.0 * m["quad_ratio"].get<double>(),
              secondsSince(start));
  writeReport(opt.common, report);
}

} // namespace

void
registerRun(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<RunOptions>();
  CLI::App* cmd = root.add_subcommand(
      "run",
      "the whole pipeline into one folder: outlier removal, denoising, curvature, "
      "direction field, lines, quad mesh (every parameter from the cloud's spacing)");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option("OUTDIR",
                  opt->outdir,
                  "output folder: cleaned.pcd, curvature.pcd, removed_indices.txt, "
                  "lines.vtk, mesh.ply, mesh.vtk, report.json, curvature.png, "
                  "lines.png, mesh.png (written to "
                  "OUTDIR.partial, renamed when complete)")
      ->required();
  cmd->add_option("--spacing",
                  opt->spacing,
                  "evenly spaced lines at this spacing S (in h); default: chosen "
                  "from the curvature, 5 to 10 h");
  cmd->add_flag("--force", opt->force, "replace OUTDIR when it exists");
  cmd->add_flag(
      "--no-pictures",
      [opt](std::int64_t) { opt->pictures = false; },
      "no curvature.png, lines.png, mesh.png");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() { action = [opt]() { run(*opt); }; });
}

} // namespace app
} // namespace locus
