// locus::IRLSOutlierRemoval: outliers voted out by the robust curvature fits,
// as a pcl::FilterIndices (like pcl::StatisticalOutlierRemoval).
// Usage: example_irls_outlier_removal IN [OUT.pcd]
#include "example_io.h"

#include <locus/filters/irls_outlier_removal.h>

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

  locus::IRLSOutlierRemoval<pcl::PointNormal> filter(true); // keep removed indices
  filter.setInputCloud(cloud);
  locus_example::Cloud clean;
  filter.filter(clean);
  const locus::IRLSOutlierReport& r = filter.getReport();
  if (!r.success) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], r.message.c_str());
    return 1;
  }
  std::printf("%s: %zu of %zu points removed (%zu voted out, %zu isolated, %zu "
              "unsupported, %zu in small components), %zu kept, %.2f s\n",
              argv[1],
              filter.getRemovedIndices()->size(),
              cloud->size(),
              r.voted_out,
              r.isolated_boundary,
              r.unsupported,
              r.small_components,
              clean.size(),
              r.seconds);
  if (argc == 3 && pcl::io::savePCDFileBinary(argv[2], clean) < 0) {
    std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
    return 1;
  }
  return 0;
}
