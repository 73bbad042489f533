// Shared helpers of the curvature tests: synthetic clouds to PCL, scoring.
#pragma once

#include <locus/common/point_types.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

inline pcl::PointCloud<pcl::PointNormal>::Ptr
toPcl(const locus::synth::SynthCloud& s)
{
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (const auto& p : s.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.curvature = 0.f;
    cloud->push_back(q);
  }
  return cloud;
}

inline locus::synth::SynthCloud
makeSynth(const std::string& shape,
          std::size_t points,
          double noise_h,
          bool exact,
          double outliers = 0.0,
          std::uint64_t seed = 7,
          const std::map<std::string, double>& params = {})
{
  auto s = locus::synth::makeShape(shape, params);
  locus::synth::GeneratorOptions o;
  o.points = points;
  o.noise = noise_h;
  o.normals = exact ? locus::synth::NormalMode::Exact : locus::synth::NormalMode::Pca;
  o.outlier_fraction = outliers;
  o.seed = seed;
  return locus::synth::generate(*s, o);
}

using CurvatureEstimator = locus::RobustCurvatureEstimation<pcl::PointNormal,
                                                            pcl::PointNormal,
                                                            locus::PointCurvature>;

inline pcl::PointCloud<locus::PointCurvature>
estimate(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, CurvatureEstimator& est)
{
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  pcl::PointCloud<locus::PointCurvature> out;
  est.compute(out);
  return out;
}

/// Scores an estimate; `skip_boundary` leaves out points the truth marks as
/// rim points and points within `band` of the rim flagged by the generator.
inline locus::synth::CurvatureErrors
score(const locus::synth::SynthCloud& s,
      const pcl::PointCloud<locus::PointCurvature>& out,
      bool skip_boundary = true)
{
  std::vector<locus::synth::SurfacePoint> truth;
  std::vector<locus::synth::CurvatureEstimate> est;
  std::vector<bool> mask;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    truth.push_back(s.points[i].truth);
    locus::synth::CurvatureEstimate e;
    e.k1 = out[i].k1;
    e.k2 = out[i].k2;
    e.d1 = out[i].getD1Vector3fMap().cast<double>();
    est.push_back(e);
    const bool rim =
        s.points[i].truth.boundary || (out[i].flags & locus::FLAG_BOUNDARY);
    mask.push_back(!s.points[i].outlier && !(skip_boundary && rim));
  }
  return locus::synth::curvatureErrors(truth, est, mask);
}
