/// \file generator.cpp
/// \brief Synthetic clouds with ground truth: noise, outliers, holes,
/// non-uniform density, exact or PCA normals.
/// \details The steps of generate(), all driven by one Random(seed) in this
/// order, so that a cloud is a function of (shape, options) alone:
///  1. clean samples: shape.sample(), kept with probability
///     (1 + v t) / (1 + v), t = (x - xmin) / (xmax - xmin) over the shape's
///     bounding box (v = density_variation; the density along x then grows
///     linearly by the factor 1 + v);
///  2. holes: `holes` centres are drawn among the clean samples (uniform
///     index); samples whose clean position lies within
///     hole_radius * diagonal (Euclidean) of a centre are dropped, and more
///     samples are drawn (same density rule, rejected in holes) until
///     `points` remain;
///  3. spacing h = mean nearest-neighbour distance of the clean samples;
///  4. sigma = noise * (h | diagonal | 1); each coordinate gets N(0, sigma^2);
///  5. uniform outliers: round(outlier_fraction * points), uniform in the
///     shape's bounding box grown by 5% of the diagonal on every side (so the
///     box of a flat shape has a thickness, and outliers surround the
///     surface); each draws a random unit vector (see 7);
///  6. blob outliers: round(blob_fraction * points) points in blobs of
///     blob_size (the last one may be smaller); a blob's centre is a random
///     clean sample moved along its normal, on a random side, by
///     uniform[blob_offset_min, blob_offset_max] * diagonal; its points are
///     N(centre, (blob_radius h)^2) per coordinate; each draws a random unit
///     vector;
///  7. normals: Exact gives the truth normal to surface points and the random
///     unit vector to outliers. Pca runs pcl::NormalEstimationOMP with k =
///     pca_k over all points (noisy surface points and outliers, as a real
///     pipeline sees them); a surface point's normal is flipped to agree
///     with its truth normal, an outlier's to agree with its random unit
///     vector (outliers have no true orientation); a failed estimate (NaN)
///     falls back to the Exact choice;
///  8. Fisher-Yates shuffle of all points with the same Random; `index` =
///     final position.
/// Outliers have NaN truth (position, normal, curvatures, directions) and
/// `outlier` = true.
/// \ingroup synth
#include <locus/synth/generator.h>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace locus {
namespace synth {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void
checkOptions(const GeneratorOptions& o)
{
  auto fail = [](const std::string& text) {
    throw std::invalid_argument("[locus::synth::generate] " + text);
  };
  if (!(o.noise >= 0.0) || !std::isfinite(o.noise))
    fail("noise must be finite and >= 0");
  if (o.normals == NormalMode::Pca && o.pca_k < 3)
    fail("pca_k must be >= 3");
  if (!(o.outlier_fraction >= 0.0) || !std::isfinite(o.outlier_fraction))
    fail("outlier_fraction must be finite and >= 0");
  if (!(o.blob_fraction >= 0.0) || !std::isfinite(o.blob_fraction))
    fail("blob_fraction must be finite and >= 0");
  if (o.blob_size < 1)
    fail("blob_size must be >= 1");
  if (!(o.blob_offset_min >= 0.0) || !(o.blob_offset_max >= o.blob_offset_min) ||
      !std::isfinite(o.blob_offset_max))
    fail("need 0 <= blob_offset_min <= blob_offset_max (finite)");
  if (!(o.blob_radius >= 0.0) || !std::isfinite(o.blob_radius))
    fail("blob_radius must be finite and >= 0");
  if (!(o.density_variation >= 0.0) || !std::isfinite(o.density_variation))
    fail("density_variation must be finite and >= 0");
  if (o.holes < 0)
    fail("holes must be >= 0");
  if (!(o.hole_radius >= 0.0) || !std::isfinite(o.hole_radius))
    fail("hole_radius must be finite and >= 0");
}

SurfacePoint
nanTruth()
{
  SurfacePoint sp;
  sp.position.setConstant(kNaN);
  sp.normal.setConstant(kNaN);
  sp.k1 = kNaN;
  sp.k2 = kNaN;
  sp.d1.setConstant(kNaN);
  sp.d2.setConstant(kNaN);
  return sp;
}

Eigen::Vector3d
gaussianVector(Random& rng)
{
  const double x = rng.gaussian();
  const double y = rng.gaussian();
  const double z = rng.gaussian();
  return {x, y, z};
}

} // namespace

double
meanNearestNeighbourDistance(const std::vector<Eigen::Vector3d>& positions)
{
  if (positions.size() < 2)
    return 0.0;
  // Centred before the conversion to float, for clouds far from the origin.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : positions)
    centre += p;
  centre /= static_cast<double>(positions.size());
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(positions.size());
  for (const Eigen::Vector3d& p : positions) {
    const Eigen::Vector3d q = p - centre;
    cloud->push_back(pcl::PointXYZ(static_cast<float>(q.x()),
                                   static_cast<float>(q.y()),
                                   static_cast<float>(q.z())));
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(cloud);
  const int n = static_cast<int>(cloud->size());
  std::vector<double> nearest(cloud->size(), 0.0);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    std::vector<int> indices(2);
    std::vector<float> distances(2);
    if (tree.nearestKSearch((*cloud)[i], 2, indices, distances) == 2) {
      // The query itself is one of the two (distance 0); take the other.
      const int other = indices[0] == i ? 1 : 0;
      nearest[i] = (positions[i] - positions[indices[other]]).norm();
    }
  }
  double sum = 0.0;
  for (const double d : nearest)
    sum += d;
  return sum / static_cast<double>(n);
}

namespace {

/// Step 7 of generate(): PCA normals over every point (noisy surface points
/// and outliers, as a real pipeline sees them), oriented to agree with the
/// truth (the first `surface_count` points) or with the outlier's own random
/// normal.
void
pcaNormals(std::vector<SynthPoint>& points,
           std::size_t surface_count,
           const Eigen::AlignedBox3d& box,
           const GeneratorOptions& options)
{
  const Eigen::Vector3d centre = box.center();
  pcl::PointCloud<pcl::PointXYZ>::Ptr input(new pcl::PointCloud<pcl::PointXYZ>);
  input->reserve(points.size());
  for (const SynthPoint& p : points) {
    const Eigen::Vector3d q = p.position - centre;
    input->push_back(pcl::PointXYZ(static_cast<float>(q.x()),
                                   static_cast<float>(q.y()),
                                   static_cast<float>(q.z())));
  }
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimation;
  estimation.setInputCloud(input);
  estimation.setSearchMethod(
      pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  estimation.setKSearch(options.pca_k);
  pcl::PointCloud<pcl::Normal> normals;
  estimation.compute(normals);
  for (std::size_t i = 0; i < points.size(); ++i) {
    SynthPoint& p = points[i];
    const Eigen::Vector3d reference = i < surface_count ? p.truth.normal : p.normal;
    Eigen::Vector3d n = normals[i].getNormalVector3fMap().cast<double>();
    if (!n.allFinite() || !(n.norm() > 0.0)) {
      p.normal = reference;
      continue;
    }
    n.normalize();
    p.normal = n.dot(reference) < 0.0 ? Eigen::Vector3d(-n) : n;
  }
}

} // namespace

SynthCloud
generate(const Shape& shape, const GeneratorOptions& options)
{
  checkOptions(options);
  SynthCloud cloud;
  cloud.shape = shape.name();
  cloud.source = shape.source();
  cloud.parameters = shape.parameters();
  cloud.options = options;
  const Eigen::AlignedBox3d box = shape.boundingBox();
  cloud.diagonal = box.diagonal().norm();
  if (options.points == 0)
    return cloud;

  Random rng(options.seed);
  const double v = options.density_variation;
  const double xmin = box.min().x();
  const double xrange = box.max().x() - xmin;
  auto draw = [&]() {
    for (;;) {
      SurfacePoint sp = shape.sample(rng);
      if (v > 0.0) {
        const double t = xrange > 0.0
                             ? std::clamp((sp.position.x() - xmin) / xrange, 0.0, 1.0)
                             : 0.0;
        if (rng.uniform() * (1.0 + v) >= 1.0 + v * t)
          continue;
      }
      return sp;
    }
  };

  // 1. Clean samples.
  std::vector<SurfacePoint> clean;
  clean.reserve(options.points);
  for (std::size_t i = 0; i < options.points; ++i)
    clean.push_back(draw());

  // 2. Holes.
  if (options.holes > 0) {
    const double radius = options.hole_radius * cloud.diagonal;
    for (int h = 0; h < options.holes; ++h)
      cloud.hole_centres.push_back(clean[rng.index(clean.size())].position);
    auto in_hole = [&](const SurfacePoint& sp) {
      for (const Eigen::Vector3d& c : cloud.hole_centres)
        if ((sp.position - c).norm() < radius)
          return true;
      return false;
    };
    clean.erase(std::remove_if(clean.begin(), clean.end(), in_hole), clean.end());
    const std::size_t max_attempts = 1000 * options.points + 1000000;
    std::size_t attempts = 0;
    while (clean.size() < options.points) {
      if (++attempts > max_attempts)
        throw std::runtime_error(
            "[locus::synth::generate] the holes cover (nearly) the whole surface");
      SurfacePoint sp = draw();
      if (!in_hole(sp))
        clean.push_back(sp);
    }
  }

  // 3. Spacing.
  {
    std::vector<Eigen::Vector3d> positions;
    positions.reserve(clean.size());
    for (const SurfacePoint& sp : clean)
      positions.push_back(sp.position);
    cloud.spacing = meanNearestNeighbourDistance(positions);
  }

  // 4. Noise.
  switch (options.noise_unit) {
  case LengthUnit::Spacing:
    cloud.noise_sigma = options.noise * cloud.spacing;
    break;
  case LengthUnit::Diagonal:
    cloud.noise_sigma = options.noise * cloud.diagonal;
    break;
  case LengthUnit::Absolute:
    cloud.noise_sigma = options.noise;
    break;
  }
  std::vector<SynthPoint>& points = cloud.points;
  points.reserve(clean.size());
  Random noise_rng(options.noise_seed);
  Random& noise = options.noise_seed ? noise_rng : rng;
  for (const SurfacePoint& sp : clean) {
    SynthPoint p;
    p.truth = sp;
    p.position = sp.position;
    if (cloud.noise_sigma > 0.0)
      p.position += cloud.noise_sigma * gaussianVector(noise);
    p.normal = sp.normal;
    points.push_back(p);
  }
  const std::size_t surface_count = points.size();

  // 5. Uniform outliers.
  const auto uniform_count = static_cast<std::size_t>(
      std::llround(options.outlier_fraction * static_cast<double>(options.points)));
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(0.05 * cloud.diagonal);
  const Eigen::Vector3d lo = box.min() - margin;
  const Eigen::Vector3d hi = box.max() + margin;
  for (std::size_t i = 0; i < uniform_count; ++i) {
    SynthPoint p;
    p.truth = nanTruth();
    p.outlier = true;
    const double x = rng.uniform(lo.x(), hi.x());
    const double y = rng.uniform(lo.y(), hi.y());
    const double z = rng.uniform(lo.z(), hi.z());
    p.position = Eigen::Vector3d(x, y, z);
    p.normal = rng.unitVector();
    points.push_back(p);
  }

  // 6. Blob outliers.
  const auto blob_count = static_cast<std::size_t>(
      std::llround(options.blob_fraction * static_cast<double>(options.points)));
  const double blob_sigma = options.blob_radius * cloud.spacing;
  for (std::size_t made = 0; made < blob_count;) {
    const SurfacePoint& anchor = clean[rng.index(clean.size())];
    const double offset =
        rng.uniform(options.blob_offset_min, options.blob_offset_max) * cloud.diagonal;
    const double side = rng.uniform() < 0.5 ? -1.0 : 1.0;
    const Eigen::Vector3d centre = anchor.position + side * offset * anchor.normal;
    const std::size_t size = std::min<std::size_t>(
        static_cast<std::size_t>(options.blob_size), blob_count - made);
    for (std::size_t i = 0; i < size; ++i, ++made) {
      SynthPoint p;
      p.truth = nanTruth();
      p.outlier = true;
      p.position = centre + blob_sigma * gaussianVector(rng);
      p.normal = rng.unitVector();
      points.push_back(p);
    }
  }

  // 7. PCA normals over everything.
  if (options.normals == NormalMode::Pca)
    pcaNormals(points, surface_count, box, options);

  // 8. Shuffle.
  for (std::size_t i = points.size(); i > 1; --i) {
    const std::size_t j = rng.index(i);
    std::swap(points[i - 1], points[j]);
  }
  for (std::size_t i = 0; i < points.size(); ++i)
    points[i].index = static_cast<std::uint32_t>(i);
  return cloud;
}

} // namespace synth
} // namespace locus
