/// \file robust_curvature_estimation.hpp
/// \brief Template definitions of RobustCurvatureEstimation.
#pragma once

#include <locus/common/threads.h>

#include <locus/common/morton_order.h>
#include <locus/common/spacing.h>
#include <locus/features/robust_curvature_estimation.h>

#include <locus/common/fast_kd_tree.h>
#include <pcl/common/point_tests.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {

namespace detail {

inline void
writeCurvatureOutput(const CurvatureRecord& r,
                     const Eigen::Vector3f& /*xyz*/,
                     const Eigen::Vector3f& /*normal*/,
                     bool /*corrected*/,
                     pcl::PrincipalCurvatures& out)
{
  out.principal_curvature_x = r.d1.x();
  out.principal_curvature_y = r.d1.y();
  out.principal_curvature_z = r.d1.z();
  out.pc1 = r.k1;
  out.pc2 = r.k2;
}

inline void
writeCurvatureOutput(const CurvatureRecord& r,
                     const Eigen::Vector3f& xyz,
                     const Eigen::Vector3f& normal,
                     bool corrected,
                     locus::PointCurvature& out)
{
  out.getVector3fMap() = xyz;
  Eigen::Vector3f n = normal;
  Eigen::Vector3f d1 = r.d1, d2 = r.d2;
  if (corrected && r.estimated()) {
    n = r.corrected_normal;
    // Keep d1 tangent to the written normal: re-project it.
    d1 = (r.d1 - r.d1.dot(n) * n).normalized();
    d2 = n.cross(d1);
  }
  out.getNormalVector3fMap() = n;
  out.k1 = r.k1;
  out.k2 = r.k2;
  out.getD1Vector3fMap() = d1;
  out.getD2Vector3fMap() = d2;
  out.confidence =
      r.estimated() ? r.confidence : std::numeric_limits<float>::quiet_NaN();
  out.flags = r.flags;
  out.aniso_sigma =
      r.estimated() ? r.anisotropySigma() : std::numeric_limits<float>::quiet_NaN();
  out.scale = r.estimated() ? r.scale : std::numeric_limits<float>::quiet_NaN();
}

} // namespace detail

template <typename PointInT, typename PointNT, typename PointOutT>
void
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::setNumberOfThreads(
    unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

template <typename PointInT, typename PointNT, typename PointOutT>
bool
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::initCompute()
{
  report_ = CurvatureReport();
  if (!validate(&report_.message))
    return false;
  // The class's own default, the k-NN candidates of the minimum neighbourhood,
  // is lent to PCL's k_ for its checks only: k_ stays as the user set it, so a
  // later setOptions or setRadiusSearch takes effect.
  const int user_k = k_;
  if (k_ == 0 && search_radius_ == 0.0)
    k_ = options_.candidates;
  // A k-d tree unless the user gave a search method: PCL's default for an
  // organized cloud (pcl::search::OrganizedNeighbor) needs a projective
  // camera and finds nothing on any other grid; the k-d tree gives the same
  // neighbours for any layout of the same points.
  if (!tree_)
    tree_.reset(new FastKdTree<PointInT>(false));
  const bool ok = pcl::FeatureFromNormals<PointInT, PointNT, PointOutT>::initCompute();
  fast_tree_ = dynamic_cast<const FastKdTree<PointInT>*>(tree_.get());
  used_k_ = search_radius_ > 0.0 ? 0 : k_;
  k_ = user_k;
  if (!ok)
    report_.message = "PCL's feature checks failed (input, normals or search)";
  return ok;
}

template <typename PointInT, typename PointNT, typename PointOutT>
bool
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::validate(
    std::string* message) const
{
  detail::OptionCheck check(this->getClassName());
  detail::checkOptions(options_, check);
  if (!input_ || input_->empty())
    check.fail("no input cloud, or an empty one");
  else if (!normals_ || normals_->size() != (surface_ ? surface_ : input_)->size())
    check.fail("the normals must be given, one per search-surface point");
  else if ((surface_ ? surface_ : input_)->size() >
           std::numeric_limits<std::uint32_t>::max())
    check.fail("more than 2^32 points");
  else if (this->use_indices_ && !this->fake_indices_) // one record per index
    check.indices(indices_.get(), input_->size(), true);
  return check.result(message);
}

template <typename PointInT, typename PointNT, typename PointOutT>
void
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::countRecords(std::size_t n_out)
{
  report_.points = n_out;
  report_.passes = input_ == surface_ ? options_.passes : 1;
  report_.candidates = used_k_;
  report_.spacing = used_spacing_;
  if (!model_)
    return;
  report_.estimated = model_->size() - model_->countFlag(FLAG_NOT_ESTIMATED);
  report_.not_estimated = model_->countFlag(FLAG_NOT_ESTIMATED);
  report_.boundary = model_->countFlag(FLAG_BOUNDARY);
  report_.umbilic = model_->countFlag(FLAG_UMBILIC);
  report_.flat = model_->countFlag(FLAG_FLAT);
}

template <typename PointInT, typename PointNT, typename PointOutT>
void
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::gatherNeighbours(
    const pcl::Indices& ids,
    std::size_t self,
    const Eigen::Vector3d& centre,
    const std::vector<Eigen::Vector3d>& normals,
    Scratch& scratch,
    std::vector<detail::Neighbour>& out) const
{
  // The (distance, index) keys are sorted, then the neighbours made in order.
  auto& keys = scratch.keys;
  keys.clear();
  for (const auto id : ids) {
    const auto j = static_cast<std::size_t>(id);
    if (j == self)
      continue;
    const auto& s = (*surface_)[j];
    if (!pcl::isXYZFinite(s) || !normals[j].allFinite())
      continue;
    const Eigen::Vector3d p = Eigen::Vector3d(s.x, s.y, s.z) - centre;
    keys.push_back({p.squaredNorm(), static_cast<std::uint32_t>(j)});
  }
  detail::sortByDistance(keys, scratch.spare_keys, scratch.key_counts);
  out.clear();
  out.reserve(keys.size());
  for (const SortKey& k : keys) {
    const auto& s = (*surface_)[k.index];
    out.push_back(detail::Neighbour{
        Eigen::Vector3d(s.x, s.y, s.z) - centre, normals[k.index], k.index});
  }
}

template <typename PointInT, typename PointNT, typename PointOutT>
std::size_t
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::searchRegion(
    const PointInT& q,
    double radius,
    std::size_t max_points,
    std::size_t self,
    const Eigen::Vector3d& centre,
    const std::vector<Eigen::Vector3d>& normals,
    Scratch& scratch,
    std::vector<detail::Neighbour>& out) const
{
  // Only the nearest max_points are used: the search keeps a few more
  // (ranked in float), and when the exact (double) order of those is certain
  // to pick the same ones as from every point within the radius, they are
  // the region. A wide region around a point off the surface no longer
  // gathers and sorts thousands. Otherwise (invalid neighbours, ties at the
  // search's cut) every point within the radius is searched.
  const std::size_t limit = detail::regionSearchLimit(max_points);
  // The k-d tree's own bounded search where it is ours: only the neighbours
  // nearer than its cut are trusted below, so which of those tied at the cut
  // it keeps does not matter.
  if (fast_tree_)
    fast_tree_->nearestWithin(
        q, radius, static_cast<unsigned int>(limit), scratch.ri, scratch.rd2);
  else
    tree_->radiusSearch(
        q, radius, scratch.ri, scratch.rd2, static_cast<unsigned int>(limit));
  gatherNeighbours(scratch.ri, self, centre, normals, scratch, out);
  if (scratch.ri.size() < limit)
    return std::numeric_limits<std::size_t>::max(); // every point within
  if (max_points >= 2 && out.size() + 1 >= max_points &&
      detail::regionSearchIsExact(
          out[max_points - 2].p.squaredNorm(),
          *std::max_element(scratch.rd2.begin(), scratch.rd2.end())))
    return max_points - 1;
  tree_->radiusSearch(q, radius, scratch.ri, scratch.rd2);
  gatherNeighbours(scratch.ri, self, centre, normals, scratch, out);
  return std::numeric_limits<std::size_t>::max();
}

template <typename PointInT, typename PointNT, typename PointOutT>
bool
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::computePointCurvature(
    std::size_t index,
    const std::vector<Eigen::Vector3d>& normals,
    CurvatureRecord& record,
    std::vector<std::uint32_t>& minimum,
    std::vector<std::uint32_t>& region,
    std::vector<float>& weights,
    Scratch& scratch,
    NeighbourCache* cache,
    const Eigen::Matrix3d* prior,
    bool final_pass) const
{
  record = CurvatureRecord();
  minimum.clear();
  region.clear();
  weights.clear();
  const PointInT& q = (*input_)[index];
  if (!pcl::isXYZFinite(q))
    return false;
  const bool same_surface = input_ == surface_;
  const Eigen::Vector3d centre(q.x, q.y, q.z);
  auto& candidates = scratch.candidates;
  std::size_t self = index;
  const auto gather = [&](const pcl::Indices& ids,
                          std::vector<detail::Neighbour>& out) {
    gatherNeighbours(ids, self, centre, normals, scratch, out);
  };
  // Neighbours from cached (already validated and sorted) indices.
  const auto recall = [&](const std::vector<std::uint32_t>& ids,
                          std::vector<detail::Neighbour>& out) {
    out.clear();
    for (const auto j : ids) {
      const auto& s = (*surface_)[j];
      out.push_back(
          detail::Neighbour{Eigen::Vector3d(s.x, s.y, s.z) - centre, normals[j], j});
    }
  };
  const bool cached = cache && cache->valid;
  if (cached) {
    recall(cache->candidates, candidates);
  } else {
    pcl::Indices& nn = scratch.nn;
    std::vector<float>& d2 = scratch.d2;
    const int k = used_k_;
    const int found = k > 0 ? tree_->nearestKSearch(q, k + 1, nn, d2)
                            : tree_->radiusSearch(q, search_radius_, nn, d2);
    if (found <= 0)
      return false;
    // The nearest surface point stands for the centre when the surface
    // differs.
    std::size_t nearest = static_cast<std::size_t>(nn[0]);
    for (int c = 1; c < found; ++c)
      if (d2[static_cast<std::size_t>(c)] < d2[0])
        nearest = static_cast<std::size_t>(nn[static_cast<std::size_t>(c)]);
    self = same_surface ? index : nearest;
    gather(nn, candidates);
    if (k > 0 && static_cast<int>(candidates.size()) > k)
      candidates.resize(static_cast<std::size_t>(k));
    // The boundary test needs every point within its radius: extend the k-NN
    // candidates when they stop short of it.
    const double threshold = options_.boundary_radius * used_spacing_;
    if (k > 0 && !candidates.empty() &&
        candidates.back().p.squaredNorm() < threshold * threshold) {
      tree_->radiusSearch(q, threshold, scratch.ri, scratch.rd2);
      if (scratch.ri.size() > candidates.size() + 1)
        gather(scratch.ri, candidates);
    }
    if (cache) {
      cache->candidates.clear();
      cache->candidates.reserve(candidates.size());
      for (const auto& c : candidates)
        cache->candidates.push_back(c.index);
    }
  }
  const Eigen::Vector3d normal = normals[self];
  auto region_of = [&](double radius,
                       std::vector<detail::Neighbour>& out,
                       std::size_t max_points) {
    if (cached && radius <= cache->radius && cache->exact >= max_points - 1) {
      recall(cache->region, out);
    } else {
      // Later passes see slightly different h_i: search a little wider once
      // and keep it (not the umbilic test's wide regions: the last pass's,
      // used once).
      const bool keep = cache && max_points <= detail::kMaxRegionPoints;
      const double searched = keep ? 1.1 * radius : radius;
      const std::size_t exact =
          searchRegion(q, searched, max_points, self, centre, normals, scratch, out);
      if (keep) {
        cache->region.clear();
        cache->region.reserve(out.size());
        for (const auto& c : out)
          cache->region.push_back(c.index);
        cache->exact = exact;
        cache->radius = searched;
        cache->valid = true;
      }
    }
    // Within `radius`, at most max_points, the centre first at the origin of
    // the relative frame.
    const double r2 = radius * radius;
    std::size_t m = 0;
    while (m < out.size() && m + 1 < max_points && out[m].p.squaredNorm() <= r2)
      ++m;
    out.resize(m);
    out.insert(out.begin(),
               detail::Neighbour{Eigen::Vector3d::Zero(),
                                 normal.normalized(),
                                 static_cast<std::uint32_t>(self)});
  };
  return detail::estimatePoint(normal,
                               static_cast<std::uint32_t>(self),
                               candidates,
                               region_of,
                               prior,
                               used_spacing_,
                               options_,
                               scratch.ws,
                               scratch.region,
                               record,
                               minimum,
                               region,
                               weights,
                               final_pass);
}

template <typename PointInT, typename PointNT, typename PointOutT>
std::vector<Eigen::Vector3d>
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::unitNormals() const
{
  std::vector<Eigen::Vector3d> normals(surface_->size());
  for (std::size_t j = 0; j < normals.size(); ++j) {
    const auto& nj = (*normals_)[j];
    const Eigen::Vector3d v(nj.normal_x, nj.normal_y, nj.normal_z);
    const double len = v.norm();
    normals[j] =
        (std::isfinite(len) && len > 1e-12)
            ? Eigen::Vector3d(v / len)
            : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return normals;
}

template <typename PointInT, typename PointNT, typename PointOutT>
std::string
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::inputRefusal(
    const std::vector<Eigen::Vector3d>& normals)
{
  if (!std::isfinite(used_spacing_) || used_spacing_ <= 0)
    return "the search surface has fewer than two distinct finite points";
  report_.opposed_normals = opposedNormalFraction(normals);
  if (report_.opposed_normals > options_.max_opposed_normals)
    return "the input normals are not consistently oriented (" +
           std::to_string(int(std::lround(100 * report_.opposed_normals))) +
           "% of neighbouring pairs opposed): orient them first "
           "(locus::NormalOrientation, `locus normals`)";
  return "";
}

template <typename PointInT, typename PointNT, typename PointOutT>
double
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::opposedNormalFraction(
    const std::vector<Eigen::Vector3d>& normals) const
{
  // Up to 4096 evenly spread surface points, each with its 8 nearest
  // neighbours: deterministic, a few milliseconds on any cloud.
  const std::size_t n = surface_->size();
  const std::size_t stride = std::max<std::size_t>(1, n / 4096);
  std::size_t pairs = 0, opposed = 0;
  pcl::Indices nn;
  std::vector<float> d2;
  for (std::size_t j = 0; j < n; j += stride) {
    if (!normals[j].allFinite() || !pcl::isXYZFinite((*surface_)[j]))
      continue;
    if (tree_->nearestKSearch((*surface_)[j], 9, nn, d2) <= 0)
      continue;
    for (const auto k : nn) {
      const auto q = static_cast<std::size_t>(k);
      if (q == j || !normals[q].allFinite())
        continue;
      ++pairs;
      opposed += normals[j].dot(normals[q]) < -0.5 ? 1 : 0;
    }
  }
  return pairs ? double(opposed) / double(pairs) : 0.0;
}

template <typename PointInT, typename PointNT, typename PointOutT>
std::vector<double>
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::smoothedScaleFactors(
    const std::vector<std::vector<std::uint32_t>>& minimum) const
{
  std::vector<std::int64_t> position_of(surface_->size(), -1);
  for (std::size_t i = 0; i < indices_->size(); ++i)
    position_of[static_cast<std::size_t>((*indices_)[i])] =
        static_cast<std::int64_t>(i);
  const auto factor = [&](std::size_t i) {
    const CurvatureRecord& r = (*model_)[i];
    return r.estimated() && r.h > 0.f ? double(r.scale) / double(r.h) : 0.0;
  };
  std::vector<double> smoothed(model_->size(), 0.0);
  std::vector<double> values;
  for (std::size_t i = 0; i < model_->size(); ++i) {
    values.clear();
    if (factor(i) > 0.0)
      values.push_back(factor(i));
    for (const std::uint32_t j : minimum[i])
      if (position_of[j] >= 0 && factor(static_cast<std::size_t>(position_of[j])) > 0.0)
        values.push_back(factor(static_cast<std::size_t>(position_of[j])));
    smoothed[i] = values.empty() ? 0.0 : detail::median(values);
  }
  return smoothed;
}

template <typename PointInT, typename PointNT, typename PointOutT>
void
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::settleUmbilicFlags()
{
  if (options_.umbilic_rule != UmbilicRule::Significance)
    return;
  std::vector<std::int64_t> position_of(surface_->size(), -1);
  for (std::size_t i = 0; i < indices_->size(); ++i)
    position_of[static_cast<std::size_t>((*indices_)[i])] =
        static_cast<std::int64_t>(i);
  report_.umbilic_settled = detail::settleUmbilicComponents(
      *model_, position_of, options_.umbilic_min_component);
}

template <typename PointInT, typename PointNT, typename PointOutT>
void
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::computeFeature(
    PointCloudOut& output)
{
  const auto start = std::chrono::steady_clock::now();
  const auto finish = [&](bool success) {
    report_.success = success;
    report_.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const std::size_t n_out = indices_->size();
  used_spacing_ =
      options_.spacing > 0 ? options_.spacing : meanSpacing(*surface_, 0, threads_);
  model_ = std::make_shared<CurvatureModel>();
  model_->reset(n_out, CurvatureModel::fingerprint(*input_), used_spacing_);
  output.is_dense = true;
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  // Every output record NaN and flagged not estimated.
  const auto fail_all = [&]() {
    for (std::size_t i = 0; i < n_out; ++i)
      detail::writeCurvatureOutput(CurvatureRecord(),
                                   Eigen::Vector3f::Constant(qnan),
                                   Eigen::Vector3f::Constant(qnan),
                                   false,
                                   output[i]);
    output.is_dense = false;
  };

  std::vector<Eigen::Vector3d> normals = unitNormals();
  const std::string refusal = inputRefusal(normals);
  if (!refusal.empty()) {
    report_.message = refusal;
    PCL_ERROR("[locus::%s::compute] %s\n",
              this->getClassName().c_str(),
              report_.message.c_str());
    fail_all();
    countRecords(n_out);
    finish(false);
    return;
  }

  std::vector<std::vector<std::uint32_t>> minimum(n_out), region(n_out);
  std::vector<std::vector<float>> weights(n_out);
  const bool same_surface = input_ == surface_;
  const int passes = same_surface ? options_.passes : 1;
  std::atomic<bool> cancel{false};
  std::atomic<std::size_t> done{0};
  const std::size_t total_work = n_out * static_cast<std::size_t>(passes);
  // Positions do not change between passes: keep each point's neighbourhoods.
  std::vector<NeighbourCache> caches(passes > 1 ? n_out : 0);
  // Points in Morton order of their positions: neighbouring work items touch
  // the same tree nodes and neighbours (each result depends on its point
  // alone, so the order changes nothing but speed).
  const std::vector<std::size_t> order = detail::mortonOrder(*input_, *indices_);
  // Per-point scale chosen by an earlier pass and smoothed (in h_i; 0 = choose).
  std::vector<double> fixed_factor;
  for (int pass = 0; pass < passes && !cancel.load(); ++pass) {
    if (options_.select_scale && pass >= options_.scale_select_passes &&
        fixed_factor.empty())
      fixed_factor = smoothedScaleFactors(minimum);
    const bool final_pass = pass + 1 == passes;
#pragma omp parallel num_threads(threads_)
    {
      Scratch scratch;
      // An earlier pass's region rows are not read again (its minimum
      // neighbourhoods are, by the scale smoothing): they go to a scratch
      // row, so that the peak is not the caches and all rows at once.
      std::vector<std::uint32_t> spare_region;
      std::vector<float> spare_weights;
#pragma omp for schedule(dynamic, 64)
      for (std::ptrdiff_t o = 0; o < static_cast<std::ptrdiff_t>(n_out); ++o) {
        if (cancel.load(std::memory_order_relaxed))
          continue;
        const std::size_t idx = order[static_cast<std::size_t>(o)];
        CurvatureRecord& rec = model_->record(idx);
        // A later pass starts from this point's previous tensor T = F S F^T.
        const bool has_prior = pass > 0 && options_.warm_start && rec.estimated();
        const Eigen::Matrix3d prior =
            has_prior ? detail::recordTensor(rec) : Eigen::Matrix3d::Zero();
        scratch.ws.fixed_factor = fixed_factor.empty() ? 0.0 : fixed_factor[idx];
        scratch.ws.sigma_hint = has_prior && std::isfinite(rec.sigma) ? rec.sigma : 0.0;
        std::vector<std::uint32_t>& region_row =
            final_pass ? region[idx] : spare_region;
        std::vector<float>& weight_row = final_pass ? weights[idx] : spare_weights;
        if (!computePointCurvature(static_cast<std::size_t>((*indices_)[idx]),
                                   normals,
                                   rec,
                                   minimum[idx],
                                   region_row,
                                   weight_row,
                                   scratch,
                                   caches.empty() ? nullptr : &caches[idx],
                                   has_prior ? &prior : nullptr,
                                   final_pass)) {
          rec = CurvatureRecord();
          minimum[idx].clear();
          region_row.clear();
          weight_row.clear();
        }
        // The last pass is the last reader of this point's neighbourhoods.
        if (final_pass && !caches.empty())
          caches[idx] = NeighbourCache();
        const std::size_t d = done.fetch_add(1, std::memory_order_relaxed) + 1;
#ifdef _OPENMP
        const bool master = omp_get_thread_num() == 0;
#else
        const bool master = true;
#endif
        if (progress_ && master && (d % 256 == 0))
          if (!progress_(static_cast<double>(d) / static_cast<double>(total_work)))
            cancel.store(true);
      }
    }
    if (pass + 1 < passes) {
      // The next pass differentiates the corrected normals.
      for (std::size_t i = 0; i < n_out; ++i) {
        const auto& rec = (*model_)[i];
        if (rec.estimated())
          normals[static_cast<std::size_t>((*indices_)[i])] =
              rec.corrected_normal.template cast<double>().normalized();
      }
    }
  }
  if (cancel.load()) {
    report_.cancelled = true;
    report_.message = "cancelled";
    PCL_WARN("[locus::%s::compute] cancelled\n", this->getClassName().c_str());
    model_->reset(n_out, CurvatureModel::fingerprint(*input_), used_spacing_);
    fail_all();
    countRecords(n_out);
    finish(false);
    return;
  }
  if (progress_)
    progress_(1.0);
  // Peak memory: the pass caches go before the rows are packed, and the
  // per-point rows once they are.
  std::vector<NeighbourCache>().swap(caches);
  model_->setRows(minimum, region, weights);
  std::vector<std::vector<std::uint32_t>>().swap(minimum);
  std::vector<std::vector<std::uint32_t>>().swap(region);
  std::vector<std::vector<float>>().swap(weights);
  if (same_surface)
    settleUmbilicFlags();
  writeOutput(output);
  countRecords(n_out);
  finish(true);
}

template <typename PointInT, typename PointNT, typename PointOutT>
void
RobustCurvatureEstimation<PointInT, PointNT, PointOutT>::writeOutput(
    PointCloudOut& output) const
{
  const bool same_surface = input_ == surface_;
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < indices_->size(); ++i) {
    const auto index = static_cast<std::size_t>((*indices_)[i]);
    const auto& q = (*input_)[index];
    Eigen::Vector3f normal = Eigen::Vector3f::Constant(qnan);
    if (same_surface) {
      const auto& nq = (*normals_)[index];
      normal = Eigen::Vector3f(nq.normal_x, nq.normal_y, nq.normal_z);
    }
    const CurvatureRecord& rec = (*model_)[i];
    detail::writeCurvatureOutput(rec,
                                 Eigen::Vector3f(q.x, q.y, q.z),
                                 normal,
                                 options_.output_corrected_normals,
                                 output[i]);
    if (!rec.estimated())
      output.is_dense = false;
  }
}

} // namespace locus

#define PCL_INSTANTIATE_RobustCurvatureEstimation(T, NT, OutT) \
  template class locus::RobustCurvatureEstimation<T, NT, OutT>;
