// locus::Pipeline: the default chain on a raw scan (normals if missing, outlier
// removal, denoising, robust curvature, direction field) in one call.
// Usage: example_pipeline IN [OUT.pcd]
#include "example_io.h"

#include <locus/surface/pipeline.h>

#include <pcl/io/pcd_io.h>

#include <cstdio>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN [OUT.pcd]"))
    return 2;
  // Normals are not needed: the pipeline estimates them when the file has none.
  locus_example::Cloud::Ptr cloud;
  if (!locus_example::readPoints(argv[1], cloud))
    return 1;

  locus::Pipeline pipeline;
  locus::PipelineResult result; // cloud, survivors (input indices), model
  if (!pipeline.run(cloud, result)) {
    std::fprintf(
        stderr, "error: %s: %s\n", argv[1], pipeline.getReport().message.c_str());
    return 1;
  }
  const locus::PipelineReport& r = pipeline.getReport();
  std::printf("%s: %zu -> %zu points (%zu outliers removed%s), %zu umbilic regions, "
              "%zu singularities; seconds: normals %.2f, outliers %.2f, denoising "
              "%.2f, field %.2f\n",
              argv[1],
              r.input_points,
              r.output_points,
              r.outliers_removed,
              r.normals_estimated ? ", normals estimated" : "",
              r.field.umbilic_regions,
              r.field.singularities,
              r.normals_seconds,
              r.outliers_seconds,
              r.denoising_seconds,
              r.field_seconds);
  if (argc == 3 && pcl::io::savePCDFileBinary(argv[2], *result.cloud) < 0) {
    std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
    return 1;
  }
  return 0;
}
