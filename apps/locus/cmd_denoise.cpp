// locus denoise IN OUT: the global normal energy of Kalogerakis et al. 2009.
#include "app.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/filters/irls_outlier_removal.h>
#include <locus/filters/normal_driven_denoising.h>

#include <pcl/common/io.h>

#include <cstdio>

namespace locus {
namespace app {

namespace {

/// IRLSOutlierRemoval at its defaults on `data`: the survivors (in input order)
/// into `cloud` and `extra`, its report into `report`; the survivors' model.
CurvatureModel::ConstPtr
removeOutliers(const io::CloudData& data,
               const Common& common,
               const TileContext& tile,
               const std::string& input,
               pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
               pcl::PCLPointCloud2& extra,
               nlohmann::json& report)
{
  Progress progress(common, "outliers");
  IRLSOutlierRemoval<pcl::PointNormal> sor;
  // The survivor model goes to the denoiser, which reads no umbilic or flat
  // flag (votesOnly).
  IRLSOutlierOptions options = IRLSOutlierOptions().votesOnly();
  applyTile(tile, options);
  sor.setOptions(options);
  sor.setNumberOfThreads(static_cast<unsigned int>(common.threads));
  sor.setInputCloud(data.cloud);
  pcl::PointCloud<pcl::PointNormal> kept;
  sor.filter(kept);
  if (!sor.getReport().success)
    throw Error(input + ": outlier removal failed: " + sor.getReport().message);
  progress.done();
  const pcl::Indices& survivors = sor.getSurvivorIndices();
  cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(*data.cloud, survivors, *cloud);
  if (extra.width * extra.height > 0)
    pcl::copyPointCloud(data.extra, survivors, extra);
  report["outlier_removal"] = toJson(sor.getReport());
  report["outliers_removed"] = data.cloud->size() - survivors.size();
  return sor.getCurvatureModel();
}

} // namespace

namespace {

struct DenoiseOptions
{
  std::string input, output;
  bool remove_outliers{false}, ascii{false}, along_normal{false}, no_crease{false},
      no_transport{false};
  std::string motion{"bounded"};
  NormalDenoisingOptions stage; ///< the defaults are the filter's
  Common common;
};

/// The action of `locus denoise` (registered below).
void
runDenoise(const std::shared_ptr<DenoiseOptions>& opt)
{
  applyCommon(opt->common);
  NormalDenoisingOptions& stage = opt->stage;
  if (opt->along_normal)
    opt->motion = "along-normal";
  stage.motion = opt->motion == "free"           ? DenoisingMotion::Free
                 : opt->motion == "along-normal" ? DenoisingMotion::AlongNormal
                                                 : DenoisingMotion::Bounded;
  stage.crease_targets = !opt->no_crease;
  stage.transport_targets = !opt->no_transport;
  detail::OptionCheck check("denoise");
  detail::checkOptions(stage, check);
  requireValid(check,
               {{"max_iterations", "--iterations"},
                {"outer_iterations", "--outer"},
                {"epsilon", "--epsilon"},
                {"tangent_bound", "--tangent-bound"},
                {"spacing", "--spacing"},
                {"noise_scale", "--noise-scale"}});
  requireCloudOutput(opt->output);
  io::CloudData data = readInput(opt->input, opt->common);
  requireMemory(opt->input, data.cloud->size(), "denoise", opt->common.memory_limit_gb);
  const TileContext tile =
      loadTileContext(opt->common.manifest, opt->input, data.shift);
  applyTile(tile, stage, opt->remove_outliers);
  const auto start = std::chrono::steady_clock::now();
  ensureNormals(data, opt->common, opt->input);
  const auto threads = static_cast<unsigned int>(opt->common.threads);
  nlohmann::json report{{"command", "denoise"},
                        {"input", opt->input},
                        {"output", opt->output},
                        {"input_points", data.cloud->size()}};

  // Optional outlier removal: the survivors and their curvature model.
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud = data.cloud;
  pcl::PCLPointCloud2 extra = data.extra;
  CurvatureModel::ConstPtr model;
  if (opt->remove_outliers)
    model = removeOutliers(data, opt->common, tile, opt->input, cloud, extra, report);

  Progress progress(opt->common, "denoise");
  NormalDrivenDenoising<pcl::PointNormal> denoiser(threads);
  denoiser.setInputCloud(cloud);
  if (model && model->matches(*cloud))
    denoiser.setCurvatureModel(model);
  denoiser.setOptions(stage);
  denoiser.setProgressCallback(progress.callback());
  pcl::PointCloud<pcl::PointNormal> out;
  denoiser.filter(out);
  const DenoisingReport& result = denoiser.getReport();
  if (!result.success || out.size() != cloud->size())
    throw Error(opt->input + ": denoising failed: " + result.message);
  progress.done();
  if (!opt->remove_outliers) {
    out.width = data.cloud->width;
    out.height = data.cloud->height;
  }
  out.sensor_origin_ = data.cloud->sensor_origin_;
  out.sensor_orientation_ = data.cloud->sensor_orientation_;
  std::string err;
  const OutputGuard output_guard(opt->output); // its temporary file, if stopped
  if (!io::writeCloud(opt->output, out, &extra, &err, !opt->ascii, opt->common.shift))
    throw Error(err);
  const double seconds = secondsSince(start);
  std::printf("%s: %zu points moved, %zu held fixed; energy %.6g -> %.6g in %d "
              "iterations (%.2f s)\n",
              opt->output.c_str(),
              out.size() - result.fixed_points,
              result.fixed_points,
              result.initial_energy,
              result.final_energy,
              result.iterations,
              seconds);
  report.update(toJson(result));
  report["options"] = toJson(stage);
  report["tile"] = toJson(tile);
  report["denoise_seconds"] = result.seconds;
  report["seconds"] = seconds;
  writeReport(opt->common, report);
}

} // namespace

void
registerDenoise(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<DenoiseOptions>();
  CLI::App* cmd = root.add_subcommand(
      "denoise",
      "move points so that their neighbourhood triangles agree with the robustly "
      "corrected normals (Kalogerakis et al. 2009, section 4.2)");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option("OUT",
                  opt->output,
                  "output cloud (.pcd .ply .xyz): same points and order, moved, with "
                  "the corrected normals")
      ->required();
  cmd->add_flag("--remove-outliers",
                opt->remove_outliers,
                "run IRLSOutlierRemoval first (the output then holds the survivors, in "
                "input order)");
  cmd->add_option("--iterations", opt->stage.max_iterations, "L-BFGS iteration cap")
      ->capture_default_str();
  cmd->add_option("--outer",
                  opt->stage.outer_iterations,
                  "outer iterations (each further one re-estimates the neighbourhoods "
                  "and corrected normals on the moved points)")
      ->capture_default_str();
  cmd->add_option(
         "--epsilon", opt->stage.epsilon, "smoothing of the square root at zero")
      ->capture_default_str();
  cmd->add_option(
         "--tangent-bound",
         opt->stage.tangent_bound,
         "bounded motion: the tangential bound over all outer iterations, in h")
      ->capture_default_str();
  cmd->add_option("--spacing", opt->stage.spacing, "the spacing h (0 = computed)")
      ->capture_default_str();
  cmd->add_option("--noise-scale",
                  opt->stage.noise_scale,
                  "the noise's standard deviation along the normal, in the cloud's "
                  "units, when known (default: estimated robustly from the cloud); "
                  "it scales the crease detection and the motion bound")
      ->capture_default_str();
  cmd->add_option("--motion",
                  opt->motion,
                  "bounded: each coordinate in the frame of the target normal, "
                  "smoothly bounded (0.3 h tangentially in all, four noise scales "
                  "along the normal); free: every coordinate (the paper's); "
                  "along-normal: along the target normal only")
      ->capture_default_str()
      ->check(CLI::IsMember({"bounded", "free", "along-normal"}));
  cmd->add_flag(
      "--along-normal", opt->along_normal, "the same as --motion along-normal");
  cmd->add_flag("--no-transport",
                opt->no_transport,
                "one target normal per point for all its fan triangles (the paper's), "
                "instead of the normal carried to each triangle's centroid by the "
                "fitted curvature tensor");
  cmd->add_flag("--no-crease",
                opt->no_crease,
                "target the corrected normals everywhere, with full fans (the "
                "paper's; rounds sharp edges)");
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  addManifestOption(*cmd, opt->common.manifest);
  cmd->callback([opt, &action]() { action = [opt]() { runDenoise(opt); }; });
}

} // namespace app
} // namespace locus
