/// \file principal_direction_field.cpp
/// \brief Umbilic regions, their directions, the singularity count, the
/// smoothing energy with its gradient and the Ceres solve; explicit
/// instantiations of PrincipalDirectionField for common point types. Users
/// with other point types define PCL_NO_PRECOMPILE.
#include <locus/common/lbfgs.h>
#include <locus/common/local_frame.h>
#include <locus/common/morton_order.h>
#include <locus/common/robust_statistics.h>
#include <locus/features/impl/principal_direction_field.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numeric>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {
namespace detail {

namespace {

/// A direction projected on a plane must keep this much of its length to be
/// read there (about 73 degrees from the plane's normal at most).
constexpr double kMinProjection = 0.3;
/// A cluster's loop closes when no gap between consecutive neighbours, seen
/// from the cluster's centroid, reaches this angle (a cluster at the rim of an
/// open surface leaves a gap of about 180 degrees; noisy boundary flags on a
/// closed surface do not open a loop).
constexpr double kMaxLoopGap = 2.0 * kPi / 3.0;
/// Umbilic regions of more points are no cells of the singularity count.
constexpr std::size_t kMaxCellRegion = 200;
/// Clusters of more points have no loop (ordering a long boundary by angle
/// about the centroid is not trustworthy); their ring points count instead.
constexpr std::size_t kMaxLoopCluster = 600;

bool
finite3(const Eigen::Vector3d& p)
{
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

bool
finite3(const Eigen::Vector3f& p)
{
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

/// A record the field can use: estimated, with a finite frame and d1.
bool
usableRecord(const CurvatureRecord& r)
{
  return r.estimated() && finite3(r.u) && finite3(r.v) && finite3(r.w) &&
         finite3(r.d1) && r.w.squaredNorm() > 0.5f;
}

/// Wraps an angle to (-pi, pi].
double
wrapAngle(double a)
{
  a = std::fmod(a, 2.0 * kPi);
  if (a > kPi)
    a -= 2.0 * kPi;
  else if (a <= -kPi)
    a += 2.0 * kPi;
  return a;
}

/// Union-find with path halving.
std::uint32_t
findRoot(std::vector<std::uint32_t>& parent, std::uint32_t a)
{
  while (parent[a] != a) {
    parent[a] = parent[parent[a]];
    a = parent[a];
  }
  return a;
}

void
unite(std::vector<std::uint32_t>& parent, std::uint32_t a, std::uint32_t b)
{
  a = findRoot(parent, a);
  b = findRoot(parent, b);
  if (a == b)
    return;
  if (a < b)
    parent[b] = a;
  else
    parent[a] = b;
}

/// PCA of a set of positions: centroid, axes e0 (largest) e1 e2 (smallest),
/// eigenvalues descending.
struct Pca
{
  Eigen::Vector3d centroid{Eigen::Vector3d::Zero()};
  Eigen::Vector3d e0{Eigen::Vector3d::UnitX()};
  Eigen::Vector3d e1{Eigen::Vector3d::UnitY()};
  Eigen::Vector3d e2{Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d values{Eigen::Vector3d::Zero()};
};

Pca
pcaOf(const std::vector<Eigen::Vector3d>& positions,
      const std::vector<std::uint32_t>& points)
{
  Pca out;
  if (points.empty())
    return out;
  for (std::uint32_t p : points)
    out.centroid += positions[p];
  out.centroid /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::uint32_t p : points) {
    const Eigen::Vector3d d = positions[p] - out.centroid;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  out.values =
      Eigen::Vector3d(eig.eigenvalues()(2), eig.eigenvalues()(1), eig.eigenvalues()(0));
  out.e0 = eig.eigenvectors().col(2);
  out.e1 = eig.eigenvectors().col(1);
  out.e2 = out.e0.cross(out.e1).normalized();
  return out;
}

/// The points and non-umbilic neighbours of every region (members ascending,
/// neighbours ascending and unique).
void
regionMembers(const CurvatureModel& model,
              std::vector<std::vector<std::uint32_t>>& members,
              std::vector<std::vector<std::uint32_t>>& neighbours)
{
  const std::size_t count = model.umbilicRegionCount();
  members.assign(count, {});
  neighbours.assign(count, {});
  for (std::size_t i = 0; i < model.size(); ++i) {
    const std::int32_t r = model.umbilicRegion(i);
    if (r < 0 || static_cast<std::size_t>(r) >= count)
      continue;
    members[static_cast<std::size_t>(r)].push_back(static_cast<std::uint32_t>(i));
    for (std::uint32_t j : model.minimumNeighbourhood(i))
      if (j < model.size() && model.umbilicRegion(j) < 0 && usableRecord(model[j]))
        neighbours[static_cast<std::size_t>(r)].push_back(j);
  }
  for (auto& list : neighbours) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
}

/// The tangent projection of `axis` at a record (of `fallback` when `axis` is
/// almost normal), unit; zero when neither projects.
Eigen::Vector3d
tangentAxis(const CurvatureRecord& r,
            const Eigen::Vector3d& axis,
            const Eigen::Vector3d& fallback)
{
  const Eigen::Vector3d w = r.w.cast<double>().normalized();
  Eigen::Vector3d t = axis - axis.dot(w) * w;
  if (t.norm() < 1e-3)
    t = fallback - fallback.dot(w) * w;
  return t.norm() < 1e-12 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(t.normalized());
}

/// A region's cross at one of its points: d1 = the tangent projection of
/// `axis` (of `fallback` where `axis` is almost normal), or its perpendicular
/// in the tangent plane. The projected line is the same whichever line of the
/// cross is d1, so flipping the normals (which swaps d1 and d2) leaves the
/// cross exactly as it was.
void
setCrossDirection(CurvatureRecord& r,
                  const Eigen::Vector3d& axis,
                  const Eigen::Vector3d& fallback,
                  bool perpendicular)
{
  const Eigen::Vector3d t = tangentAxis(r, axis, fallback);
  if (t.isZero())
    return;
  const Eigen::Vector3d w = r.w.cast<double>().normalized();
  const Eigen::Vector3d d1 =
      perpendicular ? Eigen::Vector3d(w.cross(t).normalized()) : t;
  r.d1 = d1.cast<float>();
  r.d2 = w.cross(d1).normalized().cast<float>();
}

/// How the points' own d1 lie about `axis` (projected per point): the mean
/// of cos(2 a), a the angle between them; positive when d1 is nearer the axis
/// than its perpendicular. Flipping the normals swaps d1 and d2 and so the
/// sign, which keeps a region's choice of d1 independent of the orientation.
double
ownPreference(const CurvatureModel& model,
              const std::vector<std::uint32_t>& pts,
              const Eigen::Vector3d& axis,
              const Eigen::Vector3d& fallback)
{
  double sum = 0.0;
  for (const std::uint32_t p : pts) {
    const CurvatureRecord& r = model[p];
    const Eigen::Vector3d t = tangentAxis(r, axis, fallback);
    const Eigen::Vector3d w = r.w.cast<double>().normalized();
    const Eigen::Vector3d d = r.d1.cast<double>();
    if (t.isZero() || !d.allFinite())
      continue;
    const double a = std::atan2(d.dot(w.cross(t)), d.dot(t));
    sum += std::cos(2.0 * a);
  }
  return pts.empty() ? 0.0 : sum / static_cast<double>(pts.size());
}

/// Twice the line-field index along a closed loop of points, their d1
/// projected on the plane of unit normal `n` with in-plane axes (a, b); the
/// loop is given in order. Returns false when a direction is almost normal to
/// the plane.
bool
loopIndex2(const CurvatureModel& model,
           const std::vector<std::uint32_t>& loop,
           const Eigen::Vector3d& a,
           const Eigen::Vector3d& b,
           const Eigen::Vector3d& n,
           int& twice_index)
{
  double total = 0.0, first = 0.0, previous = 0.0;
  for (std::size_t k = 0; k < loop.size(); ++k) {
    const Eigen::Vector3d d = model[loop[k]].d1.cast<double>();
    const Eigen::Vector3d t = d - d.dot(n) * n;
    if (t.norm() < kMinProjection)
      return false;
    const double psi = 2.0 * std::atan2(t.dot(b), t.dot(a));
    if (k == 0)
      first = psi;
    else
      total += wrapAngle(psi - previous);
    previous = psi;
  }
  total += wrapAngle(first - previous);
  twice_index = static_cast<int>(std::lround(total / (2.0 * kPi)));
  return true;
}

/// Orders `points` by angle about `centre` in the plane (a, b); false when a
/// gap between consecutive angles (cyclically) reaches `max_gap` (the loop
/// does not enclose the centre).
bool
orderAround(const std::vector<Eigen::Vector3d>& positions,
            const Eigen::Vector3d& centre,
            const Eigen::Vector3d& a,
            const Eigen::Vector3d& b,
            std::vector<std::uint32_t>& points,
            double max_gap = kPi)
{
  if (points.size() < 3)
    return false;
  std::vector<std::pair<double, std::uint32_t>> order;
  order.reserve(points.size());
  for (std::uint32_t p : points) {
    const Eigen::Vector3d d = positions[p] - centre;
    order.emplace_back(std::atan2(d.dot(b), d.dot(a)), p);
  }
  std::sort(order.begin(), order.end());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const double next =
        k + 1 < order.size() ? order[k + 1].first : order[0].first + 2.0 * kPi;
    if (next - order[k].first >= max_gap)
      return false;
  }
  for (std::size_t k = 0; k < order.size(); ++k)
    points[k] = order[k].second;
  return true;
}

} // namespace

namespace {

/// The height of `p_j` above the surface fitted at `i` (its tangent plane bent
/// by its shape operator): `w . d + 1/2 t' S t`, `d = p_j - p_i`, `t` its
/// tangent coordinates (`dN = S dp`: the surface falls below the tangent plane
/// where S is positive, with outward normals).
double
surfaceHeight(const std::vector<Eigen::Vector3d>& positions,
              const CurvatureModel& model,
              std::size_t i,
              std::size_t j)
{
  const CurvatureRecord& r = model[i];
  return detail::quadricHeight<double>(positions[j] - positions[i],
                                       r.w.cast<double>(),
                                       r.u.cast<double>(),
                                       r.v.cast<double>(),
                                       r.s_uu,
                                       r.s_uv,
                                       r.s_vv);
}

/// The cloud's robust scale of those heights over the minimum neighbourhoods
/// of the umbilic points (1.4826 times the median), floored at 0.01 h.
double
surfaceScale(const std::vector<Eigen::Vector3d>& positions,
             const CurvatureModel& model,
             const std::vector<std::uint8_t>& umbilic)
{
  std::vector<double> heights;
  for (std::size_t i = 0; i < model.size(); ++i)
    if (umbilic[i])
      for (std::uint32_t j : model.minimumNeighbourhood(i))
        if (j < model.size() && j != i && umbilic[j])
          heights.push_back(std::abs(surfaceHeight(positions, model, i, j)));
  double scale = 0.0;
  if (!heights.empty()) {
    auto mid = heights.begin() + static_cast<std::ptrdiff_t>(heights.size() / 2);
    std::nth_element(heights.begin(), mid, heights.end());
    scale = 1.4826 * *mid;
  }
  return std::max(scale, 0.01 * model.spacing());
}

} // namespace

std::size_t
labelUmbilicRegions(const std::vector<Eigen::Vector3d>& positions,
                    const CurvatureModel& model,
                    std::vector<std::int32_t>& labels,
                    double max_normal_angle,
                    double surface_tolerance,
                    double surface_angle)
{
  const double min_cos =
      std::cos(std::clamp(max_normal_angle, 0.0, 180.0) * kPi / 180.0);
  const std::size_t n = model.size();
  labels.assign(n, -1);
  std::vector<std::uint8_t> umbilic(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const CurvatureRecord& r = model[i];
    umbilic[i] = usableRecord(r) && (r.flags & FLAG_UMBILIC) &&
                 !(r.flags & FLAG_OUTLIER) && i < positions.size() &&
                 finite3(positions[i]);
  }
  const double noise = surface_tolerance > 0.0
                           ? surface_tolerance * surfaceScale(positions, model, umbilic)
                           : 0.0;
  const double slope = std::sin(std::clamp(surface_angle, 0.0, 90.0) * kPi / 180.0);
  auto onSurface = [&](std::size_t i, std::size_t j) {
    if (surface_tolerance <= 0.0)
      return true;
    const double max_height = noise + slope * (positions[j] - positions[i]).norm();
    return std::abs(surfaceHeight(positions, model, i, j)) <= max_height &&
           std::abs(surfaceHeight(positions, model, j, i)) <= max_height;
  };
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    if (!umbilic[i])
      continue;
    const auto ui = static_cast<std::uint32_t>(i);
    for (std::uint32_t j : model.minimumNeighbourhood(i))
      // A flat point and a round (curved umbilic) one belong to different
      // regions: a cube's faces do not join through its rounded corners.
      if (j < n && j != ui && umbilic[j] && model.weight(i, j) > 0.f &&
          ((model[i].flags ^ model[j].flags) & FLAG_FLAT) == 0 &&
          model.weight(j, ui) > 0.f &&
          std::abs(model[i].corrected_normal.cast<double>().normalized().dot(
              model[j].corrected_normal.cast<double>().normalized())) >= min_cos &&
          onSurface(i, j))
        unite(parent, ui, j);
  }
  std::vector<std::int32_t> root_label(n, -1);
  std::int32_t count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!umbilic[i])
      continue;
    const std::uint32_t root = findRoot(parent, static_cast<std::uint32_t>(i));
    if (root_label[root] < 0)
      root_label[root] = count++;
    labels[i] = root_label[root];
  }
  return static_cast<std::size_t>(count);
}

std::vector<UmbilicRegion>
assignUmbilicDirections(const std::vector<Eigen::Vector3d>& positions,
                        CurvatureModel& model,
                        const DirectionFieldOptions& options)
{
  std::vector<std::vector<std::uint32_t>> members, neighbours;
  regionMembers(model, members, neighbours);
  std::vector<UmbilicRegion> regions(members.size());
  for (std::size_t r = 0; r < members.size(); ++r) {
    UmbilicRegion& region = regions[r];
    const auto& pts = members[r];
    const auto& ring = neighbours[r];
    region.label = static_cast<std::int32_t>(r);
    region.size = static_cast<std::uint32_t>(pts.size());
    region.neighbours = static_cast<std::uint32_t>(ring.size());
    region.first = pts.empty() ? 0u : pts.front();
    for (std::uint32_t p : pts)
      region.centroid += positions[p];
    if (!pts.empty())
      region.centroid /= static_cast<double>(pts.size());
    if (pts.size() < std::max<std::size_t>(options.min_region_size, 1)) {
      region.source = UmbilicDirectionSource::Estimate;
      continue;
    }
    std::vector<std::uint32_t> all = pts;
    all.insert(all.end(), ring.begin(), ring.end());
    const Pca pca = pcaOf(positions, all);
    region.spectrum_ratio = pca.values(0) > 0 ? pca.values(1) / pca.values(0) : 1.0;

    // The neighbours' d1 in the PCA plane: means of exp(2 i a) and exp(4 i a).
    std::complex<double> m2(0.0, 0.0), m4(0.0, 0.0);
    std::size_t used = 0;
    for (std::uint32_t b : ring) {
      const Eigen::Vector3d d = model[b].d1.cast<double>();
      const Eigen::Vector3d t = d - d.dot(pca.e2) * pca.e2;
      if (t.norm() < kMinProjection)
        continue;
      const double a = std::atan2(t.dot(pca.e1), t.dot(pca.e0));
      m2 += std::polar(1.0, 2.0 * a);
      m4 += std::polar(1.0, 4.0 * a);
      ++used;
    }
    if (used > 0) {
      m2 /= static_cast<double>(used);
      m4 /= static_cast<double>(used);
    }

    // The spectrum's elongation (0 for a disc, 1 for a line) against the
    // neighbours' agreement on one cross: PCA axes of a near-square region
    // are arbitrary (measured: a cube face trimmed unevenly, ratio 0.79, got
    // diagonal axes) while its ring agrees on the edges' cross.
    const double elongation =
        (1.0 - region.spectrum_ratio) / (1.0 + region.spectrum_ratio);
    const bool ring_decides = used > 0 && std::abs(m4) >= options.boundary_agreement &&
                              std::abs(m4) > elongation;
    Eigen::Vector3d axis, other;
    bool perpendicular = false; // d1 along the perpendicular of `axis`
    if (region.spectrum_ratio <= options.degenerate_ratio && !ring_decides) {
      // The paper's PCA axes; d1 on the one the neighbours' d1 prefer clearly.
      region.source = UmbilicDirectionSource::Pca;
      axis = pca.e0;
      other = pca.e1;
      // The ring's d1 decide when they clearly prefer an axis, else the
      // region's own estimates.
      const double ring = used > 0 ? m2.real() : 0.0;
      perpendicular =
          (std::abs(ring) >= 0.2 ? ring : ownPreference(model, pts, axis, other)) < 0.0;
    } else if (used > 0 && std::abs(m4) >= options.boundary_agreement) {
      region.source = UmbilicDirectionSource::Boundary;
      const double c = std::arg(m4) / 4.0;
      axis = std::cos(c) * pca.e0 + std::sin(c) * pca.e1;
      other = -std::sin(c) * pca.e0 + std::cos(c) * pca.e1;
      // Which line of the cross is d1: the one the neighbours' d1 are nearer.
      perpendicular = (m2 * std::polar(1.0, -2.0 * c)).real() < 0.0;
    } else {
      // The reference: +z projected (+x where the normal is parallel to z),
      // d1 on the line of the cross the region's own estimates prefer.
      region.source = UmbilicDirectionSource::Reference;
      axis = Eigen::Vector3d::UnitZ();
      other = Eigen::Vector3d::UnitX();
      perpendicular = ownPreference(model, pts, axis, other) < 0.0;
    }
    for (std::uint32_t p : pts)
      setCrossDirection(model.record(p), axis, other, perpendicular);
  }
  return regions;
}

namespace {

/// 1. Ring indices: twice the index of the loop of each usable point's
/// minimum neighbourhood (0 where none).
std::vector<std::int8_t>
ringIndices(const std::vector<Eigen::Vector3d>& positions,
            const CurvatureModel& model,
            const std::vector<std::uint8_t>& ok,
            unsigned int threads)
{
  const std::size_t n = ok.size();
  std::vector<std::int8_t> twice_index(n, 0);
  const auto sn = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for num_threads(threads == 0 ? 1 : threads) schedule(dynamic, 512)
  for (std::ptrdiff_t si = 0; si < sn; ++si) {
    const auto i = static_cast<std::size_t>(si);
    if (!ok[i])
      continue;
    const CurvatureRecord& r = model[i];
    const Eigen::Vector3d u = r.u.cast<double>(), v = r.v.cast<double>(),
                          w = r.w.cast<double>().normalized();
    std::vector<std::uint32_t> ring;
    for (std::uint32_t j : model.minimumNeighbourhood(i))
      if (j < n && j != i && ok[j])
        ring.push_back(j);
    std::sort(ring.begin(), ring.end());
    ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
    if (!orderAround(positions, positions[i], u, v, ring))
      continue;
    int twice = 0;
    if (loopIndex2(model, ring, u, v, w, twice))
      twice_index[i] = static_cast<std::int8_t>(std::clamp(twice, -100, 100));
  }
  return twice_index;
}

/// 2. Seeds: points with a non-zero ring index, and the cells (points plus
/// non-umbilic neighbours) of the umbilic regions that get region directions
/// and have neighbours. Resets the regions' loops.
std::vector<std::uint8_t>
singularitySeeds(const CurvatureModel& model,
                 const std::vector<std::int8_t>& twice_index,
                 std::vector<UmbilicRegion>& regions,
                 bool region_cells)
{
  const std::size_t n = twice_index.size();
  std::vector<std::vector<std::uint32_t>> members, neighbours;
  regionMembers(model, members, neighbours);
  std::vector<std::uint8_t> seed(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    seed[i] = twice_index[i] != 0;
  for (std::size_t r = 0; r < regions.size() && r < members.size(); ++r) {
    regions[r].has_loop = false;
    regions[r].loop_index = 0.0;
    if (!region_cells || regions[r].source == UmbilicDirectionSource::Estimate ||
        neighbours[r].empty() || members[r].size() > kMaxCellRegion)
      continue;
    for (std::uint32_t p : members[r])
      seed[p] = 1;
    for (std::uint32_t p : neighbours[r])
      seed[p] = 1;
  }
  return seed;
}

/// The symmetrised minimum-neighbourhood graph of the first `n` points
/// (compressed rows; a pair listed by both ends appears twice).
struct SymmetricGraph
{
  std::vector<std::uint64_t> adj_offsets;
  std::vector<std::uint32_t> adj;
  SymmetricGraph(const CurvatureModel& model, std::size_t n) : adj_offsets(n + 1, 0)
  {
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t j : model.minimumNeighbourhood(i))
        if (j < n && j != i) {
          ++adj_offsets[i + 1];
          ++adj_offsets[j + 1];
        }
    for (std::size_t i = 0; i < n; ++i)
      adj_offsets[i + 1] += adj_offsets[i];
    adj.resize(adj_offsets.back());
    std::vector<std::uint64_t> fill(adj_offsets.begin(), adj_offsets.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t j : model.minimumNeighbourhood(i))
        if (j < n && j != i) {
          adj[fill[i]++] = j;
          adj[fill[j]++] = static_cast<std::uint32_t>(i);
        }
  }
  CurvatureModel::Span<std::uint32_t> neighboursOf(std::size_t i) const
  {
    return CurvatureModel::Span<std::uint32_t>{
        adj.data() + adj_offsets[i],
        static_cast<std::size_t>(adj_offsets[i + 1] - adj_offsets[i])};
  }
};

/// \brief 3. Clusters: the seeds dilated by one ring of `graph` (`member`),
/// connected components of that set (`clusters`, each in ascending order;
/// `cluster_of` per point, -1 outside). `parent` holds the union-find forest.
void
clusterSeeds(const SymmetricGraph& graph,
             const std::vector<std::uint8_t>& seed,
             const std::vector<std::uint8_t>& ok,
             std::vector<std::uint8_t>& member,
             std::vector<std::uint32_t>& parent,
             std::vector<std::int64_t>& cluster_of,
             std::vector<std::vector<std::uint32_t>>& clusters)
{
  const std::size_t n = seed.size();
  member.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!seed[i])
      continue;
    member[i] = 1;
    for (std::uint32_t j : graph.neighboursOf(i))
      if (ok[j])
        member[j] = 1;
  }
  parent.resize(n);
  std::iota(parent.begin(), parent.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    if (!member[i])
      continue;
    for (std::uint32_t j : graph.neighboursOf(i))
      if (member[j])
        unite(parent, static_cast<std::uint32_t>(i), j);
  }
  cluster_of.assign(n, -1);
  clusters.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!member[i])
      continue;
    const std::uint32_t root = findRoot(parent, static_cast<std::uint32_t>(i));
    if (cluster_of[root] < 0) {
      cluster_of[root] = static_cast<std::int64_t>(clusters.size());
      clusters.emplace_back();
    }
    cluster_of[i] = cluster_of[root];
    clusters[static_cast<std::size_t>(cluster_of[root])].push_back(
        static_cast<std::uint32_t>(i));
  }
}

/// The outer neighbours of cluster `pts` (graph neighbours outside the
/// clusters) into `loop`, in order of discovery; false when one of them is not
/// usable (the loop is open). `mark` is scratch, all 0 before and after.
bool
outerNeighbours(const std::vector<std::uint32_t>& pts,
                const SymmetricGraph& graph,
                const std::vector<std::uint8_t>& member,
                const std::vector<std::uint8_t>& ok,
                std::vector<std::uint8_t>& mark,
                std::vector<std::uint32_t>& loop)
{
  loop.clear();
  bool closed = true;
  for (std::uint32_t p : pts) {
    for (std::uint32_t j : graph.neighboursOf(p)) {
      if (member[j])
        continue;
      if (!ok[j]) {
        closed = false;
        continue;
      }
      if (!mark[j]) {
        mark[j] = 1;
        loop.push_back(j);
      }
    }
  }
  for (std::uint32_t j : loop)
    mark[j] = 0;
  return closed;
}

/// The smallest umbilic region among the cluster's points whose directions
/// are not estimated (-1 for none).
std::int32_t
clusterLabel(const std::vector<std::uint32_t>& pts,
             const CurvatureModel& model,
             const std::vector<UmbilicRegion>& regions)
{
  std::int32_t label = -1;
  for (std::uint32_t p : pts) {
    const std::int32_t r = model.umbilicRegion(p);
    if (r >= 0 && static_cast<std::size_t>(r) < regions.size() &&
        regions[static_cast<std::size_t>(r)].source !=
            UmbilicDirectionSource::Estimate &&
        (label < 0 || r < label))
      label = r;
  }
  return label;
}

/// \brief The fallback of a cluster `c` (`pts`) without a loop: its connected
/// ring points with the same non-zero index each count as one singularity
/// (appended to `out`). Resets and reuses the cluster's entries of `parent`.
void
ringSingularities(std::size_t c,
                  const std::vector<std::uint32_t>& pts,
                  const std::vector<Eigen::Vector3d>& positions,
                  const CurvatureModel& model,
                  const SymmetricGraph& graph,
                  const std::vector<std::int8_t>& twice_index,
                  const std::vector<std::int64_t>& cluster_of,
                  std::vector<std::uint32_t>& parent,
                  std::vector<Singularity>& out)
{
  for (std::uint32_t p : pts)
    parent[p] = p;
  for (std::uint32_t p : pts) {
    if (twice_index[p] == 0)
      continue;
    for (std::uint32_t j : graph.neighboursOf(p))
      if (cluster_of[j] == static_cast<std::int64_t>(c) &&
          twice_index[j] == twice_index[p])
        unite(parent, p, j);
  }
  std::vector<std::pair<std::uint32_t, std::size_t>> slots; // root -> out slot
  for (std::uint32_t p : pts) {
    if (twice_index[p] == 0)
      continue;
    const std::uint32_t root = findRoot(parent, p);
    std::size_t slot = out.size();
    for (const auto& rs : slots)
      if (rs.first == root)
        slot = rs.second;
    if (slot == out.size()) {
      slots.emplace_back(root, slot);
      Singularity s;
      s.point = p;
      s.index = 0.5 * twice_index[p];
      s.umbilic_region = model.umbilicRegion(p);
      out.push_back(s);
    }
    out[slot].position += positions[p];
    ++out[slot].points;
  }
  for (const auto& rs : slots)
    out[rs.second].position /= static_cast<double>(out[rs.second].points);
}

} // namespace

std::vector<Singularity>
findSingularities(const std::vector<Eigen::Vector3d>& positions,
                  const CurvatureModel& model,
                  std::vector<UmbilicRegion>& regions,
                  bool region_cells,
                  unsigned int threads,
                  std::vector<std::int8_t>* ring_index)
{
  const std::size_t n = std::min(positions.size(), model.size());
  std::vector<std::uint8_t> ok(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    ok[i] = usableRecord(model[i]) && finite3(positions[i]);

  // 1. Ring indices; 2. seeds; 3. their clusters.
  std::vector<std::int8_t> twice_index = ringIndices(positions, model, ok, threads);
  const std::vector<std::uint8_t> seed =
      singularitySeeds(model, twice_index, regions, region_cells);
  const SymmetricGraph graph(model, n);
  std::vector<std::uint8_t> member;
  std::vector<std::uint32_t> parent;
  std::vector<std::int64_t> cluster_of;
  std::vector<std::vector<std::uint32_t>> clusters;
  clusterSeeds(graph, seed, ok, member, parent, cluster_of, clusters);

  // 4. Each cluster: the index along the loop of its outer neighbours; when
  // there is no such loop, its connected same-index ring points each count.
  std::vector<Singularity> out;
  std::vector<std::uint8_t> mark(n, 0);
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    const auto& pts = clusters[c];
    std::vector<std::uint32_t> loop;
    const bool closed = outerNeighbours(pts, graph, member, ok, mark, loop);
    const std::int32_t label = clusterLabel(pts, model, regions);
    int twice = 0;
    bool resolved = false;
    if (closed && loop.size() >= 3 && pts.size() <= kMaxLoopCluster) {
      std::sort(loop.begin(), loop.end());
      std::vector<std::uint32_t> all = pts;
      all.insert(all.end(), loop.begin(), loop.end());
      const Pca pca = pcaOf(positions, all);
      resolved =
          orderAround(positions, pca.centroid, pca.e0, pca.e1, loop, kMaxLoopGap) &&
          loopIndex2(model, loop, pca.e0, pca.e1, pca.e2, twice);
    }
    if (!resolved) {
      // Fallback: connected ring points with the same non-zero index.
      ringSingularities(
          c, pts, positions, model, graph, twice_index, cluster_of, parent, out);
      continue;
    }
    for (std::uint32_t p : pts) {
      const std::int32_t r = model.umbilicRegion(p);
      if (r >= 0 && static_cast<std::size_t>(r) < regions.size()) {
        regions[static_cast<std::size_t>(r)].has_loop = true;
        regions[static_cast<std::size_t>(r)].loop_index = 0.5 * twice;
      }
    }
    if (twice == 0)
      continue;
    Singularity s;
    s.point = pts.front();
    s.points = static_cast<std::uint32_t>(pts.size());
    s.index = 0.5 * twice;
    s.umbilic_region = label;
    for (std::uint32_t p : pts)
      s.position += positions[p];
    s.position /= static_cast<double>(pts.size());
    out.push_back(s);
  }
  if (ring_index)
    *ring_index = std::move(twice_index);
  return out;
}

// ---- Smoothing energy ------------------------------------------------------

void
DirectionSmoothingEnergy::pairRow(const std::vector<Eigen::Vector3d>& positions,
                                  const CurvatureModel& model,
                                  const std::vector<std::int32_t>& variable,
                                  std::size_t a,
                                  bool fill)
{
  const std::size_t n = variable.size();
  const std::size_t i = points_[a];
  const CurvatureRecord& ri = model[i];
  const Eigen::Vector3d ui = ri.u.cast<double>(), vi = ri.v.cast<double>(),
                        wi = ri.w.cast<double>().normalized();
  const auto idx = model.regionIndices(i);
  const auto wts = model.regionWeights(i);
  std::uint64_t p = fill ? pair_offsets_[a] : 0;
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const std::uint32_t j = idx[k];
    if (!(wts[k] > 0.f) || j == i || j >= n || variable[j] < 0)
      continue;
    const CurvatureRecord& rj = model[j];
    const Eigen::Vector3d uj = rj.u.cast<double>(), vj = rj.v.cast<double>(),
                          wj = rj.w.cast<double>().normalized();
    const Eigen::Vector3d d = positions[i] - positions[j];
    const Eigen::Vector3d ti = d - d.dot(wi) * wi;
    const Eigen::Vector3d tj = -d + d.dot(wj) * wj;
    if (!(ti.norm() > 1e-12) || !(tj.norm() > 1e-12))
      continue;
    if (!fill) {
      ++pair_offsets_[a + 1];
      continue;
    }
    const double phi_ij = std::atan2(ti.dot(vi), ti.dot(ui));
    const double phi_ji = std::atan2(tj.dot(vj), tj.dot(uj));
    pair_j_[p] = static_cast<std::uint32_t>(variable[j]);
    pair_cos_[p] = std::cos(phi_ij - phi_ji);
    pair_sin_[p] = std::sin(phi_ij - phi_ji);
    ++p;
  }
}

DirectionSmoothingEnergy::DirectionSmoothingEnergy(
    const std::vector<Eigen::Vector3d>& positions,
    const CurvatureModel& model,
    const DirectionFieldOptions& options,
    unsigned int threads) :
    alpha_(options.smoothing), threads_(threads == 0 ? 1 : threads)
{
  const std::size_t n = std::min(positions.size(), model.size());
  std::vector<std::int32_t> variable(n, -1);
  const double clamp = std::max(options.anisotropy_clamp, 1.0);
  // The variables numbered in Morton order of their points: every loop over
  // them reads its partners' values, which are then near in memory too (in
  // index order a scan's neighbours are scattered).
  std::vector<std::uint32_t> usable;
  for (std::size_t i = 0; i < n; ++i)
    if (usableRecord(model[i]) && finite3(positions[i]))
      usable.push_back(static_cast<std::uint32_t>(i));
  for (const std::size_t k :
       mortonOrderOf(usable.size(), [&](std::size_t k) -> Eigen::Vector3f {
         return positions[usable[k]].cast<float>();
       })) {
    const std::size_t i = usable[k];
    const CurvatureRecord& r = model[i];
    variable[i] = static_cast<std::int32_t>(points_.size());
    points_.push_back(static_cast<std::uint32_t>(i));
    const Eigen::Vector3d d1 = r.d1.cast<double>();
    theta0_.push_back(
        std::atan2(d1.dot(r.v.cast<double>()), d1.dot(r.u.cast<double>())));
    const double a1 = std::abs(static_cast<double>(r.k1));
    const double a2 = std::abs(static_cast<double>(r.k2));
    const double big = std::max(a1, a2), small = std::min(a1, a2);
    double c = clamp;
    if (!std::isfinite(big))
      c = 1.0;
    else if (small > 0.0)
      c = std::clamp(big / small, 1.0, clamp);
    else if (big == 0.0)
      c = 1.0;
    data_weight_.push_back((1.0 - alpha_) * c);
  }
  // Each variable's own pairs: counted, then filled at their offsets, each row
  // on its own (the same rows for any number of threads).
  const auto nv = static_cast<std::ptrdiff_t>(points_.size());
  pair_offsets_.assign(points_.size() + 1, 0);
  for (int fill = 0; fill < 2; ++fill) {
    if (fill) {
      for (std::size_t a = 0; a < points_.size(); ++a)
        pair_offsets_[a + 1] += pair_offsets_[a];
      if (pair_offsets_.back() > std::numeric_limits<PairIndex>::max()) {
        // More pairs than 32-bit pair indices hold: no energy (usable() false).
        too_many_pairs_ = true;
        points_.clear();
        theta0_.clear();
        data_weight_.clear();
        pair_offsets_.assign(1, 0);
        return;
      }
      pair_j_.resize(pair_offsets_.back());
      pair_cos_.resize(pair_offsets_.back());
      pair_sin_.resize(pair_offsets_.back());
    }
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 256)
    for (std::ptrdiff_t sa = 0; sa < nv; ++sa)
      pairRow(positions, model, variable, static_cast<std::size_t>(sa), fill != 0);
  }
  // Incoming pairs of each variable, in pair order (a fixed order).
  in_offsets_.assign(points_.size() + 1, 0);
  for (std::uint32_t b : pair_j_)
    ++in_offsets_[static_cast<std::size_t>(b) + 1];
  for (std::size_t a = 0; a < points_.size(); ++a)
    in_offsets_[a + 1] += in_offsets_[a];
  in_pairs_.resize(in_offsets_.back());
  std::vector<std::uint64_t> fill(in_offsets_.begin(), in_offsets_.end() - 1);
  for (std::size_t p = 0; p < pair_j_.size(); ++p)
    in_pairs_[fill[pair_j_[p]]++] = static_cast<PairIndex>(p);
  energy_.assign(points_.size(), 0.0);
  gradient_own_.assign(points_.size(), 0.0);
  sin_.assign(points_.size(), 0.0);
  cos_.assign(points_.size(), 0.0);
  pair_gradient_.assign(pair_j_.size(), 0.0);
}

bool
DirectionSmoothingEnergy::evaluate(const double* x,
                                   double* cost,
                                   double* gradient) const
{
  const auto nv = static_cast<std::ptrdiff_t>(points_.size());
  const double alpha = alpha_;
  const bool want_gradient = gradient != nullptr;
#pragma omp parallel num_threads(threads_)
  {
#pragma omp for schedule(static)
    for (std::ptrdiff_t sa = 0; sa < nv; ++sa) {
      const auto a = static_cast<std::size_t>(sa);
      sin_[a] = std::sin(x[a]);
      cos_[a] = std::cos(x[a]);
    }
    // Own pairs: energy, d/dtheta_i, and d/dq kept for the partner. With q =
    // theta_i - theta_j - psi, sin q and cos q come from the angles' sines and
    // cosines and the pair's fixed cos psi, sin psi (no trigonometry per pair).
#pragma omp for schedule(static)
    for (std::ptrdiff_t sa = 0; sa < nv; ++sa) {
      const auto a = static_cast<std::size_t>(sa);
      const double dt = x[a] - theta0_[a];
      const double s = std::sin(dt), c = std::cos(dt);
      double e = data_weight_[a] * s * s;
      double g = 2.0 * data_weight_[a] * s * c;
      const double si = sin_[a], ci = cos_[a];
      for (std::uint64_t p = pair_offsets_[a]; p < pair_offsets_[a + 1]; ++p) {
        const std::uint32_t b = pair_j_[p];
        const double sd = si * cos_[b] - ci * sin_[b]; // sin(theta_i - theta_j)
        const double cd = ci * cos_[b] + si * sin_[b]; // cos(theta_i - theta_j)
        const double sq = sd * pair_cos_[p] - cd * pair_sin_[p];
        const double cq = cd * pair_cos_[p] + sd * pair_sin_[p];
        e += alpha * sq * sq;
        const double dq = 2.0 * alpha * sq * cq; // d(alpha sin^2 q)/dq
        g += dq;
        pair_gradient_[p] = dq;
      }
      energy_[a] = e;
      gradient_own_[a] = g;
    }
    // Gather: q depends on -theta_j, in a fixed order per variable.
    if (want_gradient) {
#pragma omp for schedule(static)
      for (std::ptrdiff_t sa = 0; sa < nv; ++sa) {
        const auto a = static_cast<std::size_t>(sa);
        double g = gradient_own_[a];
        for (std::uint64_t k = in_offsets_[a]; k < in_offsets_[a + 1]; ++k)
          g -= pair_gradient_[in_pairs_[k]];
        gradient[a] = g;
      }
    }
  }
  double total = 0.0;
  for (double e : energy_)
    total += e;
  if (cost)
    *cost = total;
  return std::isfinite(total);
}

void
DirectionSmoothingEnergy::apply(const double* x, CurvatureModel& model) const
{
  for (std::size_t a = 0; a < points_.size(); ++a) {
    CurvatureRecord& r = model.record(points_[a]);
    const Eigen::Vector3d u = r.u.cast<double>(), v = r.v.cast<double>(),
                          w = r.w.cast<double>().normalized();
    const Eigen::Vector3d d1 = (std::cos(x[a]) * u + std::sin(x[a]) * v).normalized();
    r.d1 = d1.cast<float>();
    r.d2 = w.cross(d1).normalized().cast<float>();
  }
}

DirectionSmoothingResult
solveDirectionSmoothing(const DirectionSmoothingEnergy& energy,
                        const DirectionFieldOptions& options,
                        std::vector<double>& x,
                        const std::function<bool(double)>& progress)
{
  return minimizeEnergy(energy, options, false, x, progress);
}

void
checkOptions(const DirectionFieldOptions& o, OptionCheck& check)
{
  check.atLeast("min_region_size", static_cast<double>(o.min_region_size), 1);
  check.inRange("region_normal_angle", o.region_normal_angle, 0.0, 180.0);
  check.nonNegative("region_surface_tolerance", o.region_surface_tolerance);
  check.inRange("region_surface_angle", o.region_surface_angle, 0.0, 90.0);
  check.inRange("degenerate_ratio", o.degenerate_ratio, 0.0, 1.0);
  check.inRange("boundary_agreement", o.boundary_agreement, 0.0, 1.0);
  check.inRange("smoothing", o.smoothing, 0.0, 1.0, true);
  check.atLeast("anisotropy_clamp", o.anisotropy_clamp, 1.0);
  check.atLeast("max_iterations", o.max_iterations, 0);
  check.nonNegative("function_tolerance", o.function_tolerance);
  check.nonNegative("gradient_tolerance", o.gradient_tolerance);
  check.nonNegative("parameter_tolerance", o.parameter_tolerance);
  check.atLeast("lbfgs_rank", o.lbfgs_rank, 1);
  checkOptions(o.curvature_options, check, "curvature_options.");
}

} // namespace detail
} // namespace locus

#ifndef PCL_NO_PRECOMPILE
#include <pcl/impl/instantiate.hpp>
#include <pcl/point_types.h>

// clang-format off
PCL_INSTANTIATE(PrincipalDirectionField,
                (pcl::PointNormal)(pcl::PointXYZRGBNormal)(locus::PointCurvature))
// clang-format on
#endif
