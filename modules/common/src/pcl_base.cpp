/// \file pcl_base.cpp
/// \brief PCL precompiles its bases for its own point types only: the one
/// explicit instantiation of `pcl::PCLBase` for the LOCUS point type, which
/// every LOCUS filter and stage helper on it uses.
#include <locus/common/point_types.h>

#include <pcl/impl/pcl_base.hpp>

template class pcl::PCLBase<locus::PointCurvature>;
