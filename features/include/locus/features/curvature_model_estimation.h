/// \file curvature_model_estimation.h
/// \brief The one way a later stage computes the CurvatureModel it needs when
/// none is given.
/// \ingroup features
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/features/robust_curvature_options.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <string>

namespace locus {

/// \brief What estimateCurvatureModel() did.
struct CurvatureModelResult
{
  CurvatureModel::ConstPtr model; ///< null on failure or cancellation
  bool cancelled{false};          ///< the progress callback stopped it
  std::string message;            ///< why it failed (empty on success)
};

/// \brief RobustCurvatureEstimation on the xyz and normals of `cloud` (one
/// record per point, the cloud its own search surface).
/// \details The pass-count rule of every stage: a stage estimates with its own
/// `curvature_options`, passes included, and nothing else. Their defaults are
/// the estimator's (two passes), except NormalDrivenDenoising's (one pass:
/// measured better for its targets, docs/algorithm.md). `progress` (may be
/// empty) receives the fraction of the estimate done, mapped to `[begin,
/// end]`; false cancels.
/// \code
/// RobustCurvatureOptions options;           // a stage's curvature_options
/// auto result = estimateCurvatureModel(cloud, options, 0);
/// if (!result.model) PCL_ERROR("%s\n", result.message.c_str());
/// \endcode
LOCUS_EXPORTS CurvatureModelResult
estimateCurvatureModel(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
                       const RobustCurvatureOptions& options,
                       unsigned int threads,
                       const ProgressCallback& progress = {},
                       double begin = 0.0,
                       double end = 1.0);

} // namespace locus
