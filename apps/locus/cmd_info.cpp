// locus info IN: size, fields, bounds, spacing, normals.
#include "app.h"

#include <locus/common/spacing.h>

#include <cmath>
#include <cstdio>

namespace locus {
namespace app {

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
  cmd->add_option("IN", opt->input, "input cloud (.pcd .ply .xyz .pts .txt .obj .off)")
      ->required();
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      const io::CloudData data = readInput(opt->input);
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
      std::printf("normals:   %s", data.has_normals ? "yes" : "no");
      if (bad_normals)
        std::printf(" (%zu zero or non-finite)", bad_normals);
      std::printf("\n");
      if (!box.isEmpty()) {
        std::printf("bounds:    [%g %g %g] .. [%g %g %g]\n",
                    box.min().x(),
                    box.min().y(),
                    box.min().z(),
                    box.max().x(),
                    box.max().y(),
                    box.max().z());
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
      report["has_normals"] = data.has_normals;
      report["invalid_normals"] = bad_normals;
      report["faces"] = data.faces.size();
      if (!box.isEmpty()) {
        report["bounds_min"] = {box.min().x(), box.min().y(), box.min().z()};
        report["bounds_max"] = {box.max().x(), box.max().y(), box.max().z()};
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
