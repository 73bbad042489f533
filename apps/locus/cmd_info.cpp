// locus info IN: size, fields, bounds, spacing, normals.
#include "app.h"

#include <locus/common/spacing.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace locus {
namespace app {

namespace {

const char*
typeName(std::uint8_t datatype)
{
  switch (datatype) {
  case pcl::PCLPointField::INT8:
    return "int8";
  case pcl::PCLPointField::UINT8:
    return "uint8";
  case pcl::PCLPointField::INT16:
    return "int16";
  case pcl::PCLPointField::UINT16:
    return "uint16";
  case pcl::PCLPointField::INT32:
    return "int32";
  case pcl::PCLPointField::UINT32:
    return "uint32";
  case pcl::PCLPointField::FLOAT32:
    return "float32";
  case pcl::PCLPointField::FLOAT64:
    return "float64";
  default:
    return "unknown";
  }
}

/// Prints every extra field (type, range of its finite values) and returns
/// the same as JSON.
nlohmann::json
describeExtraFields(const pcl::PCLPointCloud2& extra)
{
  nlohmann::json fields = nlohmann::json::array();
  bool first = true;
  for (const auto& f : extra.fields) {
    if (f.name.empty() || f.name == "_")
      continue;
    std::vector<double> v;
    io::readField(extra, f.name, v);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    std::size_t finite = 0;
    for (const double x : v)
      if (std::isfinite(x)) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
        ++finite;
      }
    const std::string count = f.count > 1 ? "[" + std::to_string(f.count) + "]" : "";
    std::printf("%s%s %s%s",
                first ? "extra:     " : "           ",
                f.name.c_str(),
                typeName(f.datatype),
                count.c_str());
    if (finite)
      std::printf(" %.10g .. %.10g", lo, hi);
    if (finite < v.size())
      std::printf(" (%zu not finite)", v.size() - finite);
    std::printf("\n");
    first = false;
    fields.push_back({{"name", f.name},
                      {"type", typeName(f.datatype)},
                      {"count", f.count},
                      {"min", finite ? nlohmann::json(lo) : nlohmann::json(nullptr)},
                      {"max", finite ? nlohmann::json(hi) : nlohmann::json(nullptr)}});
  }
  return fields;
}

} // namespace

void
registerInfo(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string input;
    Common common;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "info", "print size, fields, bounds, spacing and whether normals are present");
  cmd->add_option(
         "IN", opt->input, "input cloud (.pcd .ply .xyz .pts .txt .las .obj .off)")
      ->required();
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      const io::CloudData data = readInput(opt->input, opt->common);
      const auto& cloud = *data.cloud;
      const std::size_t finite = countFinite(cloud);
      const auto box = finiteBounds(cloud);
      // Spacing from at most 100k query points: exact below that size.
      const double h = meanSpacing(cloud, 100000);
      std::size_t bad_normals = 0;
      if (data.has_normals)
        for (const auto& p : cloud.points) {
          const float n2 = p.normal_x * p.normal_x + p.normal_y * p.normal_y +
                           p.normal_z * p.normal_z;
          if (!std::isfinite(n2) || n2 < 1e-12f)
            ++bad_normals;
        }
      std::vector<std::string> fields = {"x", "y", "z"};
      if (data.has_normals)
        fields.insert(fields.end(), {"normal_x", "normal_y", "normal_z"});
      for (const auto& f : io::fieldNames(data.extra))
        fields.push_back(f);
      std::string field_list;
      for (const auto& f : fields)
        field_list += (field_list.empty() ? "" : " ") + f;
      const Eigen::Vector4f& o = cloud.sensor_origin_;
      const Eigen::Quaternionf& q = cloud.sensor_orientation_;

      std::printf("file:      %s\n", opt->input.c_str());
      std::printf("format:    %s\n", io::formatName(data.format));
      std::printf("points:    %zu", cloud.size());
      if (cloud.height > 1)
        std::printf(" (organized %u x %u)", cloud.width, cloud.height);
      std::printf("\nfinite:    %zu%s\n",
                  finite,
                  finite == cloud.size() ? "" : " (the rest have NaN or infinite xyz)");
      std::printf("fields:    %s\n", field_list.c_str());
      const nlohmann::json extra_fields = describeExtraFields(data.extra);
      const Eigen::Vector3d& shift = data.shift;
      if (shift.isZero())
        std::printf("shift:     none\n");
      else
        std::printf("shift:     %.15g %.15g %.15g (global shift: bounds below are in "
                    "the original frame, the stages compute in local coordinates)\n",
                    shift.x(),
                    shift.y(),
                    shift.z());
      std::printf("normals:   %s", data.has_normals ? "yes" : "no");
      if (bad_normals)
        std::printf(" (%zu zero or non-finite)", bad_normals);
      std::printf("\n");
      const Eigen::Vector3d lo = box.min().cast<double>() + shift;
      const Eigen::Vector3d hi = box.max().cast<double>() + shift;
      if (!box.isEmpty()) {
        std::printf("bounds:    [%.10g %.10g %.10g] .. [%.10g %.10g %.10g]\n",
                    lo.x(),
                    lo.y(),
                    lo.z(),
                    hi.x(),
                    hi.y(),
                    hi.z());
        std::printf("diagonal:  %g\n", box.diagonal().norm());
      }
      if (std::isfinite(h))
        std::printf("spacing h: %g (mean nearest-neighbour distance)\n", h);
      else
        std::printf("spacing h: n/a (fewer than two distinct points)\n");
      if (!data.faces.empty())
        std::printf("faces:     %zu (mesh input: its vertices are the cloud)\n",
                    data.faces.size());
      std::printf("viewpoint: %g %g %g %g %g %g %g\n",
                  o[0],
                  o[1],
                  o[2],
                  q.w(),
                  q.x(),
                  q.y(),
                  q.z());

      nlohmann::json report;
      report["command"] = "info";
      report["file"] = opt->input;
      report["format"] = io::formatName(data.format);
      report["points"] = cloud.size();
      report["width"] = cloud.width;
      report["height"] = cloud.height;
      report["finite_points"] = finite;
      report["fields"] = fields;
      report["extra_fields"] = extra_fields;
      report["has_normals"] = data.has_normals;
      report["invalid_normals"] = bad_normals;
      report["faces"] = data.faces.size();
      if (!box.isEmpty()) {
        report["bounds_min"] = {lo.x(), lo.y(), lo.z()};
        report["bounds_max"] = {hi.x(), hi.y(), hi.z()};
        report["diagonal"] = box.diagonal().norm();
      }
      report["spacing"] =
          std::isfinite(h) ? nlohmann::json(h) : nlohmann::json(nullptr);
      report["viewpoint"] = {o[0], o[1], o[2], q.w(), q.x(), q.y(), q.z()};
      writeReport(opt->common, report);
    };
  });
}

} // namespace app
} // namespace locus
