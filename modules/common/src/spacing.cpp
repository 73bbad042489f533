#include <locus/common/point_types.h>
#include <locus/common/robust_statistics.h>
#include <locus/common/spacing.h>

#include <locus/common/fast_kd_tree.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace locus {

namespace {
template <typename PointT>
bool
isFinitePoint(const PointT& p)
{
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
}
} // namespace

template <typename PointT>
std::size_t
countFinite(const pcl::PointCloud<PointT>& cloud)
{
  std::size_t n = 0;
  for (const auto& p : cloud.points)
    n += isFinitePoint(p) ? 1 : 0;
  return n;
}

template <typename PointT>
Eigen::AlignedBox3f
finiteBounds(const pcl::PointCloud<PointT>& cloud)
{
  Eigen::AlignedBox3f box;
  for (const auto& p : cloud.points)
    if (isFinitePoint(p))
      box.extend(Eigen::Vector3f(p.x, p.y, p.z));
  return box;
}

namespace {

/// The distance from every `stride`-th finite point to its nearest distinct
/// neighbour, in order (points with only duplicates near are skipped); the
/// queries on `threads` threads (0 = OpenMP's default), the same values.
template <typename PointT>
std::vector<double>
nearestDistinctDistances(const pcl::PointCloud<PointT>& cloud,
                         std::size_t max_samples,
                         unsigned int threads)
{
  std::vector<double> out;
  auto xyz = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  xyz->reserve(cloud.size());
  for (const auto& p : cloud.points)
    if (isFinitePoint(p))
      xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  if (xyz->size() < 2)
    return out;
  FastKdTree<pcl::PointXYZ> tree(false);
  tree.setInputCloud(xyz);
  const std::size_t n = xyz->size();
  const std::size_t stride =
      (max_samples > 0 && n > max_samples) ? (n + max_samples - 1) / max_samples : 1;
  constexpr int k = 8;
  const std::size_t queries = (n + stride - 1) / stride;
  // Each query's distance in its slot (negative: only duplicates near), then
  // the found ones in order.
  std::vector<double> slot(queries, -1.0);
  const auto nq = static_cast<std::ptrdiff_t>(queries);
  const int team = threads ? static_cast<int>(threads) : omp_get_max_threads();
#pragma omp parallel num_threads(team)
  {
    pcl::Indices idx(k);
    std::vector<float> d2(k);
#pragma omp for schedule(static, 1024)
    for (std::ptrdiff_t q = 0; q < nq; ++q) {
      const auto i = static_cast<std::size_t>(q) * stride;
      const int found = tree.nearestKSearch((*xyz)[i], k, idx, d2);
      for (int j = 0; j < found; ++j) {
        if (d2[j] > 0.f) {
          slot[static_cast<std::size_t>(q)] = std::sqrt(static_cast<double>(d2[j]));
          break;
        }
      }
    }
  }
  out.reserve(queries);
  for (double d : slot)
    if (d >= 0.0)
      out.push_back(d);
  return out;
}

} // namespace

template <typename PointT>
double
meanSpacing(const pcl::PointCloud<PointT>& cloud,
            std::size_t max_samples,
            unsigned int threads)
{
  std::vector<double> d = nearestDistinctDistances(cloud, max_samples, threads);
  // Summed in ascending order: with every point sampled the value is the
  // point set's, the same for any order of the cloud.
  std::sort(d.begin(), d.end());
  double sum = 0.0;
  for (double v : d)
    sum += v;
  return d.empty() ? std::numeric_limits<double>::quiet_NaN()
                   : sum / static_cast<double>(d.size());
}

template <typename PointT>
double
robustSpacing(const pcl::PointCloud<PointT>& cloud, double cut, unsigned int threads)
{
  const std::vector<double> d = nearestDistinctDistances(cloud, 0, threads);
  if (d.empty())
    return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> sorted(d);
  const double limit = cut * detail::median(sorted);
  // Summed in ascending order (the same for any order of the cloud).
  std::sort(sorted.begin(), sorted.end());
  double sum = 0.0;
  std::size_t count = 0;
  for (double v : sorted)
    if (v <= limit) {
      sum += v;
      ++count;
    }
  return count ? sum / static_cast<double>(count)
               : std::numeric_limits<double>::quiet_NaN();
}

#define LOCUS_INSTANTIATE_SPACING(T)                          \
  template LOCUS_EXPORTS double meanSpacing<T>(               \
      const pcl::PointCloud<T>&, std::size_t, unsigned int);  \
  template LOCUS_EXPORTS double robustSpacing<T>(             \
      const pcl::PointCloud<T>&, double, unsigned int);       \
  template LOCUS_EXPORTS Eigen::AlignedBox3f finiteBounds<T>( \
      const pcl::PointCloud<T>&);                             \
  template LOCUS_EXPORTS std::size_t countFinite<T>(const pcl::PointCloud<T>&);

LOCUS_INSTANTIATE_SPACING(pcl::PointXYZ)
LOCUS_INSTANTIATE_SPACING(pcl::PointNormal)
LOCUS_INSTANTIATE_SPACING(pcl::PointXYZRGBNormal)
LOCUS_INSTANTIATE_SPACING(locus::PointCurvature)

} // namespace locus
