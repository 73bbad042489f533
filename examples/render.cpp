// locus::render: a PNG of the cloud coloured by its robust mean curvature,
// lit by its normals, drawn off screen (a private Xvfb when there is no
// display).
// Usage: example_render IN [OUT.png]
#include "example_io.h"

#include <locus/common/point_types.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/render/render.h>

#include <pcl/common/io.h>

#include <cstdio>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN [OUT.png]"))
    return 2;
  locus_example::Cloud::Ptr cloud;
  if (!locus_example::readCloud(argv[1], cloud))
    return 1;

  locus::RobustCurvatureEstimation<pcl::PointNormal,
                                   pcl::PointNormal,
                                   locus::PointCurvature>
      est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  pcl::PointCloud<locus::PointCurvature> curvature;
  est.compute(curvature);
  if (!est.getReport().success) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], est.getReport().message.c_str());
    return 1;
  }

  locus::render::Scene scene;
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::copyPointCloud(*cloud, *xyz);
  pcl::copyPointCloud(curvature, *normals); // the corrected normals
  scene.cloud = xyz;
  scene.normals = normals;
  for (const locus::PointCurvature& p : curvature) // NaN where not estimated
    scene.values.push_back(0.5 * (static_cast<double>(p.k1) + p.k2));
  locus::render::RenderOptions options; // 1200x900, iso view, z up
  options.color = locus::render::ColorField::Mean;
  const char* out = argc == 3 ? argv[2] : "mean_curvature.png";
  locus::render::RenderReport r;
  if (!locus::render::renderPng(scene, options, out, r)) {
    std::fprintf(stderr, "error: %s: %s\n", out, r.message.c_str());
    return 1;
  }
  std::printf("%s: %zu points, mean curvature in [%.4g, %.4g], point size %.1f px%s\n",
              out,
              r.points,
              r.range_low,
              r.range_high,
              r.point_size,
              r.started_xvfb ? " (Xvfb started)" : "");
  return 0;
}
