// locus run IN OUTDIR: the whole chain in one folder (the cleaned cloud, the
// curvature, the removed points, the lines, the mesh, the report), written to
// OUTDIR.partial and renamed to OUTDIR only when every file is written.
#include "app.h"
#include "chain.h"
#include "render_pictures.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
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
  /// The last stage: "field", "lines" or "mesh".
  std::string until{"mesh"};
  /// Stages not run: "outliers", "denoising", "pictures".
  std::vector<std::string> skip;
  std::string up{"z"}; ///< the axis up in the pictures
  /// The input is a tile of a larger scan (--manifest): a tile of outliers
  /// only is a result (empty products), not an error.
  bool tile{false};
  Common common;
  bool skips(const std::string& stage) const
  {
    return std::find(skip.begin(), skip.end(), stage) != skip.end();
  }
};

/// Removes the work folder unless release() was called (a failed run leaves
/// nothing that looks complete).
class WorkFolder
{
public:
  explicit WorkFolder(fs::path path) : path_(std::move(path))
  {
    registerCleanup(path_.string()); // a run stopped by the signal watcher
  }
  ~WorkFolder()
  {
    std::error_code ec;
    if (!released_)
      fs::remove_all(path_, ec);
    unregisterCleanup(path_.string());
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

/// The stages of a run, counted ("[3/7] denoising"), each timed and its peak
/// resident memory measured; report["stages"] gets one row per stage.
class Stages
{
public:
  Stages(const Common& common, std::size_t count, nlohmann::json& rows) :
      common_(common), count_(count), rows_(rows)
  {}
  ~Stages() { end(); }
  /// Ends the stage that runs and starts `name`.
  void begin(const std::string& name)
  {
    throwIfCancelled(); // between steps, whether or not the step polls
    end();
    ++index_;
    count_ = std::max(count_, index_);
    name_ = name;
    resetPeakMemory();
    start_ = std::chrono::steady_clock::now();
    const std::string label =
        "[" + std::to_string(index_) + "/" + std::to_string(count_) + "] " + name;
    if (progress_)
      progress_->next(label);
    else
      progress_.emplace(common_, label);
  }
  /// Progress within the stage.
  bool operator()(double fraction)
  {
    return !cancelRequested() && (!progress_ || (*progress_)(fraction));
  }
  void end()
  {
    if (name_.empty())
      return;
    rows_.push_back({{"stage", name_},
                     {"seconds", secondsSince(start_)},
                     {"peak_memory_mb", peakMemoryBytes() / 1048576.0}});
    name_.clear();
  }
  void done()
  {
    end();
    if (progress_)
      progress_->done();
  }

private:
  const Common& common_;
  std::optional<Progress> progress_;
  std::size_t count_, index_{0};
  nlohmann::json& rows_;
  std::string name_;
  std::chrono::steady_clock::time_point start_;
};

/// What a run made (the lines and the mesh only when the run went that far).
struct RunResult
{
  PipelineResult chain;
  std::shared_ptr<CurvatureLines> lines;
  pcl::PolygonMesh mesh;
  bool has_mesh{false};
  bool empty{false}; ///< a tile whose every point is an outlier
};

/// Every file of the run into `dir`.
void
writeRun(const RunOptions& opt,
         const fs::path& dir,
         const io::CloudData& data,
         const RunResult& result)
{
  std::string err;
  const Eigen::Vector3d& shift = opt.common.shift;
  const PipelineResult& chain = result.chain;
  if (result.empty) { // no point left: the removed points only (report: empty_tile)
    writeRemoved(dir / "removed_indices.txt", data.cloud->size(), chain.survivors);
    return;
  }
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
  if (result.lines && !io::writePolylines((dir / "lines.vtk").string(),
                                          polylinesOf(result.lines->lines, shift),
                                          &err))
    throw Error(err);
  if (result.has_mesh)
    for (const char* name : {"mesh.ply", "mesh.vtk"})
      if (!io::writeMesh((dir / name).string(), result.mesh, &err))
        throw Error(err);
}

/// The stages a run will go through, after reading.
std::size_t
countStages(const RunOptions& opt, const io::CloudData& data)
{
  std::size_t n = 2; // field, write
  n += !data.has_normals;
  n += !opt.skips("outliers");
  n += !opt.skips("denoising");
  n += opt.until != "field";
  n += opt.until == "mesh";
  n += opt.pictures && !opt.skips("pictures");
  return n;
}

/// The chain (Pipeline), the lines and the mesh, as far as --until.
void
compute(RunOptions& opt,
        io::CloudData& data,
        Stages& stages,
        nlohmann::json& report,
        RunResult& result)
{
  const auto threads = static_cast<unsigned int>(opt.common.threads);
  PipelineOptions chain = opt.chain;
  chain.remove_outliers = !opt.skips("outliers");
  chain.denoise = !opt.skips("denoising");
  Pipeline pipeline(threads);
  pipeline.setOptions(chain);
  double span[2] = {0.0, 1.0};
  pipeline.setStepCallback([&](const std::string& step, double from, double to) {
    span[0] = from;
    span[1] = to;
    stages.begin(step);
  });
  pipeline.setProgressCallback(
      [&](double f) { return stages((f - span[0]) / (span[1] - span[0])); });
  if (!pipeline.run(data.cloud, result.chain)) {
    const PipelineReport& failed = pipeline.getReport();
    if (!opt.tile || failed.input_points == 0 ||
        failed.outliers_removed != failed.input_points)
      throw Error(opt.input + ": " + failed.message);
    // A tile of outliers only (a cell off the surface): every point removed,
    // nothing to denoise; the products are empty.
    result.chain.cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    result.chain.survivors.clear();
    result.chain.model = std::make_shared<CurvatureModel>();
    result.empty = true;
    report["pipeline"] = toJson(failed);
    report["pipeline"]["note"] = "every point of the tile is an outlier";
    return;
  }
  report["pipeline"] = toJson(pipeline.getReport());
  if (opt.until == "field")
    return;
  stages.begin("lines");
  CurvatureLineTracer<pcl::PointNormal> tracer(threads);
  tracer.setOptions(opt.stage.line_options);
  tracer.setInputCloud(result.chain.cloud);
  if (!tracer.setCurvatureModel(result.chain.model))
    throw Error(opt.input + ": the chain's model does not match its cloud");
  tracer.setProgressCallback([&](double f) { return stages(f); });
  result.lines = std::make_shared<CurvatureLines>();
  if (!tracer.traceNetwork(*result.lines))
    throw Error(opt.input + ": lines failed: " + tracer.getReport().message);
  report["tracer"] = toJson(tracer.getReport());
  if (opt.until == "lines")
    return;
  stages.begin("mesh");
  Common quiet = opt.common;
  quiet.quiet = true; // the stage line is the run's
  report["mesher"] = toJson(meshLines(
      opt.input, opt.stage, result.chain.cloud, result.lines, quiet, result.mesh));
  result.has_mesh = true;
}

/// Checks the options before any work.
void
checkRun(RunOptions& opt)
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
  if (opt.until != "field" && opt.until != "lines" && opt.until != "mesh")
    throw UsageError("--until " + opt.until + ": expected field, lines or mesh");
  for (const auto& s : opt.skip)
    if (s != "outliers" && s != "denoising" && s != "pictures")
      throw UsageError("--skip " + s + ": expected outliers, denoising or pictures");
  if (opt.up != "x" && opt.up != "y" && opt.up != "z")
    throw UsageError("--up " + opt.up + ": expected x, y or z");
  checkOutdir(opt);
}

/// Moves the finished work folder to OUTDIR.
void
publish(const RunOptions& opt, WorkFolder& work)
{
  std::error_code ec;
  const fs::path out(opt.outdir);
  if (fs::exists(out, ec))
    fs::remove_all(out, ec); // empty, or --force
  fs::rename(work.path(), out, ec);
  if (ec)
    throw Error(opt.outdir + ": cannot rename the finished run into place (" +
                ec.message() + ")");
  work.release();
}

/// The largest peak of the stages (MB).
double
peakOf(const nlohmann::json& stages)
{
  double peak = 0.0;
  for (const auto& row : stages)
    peak = std::max(peak, row["peak_memory_mb"].get<double>());
  return peak;
}

/// The one-line summary on stdout.
void
summarize(const RunOptions& opt,
          const io::CloudData& data,
          const RunResult& result,
          const nlohmann::json& report,
          double seconds)
{
  if (result.empty) {
    std::printf("%s: every point of the tile is an outlier: removed_indices.txt, "
                "report.json (%.2f s)\n",
                opt.outdir.c_str(),
                seconds);
    return;
  }
  std::string made = "cleaned.pcd (" + std::to_string(result.chain.cloud->size()) +
                     " points, " +
                     std::to_string(data.cloud->size() - result.chain.cloud->size()) +
                     " removed), curvature.pcd, removed_indices.txt";
  if (result.lines)
    made += ", lines.vtk (" + std::to_string(result.lines->lines.size()) + " lines)";
  if (result.has_mesh) {
    const auto& m = report["mesher"];
    char buffer[96];
    std::snprintf(buffer,
                  sizeof buffer,
                  ", mesh.ply and mesh.vtk (%zu faces, %.1f%% quads)",
                  m["output_faces"].get<std::size_t>(),
                  100.0 * m["quad_ratio"].get<double>());
    made += buffer;
  }
  const auto& pictures = report["pictures"]["written"];
  for (const auto& p : pictures)
    made += ", " + p.get<std::string>();
  std::printf(
      "%s: %s, report.json (%.2f s)\n", opt.outdir.c_str(), made.c_str(), seconds);
}

void
run(RunOptions& opt)
{
  checkRun(opt);
  io::CloudData data = readInput(opt.input, opt.common);
  requireMemory(opt.input, data.cloud->size(), "run", opt.common.memory_limit_gb);
  const TileContext tile = loadTileContext(opt.common.manifest, opt.input, data.shift);
  opt.chain.remove_outliers = !opt.skips("outliers");
  opt.chain.denoise = !opt.skips("denoising");
  applyTile(tile, opt.chain);
  opt.tile = tile.tile >= 0;
  const auto start = std::chrono::steady_clock::now();
  WorkFolder work(opt.outdir + ".partial");
  std::error_code ec;
  fs::remove_all(work.path(), ec);
  if (!fs::create_directories(work.path(), ec))
    throw Error(work.path().string() + ": cannot create (" + ec.message() + ")");
  nlohmann::json report;
  report["tile"] = toJson(tile);
  report["stages"] = nlohmann::json::array();
  report["pictures"] = {{"written", nlohmann::json::array()}};
  RunResult result;
  {
    Stages stages(opt.common, countStages(opt, data), report["stages"]);
    compute(opt, data, stages, report, result);
    stages.begin("write");
    writeRun(opt, work.path(), data, result);
    if (opt.pictures && !opt.skips("pictures") && !result.empty) {
      stages.begin("pictures");
      writeRunPictures(work.path(),
                       *result.chain.cloud,
                       *result.chain.model,
                       result.lines.get(),
                       result.has_mesh ? &result.mesh : nullptr,
                       opt.common,
                       opt.up[0] - 'x',
                       report);
    }
    stages.done();
  }
  report.update({{"command", "run"},
                 {"input", opt.input},
                 {"output", opt.outdir},
                 {"success", true},
                 {"seconds", secondsSince(start)},
                 {"until", opt.until},
                 {"empty_tile", result.empty},
                 {"skip", opt.skip},
                 {"peak_memory_mb", peakOf(report["stages"])},
                 {"options", toJson(opt.stage)},
                 {"chain_options", toJson(opt.chain)}});
  Common in_folder = opt.common; // threads and shift stated as in --report
  in_folder.report = (work.path() / "report.json").string();
  writeReport(in_folder, report);
  publish(opt, work);
  summarize(opt, data, result, report, secondsSince(start));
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
  cmd->add_option("--until",
                  opt->until,
                  "the last stage: field (cleaned.pcd, curvature.pcd), lines (and "
                  "lines.vtk) or mesh (everything)")
      ->capture_default_str();
  cmd->add_option("--up", opt->up, "the axis pointing up in the pictures: x, y or z")
      ->capture_default_str();
  cmd->add_option("--skip",
                  opt->skip,
                  "a stage not to run: outliers, denoising or pictures (repeatable)");
  cmd->add_flag(
      "--no-pictures",
      [opt](std::int64_t) { opt->pictures = false; },
      "no curvature.png, lines.png, mesh.png");
  addCommonOptions(*cmd, opt->common);
  addManifestOption(*cmd, opt->common.manifest);
  cmd->callback([opt, &action]() { action = [opt]() { run(*opt); }; });
}

} // namespace app
} // namespace locus
