/// \file fast_kd_tree.cpp
/// \brief detail::FlannPointIndex: FLANN's k-d tree queried the way
/// pcl::KdTreeFLANN queries it, one point at a time (see fast_kd_tree.h).
#include <locus/common/fast_kd_tree.h>

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <flann/util/result_set.h>

#include <algorithm>

namespace locus {
namespace detail {

using FlannTree = flann::KDTreeSingleIndex<flann::L2_Simple<float>>;

namespace {

/// \brief The nearest `capacity` points below a squared radius, kept in a
/// buffer of twice the capacity that is cut back to the nearest `capacity`
/// (std::nth_element) when it fills, instead of FLANN's heap
/// (KNNRadiusResultSet), whose every insertion costs log(capacity) sift
/// steps. The same points but for those tied at the largest distance kept
/// (which of them is kept is unspecified); the cut, the largest distance
/// kept, is the same.
class NearestWithinSet : public flann::ResultSet<float>
{
public:
  using Entry = flann::DistanceIndex<float>;

  NearestWithinSet(float radius2, std::size_t capacity, std::vector<Entry>& buffer) :
      worst_(radius2), capacity_(capacity), buffer_(buffer)
  {
    buffer_.clear();
    buffer_.reserve(2 * capacity_);
  }

  bool full() const override { return true; }
  float worstDist() const override { return worst_; }
  void addPoint(float dist, std::size_t index) override
  {
    if (dist >= worst_)
      return;
    buffer_.emplace_back(dist, index);
    if (buffer_.size() >= 2 * capacity_)
      cut();
  }

  /// Cuts the buffer to the nearest `capacity` (if it holds more).
  void cut()
  {
    if (buffer_.size() <= capacity_)
      return;
    const auto kth = buffer_.begin() + static_cast<std::ptrdiff_t>(capacity_ - 1);
    std::nth_element(buffer_.begin(),
                     kth,
                     buffer_.end(),
                     [](const Entry& a, const Entry& b) { return a.dist_ < b.dist_; });
    buffer_.erase(kth + 1, buffer_.end());
    worst_ = kth->dist_;
  }

  std::size_t size() const { return buffer_.size(); }
  /// The first `n` entries (after cut()): rows and squared distances.
  void copy(std::size_t* rows, float* dists, std::size_t n, bool /*sorted*/)
  {
    for (std::size_t r = 0; r < n; ++r) {
      rows[r] = buffer_[r].index_;
      dists[r] = buffer_[r].dist_;
    }
  }

private:
  float worst_;
  std::size_t capacity_;
  std::vector<Entry>& buffer_;
};

} // namespace

struct FlannPointIndex::Impl
{
  std::vector<float> xyz;
  std::vector<pcl::index_t> ids; ///< empty: the identity
  std::unique_ptr<FlannTree> tree;

  /// Searches `q` into `set`, then copyRows.
  template <typename Set>
  int search(Set&& set,
             const float* q,
             std::size_t limit,
             bool sorted,
             pcl::Indices& indices,
             std::vector<float>& sqr_distances) const
  {
    tree->findNeighbors(set, q, flann::SearchParams(-1, 0.0f, sorted));
    return copyRows(set, limit, indices, sqr_distances, sorted);
  }

  /// The nearest min(size, limit) rows of a searched `set` into cloud indices
  /// and distances by the set's own copy (each class sorts or selects as
  /// FLANN does).
  template <typename Set>
  int copyRows(Set& set,
               std::size_t limit,
               pcl::Indices& indices,
               std::vector<float>& sqr_distances,
               bool sorted = false) const
  {
    const std::size_t n = std::min<std::size_t>(set.size(), limit);
    thread_local std::vector<std::size_t> rows;
    rows.resize(n);
    sqr_distances.resize(n);
    indices.resize(n);
    if (n > 0)
      set.copy(rows.data(), sqr_distances.data(), n, sorted);
    for (std::size_t r = 0; r < n; ++r)
      indices[r] = ids.empty() ? static_cast<pcl::index_t>(rows[r]) : ids[rows[r]];
    return static_cast<int>(n);
  }
};

FlannPointIndex::FlannPointIndex() : impl_(std::make_unique<Impl>()) {}

FlannPointIndex::~FlannPointIndex() = default;

void
FlannPointIndex::build(std::vector<float> xyz, std::vector<pcl::index_t> ids)
{
  impl_ = std::make_unique<Impl>();
  impl_->xyz = std::move(xyz);
  impl_->ids = std::move(ids);
  rows_ = impl_->xyz.size() / 3;
  if (rows_ == 0)
    return;
  // pcl::KdTreeFLANN's index: a single k-d tree, at most 15 points per leaf.
  impl_->tree =
      std::make_unique<FlannTree>(flann::Matrix<float>(impl_->xyz.data(), rows_, 3),
                                  flann::KDTreeSingleIndexParams(15));
  impl_->tree->buildIndex();
}

int
FlannPointIndex::nearestK(const float* q,
                          unsigned int k,
                          pcl::Indices& indices,
                          std::vector<float>& sqr_distances) const
{
  k = static_cast<unsigned int>(std::min<std::size_t>(k, rows_));
  if (k == 0 || !impl_->tree) {
    indices.clear();
    sqr_distances.clear();
    return 0;
  }
  // pcl::KdTreeFLANN's k-NN search: exact, sorted, FLANN's choice of the
  // simple result set up to 250 neighbours and the heap beyond.
  if (k > 250)
    return impl_->search(
        flann::KNNResultSet2<float>(k), q, k, true, indices, sqr_distances);
  return impl_->search(
      flann::KNNSimpleResultSet<float>(k), q, k, true, indices, sqr_distances);
}

int
FlannPointIndex::radius(const float* q,
                        double radius,
                        unsigned int max_nn,
                        bool sorted,
                        pcl::Indices& indices,
                        std::vector<float>& sqr_distances) const
{
  if (!impl_->tree) {
    indices.clear();
    sqr_distances.clear();
    return 0;
  }
  const auto r2 = static_cast<float>(radius * radius);
  if (max_nn == 0 || max_nn >= rows_)
    return impl_->search(
        flann::RadiusResultSet<float>(r2), q, rows_, sorted, indices, sqr_distances);
  return impl_->search(flann::KNNRadiusResultSet<float>(r2, max_nn),
                       q,
                       max_nn,
                       sorted,
                       indices,
                       sqr_distances);
}

int
FlannPointIndex::nearestWithin(const float* q,
                               double radius,
                               unsigned int max_nn,
                               pcl::Indices& indices,
                               std::vector<float>& sqr_distances) const
{
  if (max_nn == 0 || max_nn >= rows_ || !impl_->tree)
    return this->radius(q, radius, max_nn, false, indices, sqr_distances);
  thread_local std::vector<flann::DistanceIndex<float>> buffer;
  NearestWithinSet set(static_cast<float>(radius * radius), max_nn, buffer);
  impl_->tree->findNeighbors(set, q, flann::SearchParams(-1, 0.0f, false));
  set.cut();
  return impl_->copyRows(set, max_nn, indices, sqr_distances);
}

} // namespace detail
} // namespace locus
