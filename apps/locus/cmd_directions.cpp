// locus directions IN OUT: umbilic regions, optional global smoothing of the
// principal directions and the singularity count (Kalogerakis et al. 2009,
// sections 4.3 and 5.1).
#include "app.h"
#include "chain.h"
#include "report_json.h"
#include "tiles.h"

#include <locus/common/point_types.h>
#include <locus/features/principal_direction_field.h>

#include <pcl/PCLPointField.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

namespace locus {
namespace app {

/// One INT32 field `umbilic_region` per point (-1 = none).
pcl::PCLPointCloud2
regionBlob(const CurvatureModel& model, std::uint32_t width, std::uint32_t height)
{
  pcl::PCLPointCloud2 blob;
  pcl::PCLPointField field;
  field.name = "umbilic_region";
  field.offset = 0;
  field.datatype = pcl::PCLPointField::INT32;
  field.count = 1;
  blob.fields.push_back(field);
  blob.point_step = 4;
  blob.width = width;
  blob.height = height;
  blob.row_step = blob.point_step * width;
  blob.is_dense = true;
  blob.data.resize(static_cast<std::size_t>(blob.point_step) * model.size());
  for (std::size_t i = 0; i < model.size(); ++i) {
    const std::int32_t label = model.umbilicRegion(i);
    std::memcpy(blob.data.data() + 4 * i, &label, 4);
  }
  return blob;
}

pcl::PointCloud<PointCurvature>
curvatureCloudOf(const pcl::PointCloud<pcl::PointNormal>& cloud,
                 const CurvatureModel& model)
{
  pcl::PointCloud<PointCurvature> out;
  out.resize(model.size());
  out.width = cloud.width;
  out.height = cloud.height;
  out.is_dense = cloud.is_dense;
  out.sensor_origin_ = cloud.sensor_origin_;
  out.sensor_orientation_ = cloud.sensor_orientation_;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < model.size() && i < cloud.size(); ++i) {
    const auto& p = cloud[i];
    const CurvatureRecord& r = model[i];
    PointCurvature& q = out[i];
    q.getVector3fMap() = p.getVector3fMap();
    q.getNormalVector3fMap() = p.getNormalVector3fMap();
    q.k1 = r.k1;
    q.k2 = r.k2;
    q.getD1Vector3fMap() = r.d1;
    q.getD2Vector3fMap() = r.d2;
    q.confidence = r.estimated() ? r.confidence : nan;
    q.flags = r.flags;
  }
  return out;
}

namespace {

const char*
sourceName(UmbilicDirectionSource s)
{
  switch (s) {
  case UmbilicDirectionSource::Estimate:
    return "estimate";
  case UmbilicDirectionSource::Pca:
    return "pca";
  case UmbilicDirectionSource::Boundary:
    return "boundary";
  case UmbilicDirectionSource::Reference:
    return "reference";
  }
  return "estimate";
}

} // namespace

void
registerDirections(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string input, output;
    DirectionFieldOptions stage; ///< the defaults are the field's
    bool ascii{false};
    Common common;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "directions",
      "principal-direction field: umbilic regions, optional global smoothing and "
      "singularities (Kalogerakis et al. 2009, sections 4.3 and 5.1)");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option("OUT",
                  opt->output,
                  "output cloud (.pcd .ply .xyz): x y z normal k1 k2 d1 d2 confidence "
                  "flags umbilic_region")
      ->required();
  cmd->add_option("--smooth",
                  opt->stage.smoothing,
                  "smooth the directions globally with this weight alpha in [0, 1) "
                  "(0 = off)")
      ->capture_default_str();
  cmd->add_option("--anisotropy-clamp",
                  opt->stage.anisotropy_clamp,
                  "clamp of the data term's weight max|k| / min|k|")
      ->capture_default_str();
  cmd->add_option("--iterations", opt->stage.max_iterations, "L-BFGS iteration cap")
      ->capture_default_str();
  cmd->add_option("--region-normal-angle",
                  opt->stage.region_normal_angle,
                  "umbilic neighbours join a region only when their corrected normals "
                  "are within this angle (degrees)")
      ->capture_default_str();
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  addManifestOption(*cmd, opt->common.manifest);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      detail::OptionCheck check("directions");
      detail::checkOptions(opt->stage, check);
      requireValid(check,
                   {{"smoothing", "--smooth"},
                    {"anisotropy_clamp", "--anisotropy-clamp"},
                    {"max_iterations", "--iterations"},
                    {"region_normal_angle", "--region-normal-angle"}});
      requireCloudOutput(opt->output);
      io::CloudData data = readInput(opt->input, opt->common);
      requireMemory(
          opt->input, data.cloud->size(), "directions", opt->common.memory_limit_gb);
      applyTile(loadTileContext(opt->common.manifest, opt->input, data.shift),
                opt->stage);
      const auto start = std::chrono::steady_clock::now();
      ensureNormals(data, opt->common, opt->input);
      Progress progress(opt->common, "directions");
      PrincipalDirectionField<pcl::PointNormal> field(
          static_cast<unsigned int>(opt->common.threads));
      field.setInputCloud(data.cloud);
      field.setOptions(opt->stage);
      field.setProgressCallback(progress.callback());
      CurvatureModel model;
      const DirectionFieldReport& report = field.getReport();
      if (!field.compute(model) || model.size() != data.cloud->size())
        throw Error(opt->input + ": direction field failed: " + report.message);
      progress.done();

      const pcl::PointCloud<PointCurvature> out = curvatureCloudOf(*data.cloud, model);
      pcl::PCLPointCloud2 extra;
      std::string err;
      if (!io::mergeFields(
              regionBlob(model, out.width, out.height), data.extra, extra, &err))
        throw Error(err);
      const OutputGuard output_guard(opt->output); // its temporary file, if stopped
      if (!io::writeCloud(
              opt->output, out, &extra, &err, !opt->ascii, opt->common.shift))
        throw Error(err);
      const double seconds = secondsSince(start);
      const auto& sing = field.getSingularities();
      const std::string smoothed =
          opt->stage.smoothing > 0
              ? ", smoothed from " +
                    std::to_string(field.getSingularitiesBeforeSmoothing().size())
              : std::string();
      std::printf("%s: %zu points, %zu umbilic regions, %zu singularities (index sum "
                  "%g)%s (%.2f s)\n",
                  opt->output.c_str(),
                  model.size(),
                  model.umbilicRegionCount(),
                  sing.size(),
                  report.index_sum,
                  smoothed.c_str(),
                  seconds);
      nlohmann::json regions = nlohmann::json::array();
      for (const auto& r : field.getUmbilicRegions())
        if (r.size >= opt->stage.min_region_size)
          regions.push_back(
              {{"label", r.label},
               {"points", r.size},
               {"neighbours", r.neighbours},
               {"centroid", {r.centroid.x(), r.centroid.y(), r.centroid.z()}},
               {"spectrum_ratio", r.spectrum_ratio},
               {"source", sourceName(r.source)},
               {"loop_index", r.loop_index}});
      nlohmann::json singular = nlohmann::json::array();
      for (const auto& s : sing)
        singular.push_back(
            {{"index", s.index},
             {"point", s.point},
             {"points", s.points},
             {"umbilic_region", s.umbilic_region},
             {"position", {s.position.x(), s.position.y(), s.position.z()}}});
      const std::size_t n = model.size();
      const std::size_t not_est = model.countFlag(FLAG_NOT_ESTIMATED);
      nlohmann::json json = toJson(report);
      json.update({{"command", "directions"},
                   {"input", opt->input},
                   {"output", opt->output},
                   {"options", toJson(opt->stage)},
                   {"estimated", n - not_est},
                   {"not_estimated", not_est},
                   {"umbilic", model.countFlag(FLAG_UMBILIC)},
                   {"flat", model.countFlag(FLAG_FLAT)},
                   {"regions", regions},
                   {"singularities", singular},
                   {"spacing", model.spacing()},
                   {"seconds", seconds},
                   {"points_per_second",
                    seconds > 0 ? static_cast<double>(n) / seconds : 0.0}});
      writeReport(opt->common, json);
    };
  });
}

} // namespace app
} // namespace locus
