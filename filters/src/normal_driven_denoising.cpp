/// \file normal_driven_denoising.cpp
/// \brief Explicit instantiations of NormalDrivenDenoising for common point
/// types. Users with other point types define PCL_NO_PRECOMPILE. The energy is
/// in normal_denoising_energy.cpp, its crease-aware targets in
/// crease_targets.cpp.
#include <locus/filters/impl/normal_driven_denoising.hpp>

#ifndef PCL_NO_PRECOMPILE
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

// clang-format off
PCL_INSTANTIATE(NormalDrivenDenoising,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif
