/// \file locus_test_support.cpp
/// \brief The non-template helpers of locus_test_support.h.
#include "locus_test_support.h"

#include <cstring>
#include <numeric>
#include <random>
#include <utility>

namespace locus_test {

Cloud::Ptr
toPcl(const locus::synth::SynthCloud& s)
{
  auto cloud = std::make_shared<Cloud>();
  for (const auto& p : s.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.curvature = 0.f;
    cloud->push_back(q);
  }
  return cloud;
}

locus::synth::SynthCloud
makeSynth(const std::string& shape,
          std::size_t points,
          double noise_h,
          bool exact,
          double outliers,
          std::uint64_t seed,
          const std::map<std::string, double>& params,
          double blobs)
{
  auto s = locus::synth::makeShape(shape, params);
  locus::synth::GeneratorOptions o;
  o.points = points;
  o.noise = noise_h;
  o.normals = exact ? locus::synth::NormalMode::Exact : locus::synth::NormalMode::Pca;
  o.outlier_fraction = outliers;
  o.blob_fraction = blobs;
  o.seed = seed;
  return locus::synth::generate(*s, o);
}

std::vector<Eigen::Vector3d>
positionsOf(const Cloud& cloud)
{
  std::vector<Eigen::Vector3d> out;
  out.reserve(cloud.size());
  for (const auto& p : cloud.points)
    out.push_back(p.getVector3fMap().cast<double>());
  return out;
}

std::vector<std::size_t>
permutation(std::size_t n, std::uint32_t seed)
{
  std::vector<std::size_t> p(n);
  std::iota(p.begin(), p.end(), std::size_t{0});
  std::mt19937 mt(seed);
  for (std::size_t i = n; i > 1; --i)
    std::swap(p[i - 1], p[mt() % i]);
  return p;
}

pcl::PointCloud<locus::PointCurvature>
estimate(const Cloud::Ptr& cloud, CurvatureEstimator& est)
{
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  pcl::PointCloud<locus::PointCurvature> out;
  est.compute(out);
  return out;
}

locus::CurvatureModel::ConstPtr
modelOf(const Cloud::Ptr& cloud, unsigned int threads, int passes)
{
  CurvatureEstimator est(threads);
  if (passes > 0)
    est.setPasses(passes);
  estimate(cloud, est);
  return est.getModel();
}

namespace {

/// The errors of the estimates `at(i)` on the points neither outliers nor
/// `skip(i)`.
template <typename EstimateAt, typename Skip>
locus::synth::CurvatureErrors
errorsOf(const locus::synth::SynthCloud& s, EstimateAt at, Skip skip)
{
  std::vector<locus::synth::SurfacePoint> truth;
  std::vector<locus::synth::CurvatureEstimate> est;
  std::vector<bool> mask;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    truth.push_back(s.points[i].truth);
    est.push_back(at(i));
    mask.push_back(!s.points[i].outlier && !skip(i));
  }
  return locus::synth::curvatureErrors(truth, est, mask);
}

} // namespace

locus::synth::CurvatureErrors
score(const locus::synth::SynthCloud& s,
      const pcl::PointCloud<locus::PointCurvature>& out,
      bool skip_boundary)
{
  return errorsOf(
      s,
      [&](std::size_t i) {
        locus::synth::CurvatureEstimate e;
        e.k1 = out[i].k1;
        e.k2 = out[i].k2;
        e.d1 = out[i].getD1Vector3fMap().cast<double>();
        return e;
      },
      [&](std::size_t i) {
        const bool rim =
            s.points[i].truth.boundary || (out[i].flags & locus::FLAG_BOUNDARY);
        return skip_boundary && rim;
      });
}

locus::synth::CurvatureErrors
score(const locus::synth::SynthCloud& s, const locus::CurvatureModel& model)
{
  return errorsOf(
      s,
      [&](std::size_t i) {
        locus::synth::CurvatureEstimate e;
        e.k1 = model[i].k1;
        e.k2 = model[i].k2;
        e.d1 = model[i].d1.cast<double>();
        return e;
      },
      [&](std::size_t i) { return (model[i].flags & locus::FLAG_BOUNDARY) != 0; });
}

double
rmsMotion(const Cloud& a, const Cloud& b)
{
  double sum = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    sum += (a[i].getVector3fMap() - b[i].getVector3fMap()).squaredNorm();
  return std::sqrt(sum / static_cast<double>(std::max<std::size_t>(a.size(), 1)));
}

double
rmsToSurface(const locus::synth::SynthCloud& s,
             const std::vector<Eigen::Vector3d>& positions,
             int near_edge)
{
  auto shape = locus::synth::makeShape(s.shape, s.parameters);
  std::vector<Eigen::Vector3d> chosen;
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (near_edge < 0 || s.points[i].truth.near_edge == (near_edge == 1))
      chosen.push_back(positions[i]);
  return locus::synth::rmsDistance(*shape, chosen);
}

locus::synth::OutlierScores
outlierScore(const locus::synth::SynthCloud& s, const pcl::Indices& kept)
{
  const auto shape = locus::synth::makeShape(s.shape, s.parameters);
  const std::size_t n = s.points.size();
  std::vector<bool> removed(n, true), is_outlier(n, false);
  std::vector<double> distance(n, 0.0);
  for (const auto k : kept)
    removed[static_cast<std::size_t>(k)] = false;
  for (std::size_t i = 0; i < n; ++i) {
    is_outlier[i] = s.points[i].outlier;
    if (is_outlier[i])
      distance[i] = shape->distance(s.points[i].position);
  }
  return locus::synth::outlierScores(
      removed, is_outlier, distance, 3.0 * s.noise_sigma + 2.0 * s.spacing);
}

bool
sameBits(float a, float b)
{
  return std::memcmp(&a, &b, sizeof(float)) == 0;
}

bool
samePoint(const pcl::PointNormal& a, const pcl::PointNormal& b)
{
  return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z) &&
         sameBits(a.normal_x, b.normal_x) && sameBits(a.normal_y, b.normal_y) &&
         sameBits(a.normal_z, b.normal_z) && sameBits(a.curvature, b.curvature);
}

bool
samePoint(const locus::PointCurvature& a, const locus::PointCurvature& b)
{
  return sameBits(a.x, b.x) && sameBits(a.normal_z, b.normal_z) &&
         sameBits(a.k1, b.k1) && sameBits(a.k2, b.k2) && sameBits(a.d1_x, b.d1_x) &&
         sameBits(a.d1_y, b.d1_y) && sameBits(a.d1_z, b.d1_z) &&
         sameBits(a.d2_x, b.d2_x) && sameBits(a.confidence, b.confidence) &&
         a.flags == b.flags;
}

} // namespace locus_test
