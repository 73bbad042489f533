// locus::PrincipalDirectionField: umbilic regions, their directions, the
// smoothed principal directions and the singularities of the line field.
// Usage: example_principal_direction_field IN [OUT.pcd]
#include "example_io.h"

#include <locus/common/point_types.h>
#include <locus/features/principal_direction_field.h>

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

  // No model given: the field estimates the robust curvature itself.
  locus::PrincipalDirectionField<pcl::PointNormal> field;
  field.setInputCloud(cloud);
  locus::CurvatureModel model;
  if (!field.compute(model)) {
    std::fprintf(stderr, "error: %s: %s\n", argv[1], field.getReport().message.c_str());
    return 1;
  }
  const locus::DirectionFieldReport& r = field.getReport();
  std::printf("%s: %zu umbilic points in %zu regions, %zu singularities (index sum "
              "%g; %zu before smoothing), energy %.4g -> %.4g, %.2f s\n",
              argv[1],
              r.umbilic_points,
              r.umbilic_regions,
              r.singularities,
              r.index_sum,
              r.singularities_before,
              r.initial_energy,
              r.final_energy,
              r.seconds);
  for (const locus::Singularity& s : field.getSingularities())
    std::printf("  index %+.1f at (%g, %g, %g)\n",
                s.index,
                s.position.x(),
                s.position.y(),
                s.position.z());

  if (argc == 3) { // the field as locus::PointCurvature (pcl_viewer shows d1)
    pcl::PointCloud<locus::PointCurvature> out;
    out.resize(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      const locus::CurvatureRecord& rec = model[i];
      out[i].getVector3fMap() = (*cloud)[i].getVector3fMap();
      out[i].getNormalVector3fMap() = (*cloud)[i].getNormalVector3fMap();
      out[i].k1 = rec.k1;
      out[i].k2 = rec.k2;
      out[i].getD1Vector3fMap() = rec.d1;
      out[i].getD2Vector3fMap() = rec.d2;
      out[i].confidence = rec.confidence;
      out[i].flags = rec.flags;
    }
    if (pcl::io::savePCDFileBinary(argv[2], out) < 0) {
      std::fprintf(stderr, "error: %s: cannot write\n", argv[2]);
      return 1;
    }
  }
  return 0;
}
