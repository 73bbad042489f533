// locus::NormalDrivenDenoising: the points moved so that their fans agree with
// the robust normals (the paper's global energy), as a pcl::Filter.
// Usage: example_normal_driven_denoising IN [OUT.pcd]
#include "example_io.h"

#include <locus/filters/normal_driven_denoising.h>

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

  locus::NormalDrivenDenoising<pcl::PointNormal> denoise;
  denoise.setInputCloud(cloud);
  locus_example::Cloud smooth; // same points, same order, moved
  denoise.filter(smooth);
  const locus::DenoisingReport& r = denoise.getReport();
  if (!r.success) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], r.message.c_str());
    return 1;
  }
  double moved = 0.0;
  for (std::size_t i = 0; i < smooth.size(); ++i)
    moved += (smooth[i].getVector3fMap() - (*cloud)[i].getVector3fMap()).norm();
  std::printf("%s: %zu points, mean motion %.3f h, energy %.4g -> %.4g in %d L-BFGS "
              "iterations (%d outer), %.2f s\n",
              argv[1],
              smooth.size(),
              moved / static_cast<double>(smooth.size()) / r.spacing,
              r.initial_energy,
              r.final_energy,
              r.iterations,
              r.outer_iterations,
              r.seconds);
  if (argc == 3 && pcl::io::savePCDFileBinary(argv[2], smooth) < 0) {
    std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
    return 1;
  }
  return 0;
}
