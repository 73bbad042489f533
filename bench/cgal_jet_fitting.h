/// \file cgal_jet_fitting.h
/// \brief CGAL Monge_via_jet_fitting as a curvature peer (benchmark only; CGAL
/// is GPL and is compiled into curvature_accuracy_cgal alone).
#pragma once

#include "bench_common.h"

namespace locus_bench {

/// \brief CGAL Monge_via_jet_fitting at every point: the point and its k - 1
/// nearest neighbours (pcl::KdTreeFLANN, the point first: CGAL's fitting
/// origin is the first input point), jet of degree `degree` (2 or 3), Monge
/// form of degree 2.
/// \details CGAL's Monge form has k1 >= k2 for the surface written as a height
/// over its tangent plane along its own normal: with an outward normal a
/// sphere gets -1/r. The Monge normal is therefore made to agree with the
/// *inward* cloud normal (Monge_form::comply_wrt_given_normal(-n), which
/// negates and swaps the coefficients and directions so that k1 >= k2 still
/// holds); then CGAL's k1, k2 and maximal principal direction are LOCUS's k1,
/// k2 and d1 (dN = S dp, outward normal, sphere +1/r). OpenMP over points.
MethodOutput runCgalJetFitting(const BenchCloud& c, int degree, int k, int threads);

} // namespace locus_bench
