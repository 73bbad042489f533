// locus normals IN OUT and locus curvature IN OUT.
#include "app.h"

#include <locus/common/point_types.h>
#include <locus/common/spacing.h>
#include <locus/features/normal_orientation.h>
#include <locus/features/robust_curvature_estimation.h>

#include <cmath>
#include <cstdio>

namespace locus {
namespace app {

void
registerNormals(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string input, output, mode{"mst"};
    int k{16};
    double radius{0.0};
    std::vector<float> viewpoint;
    bool ascii{false};
    Common common;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "normals", "oriented PCA normals (minimum spanning tree, Hoppe et al. 1992)");
  cmd->add_option("IN", opt->input, "input cloud")->required();
  cmd->add_option("OUT", opt->output, "output cloud (.pcd .ply .xyz)")->required();
  cmd->add_option("--k", opt->k, "neighbours of the PCA and of the orientation graph")
      ->default_val(16)
      ->check(CLI::Range(3, 1000));
  cmd->add_option("--radius",
                  opt->radius,
                  "PCA over the neighbours within this many spacings h instead of k")
      ->default_val(0.0);
  cmd->add_option("--mode",
                  opt->mode,
                  "mst: propagate along a minimum spanning tree, seeded at the highest "
                  "point pointing up (or facing --viewpoint); viewpoint: every normal "
                  "faces the viewpoint (the file's VIEWPOINT unless --viewpoint)")
      ->check(CLI::IsMember({"mst", "viewpoint"}))
      ->default_val("mst");
  cmd->add_option("--viewpoint", opt->viewpoint, "viewpoint X Y Z")->expected(3);
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      io::CloudData data = readInput(opt->input);
      const auto start = std::chrono::steady_clock::now();
      Progress progress(opt->common, "normals");
      OrientedNormalsOptions o;
      o.k = opt->k;
      o.radius_h = opt->radius;
      o.threads = static_cast<unsigned int>(opt->common.threads);
      o.mode = opt->mode == "viewpoint" ? NormalOrientationMode::Viewpoint
                                        : NormalOrientationMode::MinimumSpanningTree;
      if (opt->viewpoint.size() == 3)
        o.viewpoint =
            Eigen::Vector3f(opt->viewpoint[0], opt->viewpoint[1], opt->viewpoint[2]);
      pcl::PointCloud<pcl::PointNormal> out;
      if (!estimateOrientedNormals(*data.cloud, out, o))
        throw Error(opt->input + ": cannot estimate normals (too few valid points?)");
      progress.done();
      std::size_t failed = 0;
      for (const auto& p : out.points)
        failed += std::isfinite(p.normal_x) ? 0 : 1;
      std::string err;
      pcl::PCLPointCloud2 extra;
      io::dropFields(data.extra, {"curvature"}, extra);
      pcl::PointCloud<pcl::PointNormal> plain = out;
      if (!io::writeCloud(opt->output, plain, &extra, &err, !opt->ascii))
        throw Error(err);
      std::printf(
          "%s: %zu points with oriented normals (%zu could not be estimated)%s\n",
          opt->output.c_str(),
          out.size(),
          failed,
          data.has_normals ? "; the input's normals were replaced" : "");
      writeReport(opt->common,
                  {{"command", "normals"},
                   {"input", opt->input},
                   {"output", opt->output},
                   {"points", out.size()},
                   {"not_estimated", failed},
                   {"k", opt->k},
                   {"mode", opt->mode},
                   {"seconds", secondsSince(start)}});
    };
  });
}

void
ensureNormals(io::CloudData& data, const Common& common, const std::string& input)
{
  std::size_t bad = 0;
  if (data.has_normals)
    for (const auto& p : data.cloud->points) {
      const float n2 =
          p.normal_x * p.normal_x + p.normal_y * p.normal_y + p.normal_z * p.normal_z;
      bad += (std::isfinite(n2) && n2 > 1e-12f) ? 0 : 1;
    }
  if (data.has_normals && bad == 0)
    return;
  if (data.has_normals && !common.quiet)
    std::fprintf(stderr,
                 "locus: %s: %zu points have zero or non-finite normals: they are not "
                 "estimated\n",
                 input.c_str(),
                 bad);
  if (data.has_normals)
    return;
  if (!common.quiet)
    std::fprintf(stderr,
                 "locus: %s has no normals: estimating oriented PCA normals (k = 16)\n",
                 input.c_str());
  OrientedNormalsOptions o;
  o.threads = static_cast<unsigned int>(common.threads);
  pcl::PointCloud<pcl::PointNormal> out;
  if (!estimateOrientedNormals(*data.cloud, out, o))
    throw Error(input + ": cannot estimate normals (too few valid points?)");
  *data.cloud = out;
  data.has_normals = true;
}

void
registerCurvature(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string input, output;
    bool corrected{false}, two_row{false}, ascii{false}, adaptive{false};
    int passes{2};
    double region{3.0};
    double boundary{6.0};
    double adaptive_max{6.0};
    std::size_t max_pairs{300};
    double tolerance{1e-2};
    Common common;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "curvature",
      "robust curvature (IRLS with Geman-McClure weights, Kalogerakis et al.)");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option(
         "OUT",
         opt->output,
         "output cloud (.pcd .ply .xyz): x y z normal k1 k2 d1 d2 confidence flags")
      ->required();
  cmd->add_flag("--corrected-normals",
                opt->corrected,
                "write the robustly corrected normals instead of the input ones");
  cmd->add_option(
         "--passes", opt->passes, "re-estimate on the corrected normals N-1 times")
      ->default_val(2)
      ->check(CLI::Range(1, 10));
  cmd->add_option("--region", opt->region, "operating region radius in h_i")
      ->default_val(3.0)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--boundary-radius",
                  opt->boundary,
                  "sector-emptiness radius of the boundary test, in h")
      ->default_val(6.0)
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--adaptive-region",
                opt->adaptive,
                "grow the operating region while noise dominates the residuals");
  cmd->add_option("--adaptive-max",
                  opt->adaptive_max,
                  "largest adaptive operating region, in h_i")
      ->default_val(6.0)
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-pairs",
                  opt->max_pairs,
                  "at most this many pairs per operating region (0 = all)")
      ->default_val(300);
  cmd->add_option("--tolerance",
                  opt->tolerance,
                  "IRLS tolerance (relative change of the shape operator)")
      ->default_val(1e-2)
      ->check(CLI::PositiveNumber);
  cmd->add_flag(
      "--two-row",
      opt->two_row,
      "the symmetric two-row sample equation instead of the paper's three rows");
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      requireCloudOutput(opt->output);
      io::CloudData data = readInput(opt->input);
      const auto start = std::chrono::steady_clock::now();
      ensureNormals(data, opt->common, opt->input);
      Progress progress(opt->common, "curvature");
      RobustCurvatureEstimation<pcl::PointNormal, pcl::PointNormal, PointCurvature> est(
          static_cast<unsigned int>(opt->common.threads));
      est.setInputCloud(data.cloud);
      est.setInputNormals(data.cloud);
      RobustCurvatureOptions options;
      options.region_factor = opt->region;
      options.boundary_radius = opt->boundary;
      options.equation =
          opt->two_row ? SampleEquation::TwoRowSymmetric : SampleEquation::ThreeRow;
      options.adaptive_region = opt->adaptive;
      options.adaptive_max_factor = opt->adaptive_max;
      options.max_pairs = opt->max_pairs;
      options.tolerance = opt->tolerance;
      est.setOptions(options);
      est.setPasses(opt->passes);
      est.setOutputCorrectedNormals(opt->corrected);
      est.setProgressCallback(progress.callback());
      pcl::PointCloud<PointCurvature> out;
      est.compute(out);
      if (out.size() != data.cloud->size())
        throw Error(opt->input + ": curvature estimation failed");
      progress.done();
      out.width = data.cloud->width;
      out.height = data.cloud->height;
      out.sensor_origin_ = data.cloud->sensor_origin_;
      out.sensor_orientation_ = data.cloud->sensor_orientation_;
      std::string err;
      if (!io::writeCloud(opt->output, out, &data.extra, &err, !opt->ascii))
        throw Error(err);
      const double seconds = secondsSince(start);
      const auto model = est.getModel();
      const std::size_t n = out.size();
      const std::size_t not_est = model->countFlag(FLAG_NOT_ESTIMATED);
      std::printf("%s: %zu points, %zu estimated, %zu boundary, %zu umbilic (%.2f s)\n",
                  opt->output.c_str(),
                  n,
                  n - not_est,
                  model->countFlag(FLAG_BOUNDARY),
                  model->countFlag(FLAG_UMBILIC),
                  seconds);
      writeReport(opt->common,
                  {{"command", "curvature"},
                   {"input", opt->input},
                   {"output", opt->output},
                   {"points", n},
                   {"estimated", n - not_est},
                   {"not_estimated", not_est},
                   {"boundary", model->countFlag(FLAG_BOUNDARY)},
                   {"umbilic", model->countFlag(FLAG_UMBILIC)},
                   {"spacing", model->spacing()},
                   {"passes", opt->passes},
                   {"region_factor", opt->region},
                   {"adaptive_region", opt->adaptive},
                   {"max_pairs", opt->max_pairs},
                   {"tolerance", opt->tolerance},
                   {"sample_equation", opt->two_row ? "two-row" : "three-row"},
                   {"corrected_normals", opt->corrected},
                   {"seconds", seconds},
                   {"points_per_second",
                    seconds > 0 ? static_cast<double>(n) / seconds : 0.0}});
    };
  });
}

} // namespace app
} // namespace locus
