/// \file robust_curvature_estimation.cpp
/// \brief Explicit instantiations of RobustCurvatureEstimation for common types.
/// Users with other point types define PCL_NO_PRECOMPILE.
#include <locus/features/impl/robust_curvature_estimation.hpp>

#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

#ifndef PCL_NO_PRECOMPILE
// clang-format off
PCL_INSTANTIATE_PRODUCT(RobustCurvatureEstimation,
                        ((pcl::PointXYZ)(pcl::PointNormal))
                        ((pcl::Normal)(pcl::PointNormal))
                        ((pcl::PrincipalCurvatures)(locus::PointCurvature)))
// clang-format on
#endif
