// locus outliers IN OUT: IRLSOutlierRemoval on a file (paper section 4.1).
#include "app.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/common/point_types.h>
#include <locus/features/normal_orientation.h>
#include <locus/filters/irls_outlier_removal.h>

#include <pcl/common/io.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace locus {
namespace app {

void registerOutliers(CLI::App& root, Action& action);

namespace {

/// The kept points' blob, written through a temporary sibling (removed if a
/// signal stops the run mid-write), with the input's sensor pose.
void
writeKept(const std::string& path,
          const pcl::PCLPointCloud2& blob,
          const pcl::PointCloud<pcl::PointNormal>& input,
          bool binary,
          const Eigen::Vector3d& shift)
{
  const OutputGuard guard(path);
  std::string err;
  if (!io::writeBlob(path,
                     blob,
                     &err,
                     binary,
                     input.sensor_origin_,
                     input.sensor_orientation_,
                     shift))
    throw Error(err);
}

/// The removed input indices (0-based), one per line, written atomically.
void
writeIndexFile(const std::string& path, const pcl::Indices& indices)
{
  const std::string tmp = path + ".locus-tmp";
  {
    std::ofstream out(tmp);
    if (!out)
      throw Error(path + ": cannot write the removed indices");
    for (const auto k : indices)
      out << k << '\n';
    if (!out)
      throw Error(path + ": cannot write the removed indices");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec)
    throw Error(path + ": cannot write the removed indices (" + ec.message() + ")");
}

/// Fails early (before the work) when the folder of an output does not exist.
void
checkFolder(const std::string& path, const char* what)
{
  const std::filesystem::path p(path);
  const auto dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw Error(std::string(what) + " " + path + ": folder " + dir.string() +
                " does not exist");
}

/// Fails early on an output cloud the writers do not know.
void
checkOutputPath(const std::string& path, const char* what)
{
  const io::Format f = io::formatFromPath(path);
  if (f != io::Format::Pcd && f != io::Format::Ply && f != io::Format::Xyz)
    throw Error(std::string(what) + " " + path +
                ": unknown output format (use .pcd, .ply or .xyz)");
  checkFolder(path, what);
}

/// x y z and the normals of `cloud` (PointNormal's `curvature` left out) plus the
/// fields of `extra` that these do not have.
pcl::PCLPointCloud2
mergeFields(const pcl::PointCloud<pcl::PointNormal>& cloud,
            const pcl::PCLPointCloud2& extra)
{
  pcl::PCLPointCloud2 own, xyz_normals;
  std::string err;
  if (!io::toBlob(cloud, nullptr, own, &err))
    throw Error(err);
  io::dropFields(own, {"curvature"}, xyz_normals);
  xyz_normals.header = own.header;
  pcl::PCLPointCloud2 merged;
  if (!io::mergeFields(xyz_normals, extra, merged, &err))
    throw Error(err);
  return merged;
}

/// `extra` with a `flags` field (uint32) whose outlier bit is set exactly for the
/// removed points; other bits of an existing LOCUS `flags` field are kept (a
/// foreign one, of another type, is carried as `input_flags`).
pcl::PCLPointCloud2
withOutlierFlags(const pcl::PCLPointCloud2& extra,
                 std::size_t rows,
                 const std::vector<std::uint8_t>& removed)
{
  std::vector<double> old;
  const bool had = io::hasLocusFlags(extra) && io::readField(extra, "flags", old);
  io::BlobBuilder builder(rows);
  const int field = builder.addField("flags", pcl::PCLPointField::UINT32);
  for (std::size_t i = 0; i < rows; ++i) {
    std::uint32_t f = had && std::isfinite(old[i]) && old[i] >= 0
                          ? static_cast<std::uint32_t>(old[i])
                          : 0u;
    f = removed[i] ? (f | FLAG_OUTLIER)
                   : (f & ~static_cast<std::uint32_t>(FLAG_OUTLIER));
    builder.set(i, field, static_cast<double>(f));
  }
  const pcl::PCLPointCloud2 flags = builder.release();
  pcl::PCLPointCloud2 rest, merged;
  io::dropFields(extra,
                 had ? std::vector<std::string>{"flags"} : std::vector<std::string>{},
                 rest);
  std::string err;
  if (!io::mergeFields(flags, rest, merged, &err))
    throw Error(err);
  return merged;
}

struct OutliersOptions
{
  std::string input, output, removed;
  bool keep_all{false}, ascii{false}, no_components{false};
  IRLSOutlierOptions stage; ///< the defaults are the filter's
  Common common;
};

/// The action of `locus outliers` (registered below).
void
runOutliers(const std::shared_ptr<OutliersOptions>& opt)
{
  applyCommon(opt->common);
  opt->stage.component_removal = !opt->no_components;
  // The tool writes points only: no survivor model, no flag read (votesOnly).
  opt->stage = opt->stage.votesOnly();
  opt->stage.compute_survivor_model = false;
  detail::OptionCheck check("outliers");
  detail::checkOptions(opt->stage, check);
  requireValid(check,
               {{"vote_fraction", "--vote-fraction"},
                {"max_iterations", "--iterations"},
                {"spacing", "--spacing"}});
  checkOutputPath(opt->output, "OUT");
  if (!opt->removed.empty())
    checkFolder(opt->removed, "--removed-indices");
  const auto start = std::chrono::steady_clock::now();
  io::CloudData data = readInput(opt->input, opt->common);
  const std::size_t n = data.cloud->size();
  requireMemory(opt->input, n, "outliers", opt->common.memory_limit_gb);
  const TileContext tile =
      loadTileContext(opt->common.manifest, opt->input, data.shift);
  applyTile(tile, opt->stage);
  const auto threads = static_cast<unsigned int>(opt->common.threads);

  auto cloud = data.cloud;
  const bool estimate_normals = !data.has_normals;
  if (estimate_normals) {
    OrientedNormalsOptions normal_options;
    if (!opt->common.quiet)
      std::fprintf(stderr,
                   "%s has no normals: estimating oriented PCA normals (k = %d, "
                   "minimum spanning tree orientation)\n",
                   opt->input.c_str(),
                   normal_options.k);
    normal_options.threads = threads;
    auto oriented = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    if (!estimateOrientedNormals(*data.cloud, *oriented, normal_options))
      throw Error(opt->input + ": cannot estimate normals (too few valid points)");
    cloud = oriented;
  }

  Progress progress(opt->common, "outliers");
  IRLSOutlierRemoval<pcl::PointNormal> filter(true);
  filter.setInputCloud(cloud);
  filter.setNumberOfThreads(threads);
  filter.setOptions(opt->stage);
  filter.setProgressCallback(progress.callback());
  pcl::Indices kept;
  filter.filter(kept);
  const IRLSOutlierReport& report = filter.getReport();
  if (!report.success)
    throw Error(opt->input + ": outlier removal failed: " + report.message);
  progress.done();
  const pcl::Indices& removed = *filter.getRemovedIndices();

  pcl::PCLPointCloud2 blob;
  if (opt->keep_all) {
    std::vector<std::uint8_t> is_removed(n, 0);
    for (const auto k : removed)
      is_removed[static_cast<std::size_t>(k)] = 1;
    blob = mergeFields(*cloud, withOutlierFlags(data.extra, n, is_removed));
  } else {
    pcl::PointCloud<pcl::PointNormal> survivors;
    pcl::copyPointCloud(*cloud, kept, survivors);
    pcl::PCLPointCloud2 extra;
    if (!data.extra.fields.empty())
      pcl::copyPointCloud(data.extra, kept, extra);
    blob = mergeFields(survivors, extra);
  }
  writeKept(opt->output, blob, *data.cloud, !opt->ascii, opt->common.shift);
  if (!opt->removed.empty())
    writeIndexFile(opt->removed, removed);

  std::printf("%s: %zu of %zu points kept, %zu removed (%zu non-finite, %zu voted "
              "out, %zu isolated, %zu unsupported, %zu in %zu small components)%s\n",
              opt->output.c_str(),
              kept.size(),
              n,
              removed.size(),
              report.non_finite,
              report.voted_out,
              report.isolated_boundary,
              report.unsupported,
              report.small_components,
              report.components_removed,
              opt->keep_all ? "; every point written, outliers flagged" : "");
  nlohmann::json json = toJson(report);
  json.update({{"command", "outliers"},
               {"input", opt->input},
               {"output", opt->output},
               {"options", toJson(opt->stage)},
               {"points", n},
               {"kept", kept.size()},
               {"normals_estimated", estimate_normals},
               {"keep_all", opt->keep_all},
               {"seconds", secondsSince(start)}});
  if (!opt->removed.empty())
    json["removed_indices"] = opt->removed;
  writeReport(opt->common, json);
}

} // namespace

void
registerOutliers(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<OutliersOptions>();
  CLI::App* cmd = root.add_subcommand(
      "outliers",
      "remove outliers by the votes of the robust curvature fits (IRLS weights)");
  cmd->add_option("IN", opt->input, "input cloud (.pcd .ply .xyz .pts .txt .obj .off)")
      ->required();
  cmd->add_option("OUT",
                  opt->output,
                  "output cloud (.pcd .ply .xyz): the survivors in input order, "
                  "with the input's other fields")
      ->required();
  cmd->add_option("--removed-indices",
                  opt->removed,
                  "write the removed input indices (0-based), one per line");
  cmd->add_flag("--keep-all",
                opt->keep_all,
                "write every point, with the outlier bit (4) of 'flags' set on the "
                "removed ones");
  cmd->add_option("--vote-fraction",
                  opt->stage.vote_fraction,
                  "a point is an outlier when more than this share of its votes say so")
      ->capture_default_str();
  cmd->add_option("--iterations",
                  opt->stage.max_iterations,
                  "vote rounds (re-estimating the survivors between rounds)")
      ->capture_default_str();
  cmd->add_option("--spacing",
                  opt->stage.spacing,
                  "the spacing h of the length rules (0 = from the survivors)")
      ->capture_default_str();
  cmd->add_flag("--no-components",
                opt->no_components,
                "keep small clusters far from the surface (no component rule)");
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  addManifestOption(*cmd, opt->common.manifest);
  cmd->callback([opt, &action]() { action = [opt]() { runOutliers(opt); }; });
}

} // namespace app
} // namespace locus
