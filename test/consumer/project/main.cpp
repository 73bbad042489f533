// Uses the installed LOCUS from a downstream project, as an ordinary PCL
// pipeline: pcl::io::loadPCDFile -> PCA normals -> locus::NormalOrientation ->
// locus::RobustCurvatureEstimation -> locus::IRLSOutlierRemoval ->
// locus::NormalDrivenDenoising -> locus::PrincipalDirectionField ->
// locus::SurfaceCells -> locus::CurvatureLineTracer -> locus::CurvatureQuadMesher
// -> pcl::io::savePLYFile; then locus::Pipeline on the same raw cloud.
// Usage: consumer IN.pcd OUTDIR (OUTDIR exists). Prints one summary line.
#include <locus/common/point_types.h>
#include <locus/features/normal_orientation.h>
#include <locus/features/principal_direction_field.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/filters/irls_outlier_removal.h>
#include <locus/filters/normal_driven_denoising.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>
#include <locus/surface/surface_cells.h>
#include <locus/version.h>

#include <pcl/common/io.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstdio>
#include <memory>
#include <string>

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Estimator = locus::RobustCurvatureEstimation<pcl::PointNormal,
                                                   pcl::PointNormal,
                                                   locus::PointCurvature>;

int
fail(const std::string& what)
{
  std::fprintf(stderr, "consumer: %s\n", what.c_str());
  return 1;
}

/// The robust curvature of `cloud` (its own normals); null on failure.
locus::CurvatureModel::ConstPtr
estimate(const Cloud::ConstPtr& cloud, pcl::PointCloud<locus::PointCurvature>& out)
{
  Estimator est;
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.compute(out);
  return est.getReport().success ? est.getModel() : nullptr;
}

} // namespace

int
main(int argc, char** argv)
{
  if (argc != 3) {
    std::fprintf(stderr, "usage: consumer IN.pcd OUTDIR\n");
    return 2;
  }
  const std::string outdir = argv[2];

  // Points only: the normals are estimated and oriented here.
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  if (pcl::io::loadPCDFile(argv[1], *xyz) < 0 || xyz->empty())
    return fail(std::string(argv[1]) + ": cannot read a cloud");

  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> pca;
  pca.setInputCloud(xyz);
  pca.setKSearch(16);
  pcl::PointCloud<pcl::Normal> normals;
  pca.compute(normals);
  Cloud::Ptr cloud(new Cloud);
  pcl::concatenateFields(*xyz, normals, *cloud);
  locus::NormalOrientation<pcl::PointNormal> orientation;
  if (!orientation.orient(*cloud))
    return fail("normal orientation failed");

  pcl::PointCloud<locus::PointCurvature> curvature;
  const auto model = estimate(cloud, curvature);
  if (!model)
    return fail("curvature estimation failed");

  locus::IRLSOutlierRemoval<pcl::PointNormal> outliers(true);
  outliers.setInputCloud(cloud);
  outliers.setCurvatureModel(model);
  Cloud::Ptr clean(new Cloud);
  outliers.filter(*clean);
  if (!outliers.getReport().success || clean->empty())
    return fail("outlier removal failed: " + outliers.getReport().message);

  locus::NormalDrivenDenoising<pcl::PointNormal> denoise;
  denoise.setInputCloud(clean);
  denoise.setCurvatureModel(outliers.getCurvatureModel());
  Cloud::Ptr smooth(new Cloud);
  denoise.filter(*smooth);
  if (!denoise.getReport().success)
    return fail("denoising failed: " + denoise.getReport().message);

  pcl::PointCloud<locus::PointCurvature> smooth_curvature;
  const auto smooth_model = estimate(smooth, smooth_curvature);
  if (!smooth_model)
    return fail("curvature estimation of the denoised cloud failed");
  if (pcl::io::savePCDFileBinary(outdir + "/curvature.pcd", smooth_curvature) < 0)
    return fail("cannot write " + outdir + "/curvature.pcd");

  locus::PrincipalDirectionField<pcl::PointNormal> field;
  field.setInputCloud(smooth);
  field.setCurvatureModel(smooth_model);
  locus::CurvatureModel directions;
  if (!field.compute(directions))
    return fail("direction field failed: " + field.getReport().message);

  locus::SurfaceCells cells;
  if (!cells.compute(*smooth, *field.getModel()))
    return fail("surface cells failed: " + cells.getReport().message);

  // The lines at the mesher's constant spacing: what a regular mesh needs.
  locus::CurvatureLineTracer<pcl::PointNormal> tracer;
  tracer.setOptions(locus::CurvatureQuadMesherOptions().line_options);
  tracer.setInputCloud(smooth);
  tracer.setCurvatureModel(field.getModel());
  auto lines = std::make_shared<locus::CurvatureLines>();
  if (!tracer.traceNetwork(*lines) || lines->lines.empty())
    return fail("line tracing failed: " + tracer.getReport().message);

  locus::CurvatureQuadMesher<pcl::PointNormal> mesher;
  mesher.setInputCloud(smooth);
  mesher.setLines(lines);
  pcl::PolygonMesh mesh;
  mesher.reconstruct(mesh);
  if (!mesher.getReport().success || mesh.polygons.empty())
    return fail("meshing failed: " + mesher.getReport().message);
  if (pcl::io::savePLYFile(outdir + "/mesh.ply", mesh) < 0)
    return fail("cannot write " + outdir + "/mesh.ply");

  // The same chain in one call, on the raw points (zero normals: estimated).
  Cloud::Ptr raw(new Cloud);
  pcl::copyPointCloud(*xyz, *raw);
  locus::Pipeline pipeline;
  locus::PipelineResult result;
  if (!pipeline.run(raw, result))
    return fail("pipeline failed: " + pipeline.getReport().message);
  locus::CurvatureQuadMesher<pcl::PointNormal> pipeline_mesher;
  pipeline_mesher.setInputCloud(result.cloud);
  pipeline_mesher.setCurvatureModel(result.model);
  pcl::PolygonMesh pipeline_mesh;
  pipeline_mesher.reconstruct(pipeline_mesh);
  if (!pipeline_mesher.getReport().success || pipeline_mesh.polygons.empty())
    return fail("meshing the pipeline's result failed: " +
                pipeline_mesher.getReport().message);

  std::printf("locus %s: %zu points, %zu removed, %zu cells, %zu singularities, %zu "
              "lines, %zu faces (%.0f%% quads); pipeline: %zu points, %zu faces\n",
              LOCUS_VERSION_STRING,
              cloud->size(),
              outliers.getRemovedIndices()->size(),
              cells.getReport().cells,
              field.getSingularities().size(),
              lines->lines.size(),
              mesh.polygons.size(),
              100.0 * mesher.getReport().quad_ratio,
              result.cloud->size(),
              pipeline_mesh.polygons.size());
  return 0;
}
