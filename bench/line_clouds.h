/// \file line_clouds.h
/// \brief The noisy test clouds of the line and mesh benchmarks (line_tracer,
/// line_mesh_route, line_network, quad_mesh): a synth shape at a noise given
/// in h or in percent of the diagonal, as PCL points with normals.
#pragma once

#include <locus/synth/generator.h>
#include <locus/synth/shapes.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace locus_bench {

/// One benchmark cloud and what the scores need of it.
struct LineCloud
{
  locus::synth::Shape::Ptr shape;
  locus::synth::SynthCloud synth;               ///< the noisy sample
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud; ///< its points and normals
  std::vector<Eigen::Vector3d> clean;           ///< the clean sample's positions
  double h{0.0};                                ///< spacing of the clean sample
  double diag{0.0};                             ///< the shape's bounding-box diagonal
  double noise_h{0.0};                          ///< the noise in h
  std::string label;                            ///< "0.25 h", or "0.5% diag (1.44 h)"
};

/// `shape` (default parameters) with `points` samples (seed 7) at `noise`: in
/// h, or when negative `-noise` percent of the diagonal; `holes` circular
/// holes.
LineCloud makeLineCloud(const std::string& shape,
                        std::size_t points,
                        double noise,
                        locus::synth::NormalMode normals,
                        int holes = 0);

/// The samples as PCL points with normals.
pcl::PointCloud<pcl::PointNormal>::Ptr
toPointNormals(const locus::synth::SynthCloud& synth);

} // namespace locus_bench
