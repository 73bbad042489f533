#include <locus/common/curvature_model.h>

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace locus {

CurvatureModel::Span<std::uint32_t>
CurvatureModel::minimumNeighbourhood(std::size_t i) const
{
  const auto b = min_offsets_[i], e = min_offsets_[i + 1];
  return {min_indices_.data() + b, static_cast<std::size_t>(e - b)};
}

CurvatureModel::Span<std::uint32_t>
CurvatureModel::regionIndices(std::size_t i) const
{
  const auto b = region_offsets_[i], e = region_offsets_[i + 1];
  return {region_indices_.data() + b, static_cast<std::size_t>(e - b)};
}

CurvatureModel::Span<float>
CurvatureModel::regionWeights(std::size_t i) const
{
  const auto b = region_offsets_[i], e = region_offsets_[i + 1];
  return {region_weights_.data() + b, static_cast<std::size_t>(e - b)};
}

float
CurvatureModel::weight(std::size_t i, std::uint32_t j) const
{
  const auto idx = regionIndices(i);
  const auto w = regionWeights(i);
  for (std::size_t k = 0; k < idx.size(); ++k)
    if (idx[k] == j)
      return w[k];
  return 0.f;
}

std::size_t
CurvatureModel::countFlag(std::uint32_t flag) const
{
  return static_cast<std::size_t>(
      std::count_if(records_.begin(), records_.end(), [flag](const CurvatureRecord& r) {
        return (r.flags & flag) != 0;
      }));
}

std::size_t
CurvatureModel::memoryBytes() const
{
  return records_.capacity() * sizeof(CurvatureRecord) +
         (min_offsets_.capacity() + region_offsets_.capacity()) *
             sizeof(std::uint64_t) +
         (min_indices_.capacity() + region_indices_.capacity()) *
             sizeof(std::uint32_t) +
         region_weights_.capacity() * sizeof(float) +
         umbilic_regions_.capacity() * sizeof(std::int32_t) +
         singular_regions_.capacity() * sizeof(std::uint8_t);
}

void
CurvatureModel::setUmbilicRegions(std::vector<std::int32_t> labels, std::size_t count)
{
  if (!labels.empty() && labels.size() != records_.size())
    throw std::invalid_argument("CurvatureModel::setUmbilicRegions: label count "
                                "mismatch");
  umbilic_regions_ = std::move(labels);
  umbilic_region_count_ = umbilic_regions_.empty() ? 0 : count;
  singular_regions_.clear();
}

void
CurvatureModel::reset(std::size_t n, std::uint64_t fingerprint, double spacing)
{
  records_.assign(n, CurvatureRecord());
  min_offsets_.assign(n + 1, 0);
  region_offsets_.assign(n + 1, 0);
  min_indices_.clear();
  region_indices_.clear();
  region_weights_.clear();
  umbilic_regions_.clear();
  umbilic_region_count_ = 0;
  directions_smoothed_ = false;
  singular_regions_.clear();
  fingerprint_ = fingerprint;
  spacing_ = spacing;
}

void
CurvatureModel::setRows(const std::vector<std::vector<std::uint32_t>>& minimum,
                        const std::vector<std::vector<std::uint32_t>>& region,
                        const std::vector<std::vector<float>>& weights)
{
  const std::size_t n = records_.size();
  if (minimum.size() != n || region.size() != n || weights.size() != n)
    throw std::invalid_argument("CurvatureModel::setRows: row count mismatch");
  min_offsets_.assign(n + 1, 0);
  region_offsets_.assign(n + 1, 0);
  std::size_t total_min = 0, total_region = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (region[i].size() != weights[i].size())
      throw std::invalid_argument("CurvatureModel::setRows: weight row size mismatch");
    total_min += minimum[i].size();
    total_region += region[i].size();
  }
  min_indices_.clear();
  min_indices_.reserve(total_min);
  region_indices_.clear();
  region_indices_.reserve(total_region);
  region_weights_.clear();
  region_weights_.reserve(total_region);
  for (std::size_t i = 0; i < n; ++i) {
    min_indices_.insert(min_indices_.end(), minimum[i].begin(), minimum[i].end());
    region_indices_.insert(region_indices_.end(), region[i].begin(), region[i].end());
    region_weights_.insert(region_weights_.end(), weights[i].begin(), weights[i].end());
    min_offsets_[i + 1] = min_indices_.size();
    region_offsets_[i + 1] = region_indices_.size();
  }
}

CurvatureModel::Ptr
CurvatureModel::permuted(const std::vector<std::uint32_t>& order,
                         std::uint64_t fingerprint) const
{
  const std::size_t n = records_.size();
  constexpr std::uint32_t kNone = 0xffffffffu;
  std::vector<std::uint32_t> to_new(n, kNone);
  if (order.size() != n)
    throw std::invalid_argument("CurvatureModel::permuted: not a permutation");
  for (std::size_t k = 0; k < n; ++k) {
    if (order[k] >= n || to_new[order[k]] != kNone)
      throw std::invalid_argument("CurvatureModel::permuted: not a permutation");
    to_new[order[k]] = static_cast<std::uint32_t>(k);
  }
  auto out = std::make_shared<CurvatureModel>();
  out->records_.resize(n);
  out->fingerprint_ = fingerprint;
  out->spacing_ = spacing_;
  out->umbilic_regions_.resize(umbilic_regions_.size());
  out->umbilic_region_count_ = umbilic_region_count_;
  out->directions_smoothed_ = directions_smoothed_;
  out->singular_regions_ = singular_regions_;
  // Indices of other points (always below n) are renumbered; rows move.
  auto renumber = [&](std::uint32_t j) { return j < n ? to_new[j] : j; };
  auto moveRows = [&](const std::vector<std::uint64_t>& offsets,
                      const std::vector<std::uint32_t>& indices,
                      const std::vector<float>* weights,
                      std::vector<std::uint64_t>& new_offsets,
                      std::vector<std::uint32_t>& new_indices,
                      std::vector<float>* new_weights) {
    new_offsets.assign(n + 1, 0);
    new_indices.reserve(indices.size());
    if (new_weights)
      new_weights->reserve(indices.size());
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = order[k];
      for (std::uint64_t e = offsets[i]; e < offsets[i + 1]; ++e) {
        new_indices.push_back(renumber(indices[e]));
        if (new_weights)
          new_weights->push_back((*weights)[e]);
      }
      new_offsets[k + 1] = new_indices.size();
    }
  };
  moveRows(min_offsets_,
           min_indices_,
           nullptr,
           out->min_offsets_,
           out->min_indices_,
           nullptr);
  moveRows(region_offsets_,
           region_indices_,
           &region_weights_,
           out->region_offsets_,
           out->region_indices_,
           &out->region_weights_);
  for (std::size_t k = 0; k < n; ++k) {
    out->records_[k] = records_[order[k]];
    if (!umbilic_regions_.empty())
      out->umbilic_regions_[k] = umbilic_regions_[order[k]];
  }
  return out;
}

} // namespace locus
