/// \file umbilic_components.cpp
/// \brief The umbilic flags settled by region (docs/algorithm.md, "Umbilics by
/// significance").
#include <locus/features/robust_curvature_core.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace locus {
namespace detail {

namespace {

/// Symmetric adjacency (CSR) of the minimum neighbourhoods between estimated
/// records.
void
neighbourGraph(const CurvatureModel& model,
               const std::vector<std::int64_t>& position_of,
               std::vector<std::size_t>& offsets,
               std::vector<std::uint32_t>& adjacent)
{
  const std::size_t n = model.size();
  // The symmetric minimum-neighbourhood graph as sorted, duplicate-free rows
  // (4 bytes per directed edge: counted, filled, then each row sorted).
  const auto neighbour = [&](std::size_t i, std::uint32_t s) -> std::int64_t {
    const std::int64_t j = s < position_of.size() ? position_of[s] : -1;
    if (j < 0 || static_cast<std::size_t>(j) == i ||
        !model[static_cast<std::size_t>(j)].estimated())
      return -1;
    return j;
  };
  offsets.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (model[i].estimated())
      for (const std::uint32_t s : model.minimumNeighbourhood(i))
        if (const std::int64_t j = neighbour(i, s); j >= 0) {
          ++offsets[i + 1];
          ++offsets[static_cast<std::size_t>(j) + 1];
        }
  for (std::size_t i = 0; i < n; ++i)
    offsets[i + 1] += offsets[i];
  adjacent.assign(offsets[n], 0);
  std::vector<std::size_t> fill(offsets.begin(), offsets.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (model[i].estimated())
      for (const std::uint32_t s : model.minimumNeighbourhood(i))
        if (const std::int64_t j = neighbour(i, s); j >= 0) {
          adjacent[fill[i]++] = static_cast<std::uint32_t>(j);
          adjacent[fill[static_cast<std::size_t>(j)]++] = static_cast<std::uint32_t>(i);
        }
  // Sort and deduplicate each row, compacting in place.
  std::size_t out = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto first = adjacent.begin() + static_cast<std::ptrdiff_t>(offsets[i]);
    const auto last = adjacent.begin() + static_cast<std::ptrdiff_t>(offsets[i + 1]);
    std::sort(first, last);
    const auto end = std::unique(first, last);
    offsets[i] = out;
    out = static_cast<std::size_t>(
        std::copy(first, end, adjacent.begin() + static_cast<std::ptrdiff_t>(out)) -
        adjacent.begin());
  }
  offsets[n] = out;
  adjacent.resize(out);
  adjacent.shrink_to_fit();
}

std::vector<std::uint32_t>
smallComponents(const CurvatureModel& model,
                const std::vector<std::size_t>& offsets,
                const std::vector<std::uint32_t>& adjacent,
                std::size_t min_component,
                std::uint32_t flag)
{
  const std::size_t n = model.size();
  const auto umbilic = [&](std::size_t i) { return (model[i].flags & flag) != 0; };
  // Components of equal labels by breadth-first search, in index order; each
  // flip decided on the point-by-point labels and applied at the end.
  std::vector<std::int32_t> component(n, -1);
  std::vector<std::uint32_t> members, flip;
  std::int32_t next = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (component[seed] >= 0 || !model[seed].estimated())
      continue;
    const bool label = umbilic(seed);
    members.assign(1, static_cast<std::uint32_t>(seed));
    component[seed] = next;
    bool bordered = false, too_big = false;
    for (std::size_t q = 0; q < members.size() && !too_big; ++q)
      for (std::size_t e = offsets[members[q]]; e < offsets[members[q] + 1]; ++e) {
        const std::uint32_t j = adjacent[e];
        if (umbilic(j) != label) {
          bordered = true;
        } else if (component[j] < 0) {
          component[j] = next;
          members.push_back(j);
          too_big = members.size() >= min_component;
        }
      }
    // A component found too big may be only partly labelled: finish labelling
    // it so no later seed starts inside it.
    for (std::size_t q = 0; too_big && q < members.size(); ++q)
      for (std::size_t e = offsets[members[q]]; e < offsets[members[q] + 1]; ++e) {
        const std::uint32_t j = adjacent[e];
        if (umbilic(j) == label && component[j] < 0) {
          component[j] = next;
          members.push_back(j);
        }
      }
    if (!too_big && bordered)
      flip.insert(flip.end(), members.begin(), members.end());
    ++next;
  }
  return flip;
}

} // namespace

std::size_t
settleUmbilicComponents(CurvatureModel& model,
                        const std::vector<std::int64_t>& position_of,
                        std::size_t min_component)
{
  if (min_component < 2 || model.size() == 0)
    return 0;
  std::vector<std::size_t> offsets;
  std::vector<std::uint32_t> adjacent;
  neighbourGraph(model, position_of, offsets, adjacent);
  std::size_t changed = 0;
  // Umbilic first, then flat; a flat point is always umbilic.
  for (const std::uint32_t flag :
       {std::uint32_t(FLAG_UMBILIC), std::uint32_t(FLAG_FLAT)}) {
    const auto flip = smallComponents(model, offsets, adjacent, min_component, flag);
    for (const std::uint32_t i : flip) {
      CurvatureRecord& r = model.record(i);
      if (!(r.flags & flag))
        r.flags |= flag | FLAG_UMBILIC;
      else
        r.flags &= ~(flag == FLAG_UMBILIC ? FLAG_UMBILIC | FLAG_FLAT : FLAG_FLAT);
    }
    changed += flip.size();
  }
  return changed;
}

} // namespace detail
} // namespace locus
