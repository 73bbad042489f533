/// \file curvature_model_estimation.cpp
/// \brief estimateCurvatureModel: the model a stage computes when none is given.
#include <locus/features/curvature_model_estimation.h>
#include <locus/features/robust_curvature_estimation.h>

namespace locus {

CurvatureModelResult
estimateCurvatureModel(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
                       const RobustCurvatureOptions& options,
                       unsigned int threads,
                       const ProgressCallback& progress,
                       double begin,
                       double end)
{
  CurvatureModelResult result;
  RobustCurvatureEstimation<pcl::PointNormal,
                            pcl::PointNormal,
                            pcl::PrincipalCurvatures>
      est(threads);
  est.setOptions(options);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  if (progress)
    est.setProgressCallback([&progress, begin, end](double f) {
      return progress(begin + (end - begin) * f);
    });
  pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
  est.compute(curvatures);
  const CurvatureReport& report = est.getReport();
  result.cancelled = report.cancelled;
  if (!report.success || !est.getModel() || est.getModel()->size() != cloud->size()) {
    result.message =
        "curvature estimation failed: " +
        (report.message.empty() ? std::string("no model") : report.message);
    return result;
  }
  result.model = est.getModel();
  return result;
}

} // namespace locus
