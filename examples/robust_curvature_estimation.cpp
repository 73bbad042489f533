// locus::RobustCurvatureEstimation: the paper's IRLS estimate of the principal
// curvatures and directions, as a pcl::Feature.
// Usage: example_robust_curvature_estimation IN [OUT.pcd]
#include "example_io.h"

#include <locus/common/point_types.h>
#include <locus/features/robust_curvature_estimation.h>

#include <pcl/io/pcd_io.h>

#include <cstdio>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN [OUT.pcd]"))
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
  pcl::PointCloud<locus::PointCurvature> curvature; // k1 k2 d1 d2 confidence flags
  est.compute(curvature);
  const locus::CurvatureReport& r = est.getReport();
  if (!r.success) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], r.message.c_str());
    return 1;
  }
  std::printf("%s: %zu of %zu points estimated, %zu boundary, %zu umbilic (%zu flat), "
              "h = %g, %.2f s\n",
              argv[1],
              r.estimated,
              r.points,
              r.boundary,
              r.umbilic,
              r.flat,
              r.spacing,
              r.seconds);
  // pcl_viewer OUT.pcd colours by k1, k2, confidence or flags.
  if (argc == 3 && pcl::io::savePCDFileBinary(argv[2], curvature) < 0) {
    std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
    return 1;
  }
  return 0;
}
