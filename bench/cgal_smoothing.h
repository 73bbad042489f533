/// \file cgal_smoothing.h
/// \brief CGAL's point-set smoothing as denoising peers (benchmark only; CGAL
/// is GPL and is compiled into denoise_accuracy_cgal alone). No CGAL type
/// appears here: positions and normals cross as Eigen vectors.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace locus_bench {

/// \brief CGAL::jet_smooth_point_set: every point projected onto the jet
/// (degree `degree_fitting`, Monge degree 2) fitted to its k nearest
/// neighbours; the order of the points is kept. False (points unchanged) when
/// CGAL throws or the input is too small.
bool cgalJetSmooth(std::vector<Eigen::Vector3d>& points, int k, int degree_fitting = 2);

/// \brief `iterations` calls of CGAL::bilateral_smooth_point_set (Huang et
/// al. 2013, EAR section 4) on k nearest neighbours with the given sharpness
/// angle (degrees, CGAL's default 30); positions and normals are both
/// updated, the order of the points is kept. Normals are normalised first
/// (CGAL's precondition). False when CGAL returns NaN or throws (the points
/// may then be partly updated).
bool cgalBilateralSmooth(std::vector<Eigen::Vector3d>& points,
                         std::vector<Eigen::Vector3d>& normals,
                         int k,
                         double sharpness_angle_deg,
                         int iterations);

/// \brief The CGAL version and how its calls run, e.g. "CGAL 5.5.1,
/// CGAL::Parallel_tag (TBB, 2 threads)" (when the executable is linked with
/// TBB) or "CGAL 5.5.1, CGAL::Sequential_tag (one thread)".
std::string cgalDescription();

} // namespace locus_bench
