// locus::NormalOrientation: PCA normals (pcl::NormalEstimationOMP, random
// signs) made consistent by a minimum spanning tree (Hoppe et al. 1992).
// Usage: example_normal_orientation IN [OUT.pcd]
#include "example_io.h"

#include <locus/features/normal_orientation.h>

#include <pcl/common/io.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/io/pcd_io.h>

#include <cstdio>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN [OUT.pcd]"))
    return 2;
  locus_example::Cloud::Ptr input;
  if (!locus_example::readPoints(argv[1], input))
    return 1;

  // Unoriented PCA normals from the positions alone (any normals read are
  // ignored).
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::copyPointCloud(*input, *xyz);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> pca;
  pca.setInputCloud(xyz);
  pca.setKSearch(16);
  pcl::PointCloud<pcl::Normal> normals;
  pca.compute(normals);
  locus_example::Cloud cloud;
  pcl::concatenateFields(*xyz, normals, cloud);

  locus::NormalOrientation<pcl::PointNormal> orientation;
  if (!orientation.orient(cloud)) {
    std::fprintf(stderr, "error: %s: orientation failed\n", argv[1]);
    return 1;
  }
  std::printf("%s: %zu points, %zu normals flipped, %zu components, %zu skipped\n",
              argv[1],
              cloud.size(),
              orientation.getFlippedCount(),
              orientation.getComponentCount(),
              orientation.getSkippedCount());
  if (argc == 3 && pcl::io::savePCDFileBinary(argv[2], cloud) < 0) {
    std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
    return 1;
  }
  return 0;
}
