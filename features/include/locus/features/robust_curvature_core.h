/// \file robust_curvature_core.h
/// \brief The per-point mathematics of RobustCurvatureEstimation (paper
/// section 3), on plain arrays: minimum neighbourhood, sample equation, IRLS
/// with Geman-McClure weights, corrected normal. Compiled once; the PCL class
/// gathers neighbourhoods and calls these.
/// \ingroup features
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/local_frame.h>
#include <locus/common/robust_statistics.h>
#include <locus/features/robust_curvature_options.h>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <vector>

namespace locus {

namespace detail {

/// At most this many operating-region points (the nearest) enter a fit: a
/// safeguard that bounds the O(m^2) pairs on pathological inputs (heavy
/// duplication, outliers far off the surface, a huge region factor); far above
/// the ~40 points of a 3 h_i region on a uniform sample. The umbilic test
/// across scales scales it with the area of its largest region.
constexpr std::size_t kMaxRegionPoints = 192;
/// The cap of the widest region (pair endpoints are 16-bit).
constexpr double kMaxWideRegionPoints = 8192.0;

/// The neighbours a region search keeps for a region of at most
/// `max_points` (the centre included): the nearest max_points plus a margin
/// (see regionSearchIsExact).
inline std::size_t
regionSearchLimit(std::size_t max_points)
{
  return max_points + max_points / 8 + 16;
}

/// True when a search that kept only the nearest points (ranked by its float
/// squared distances, the largest kept being `float_cutoff`) holds the
/// region's neighbours up to the one at the exact (double) squared distance
/// `last_d2` in their exact order: that one is nearer than any point the
/// search left out could be, with room for float rounding.
inline bool
regionSearchIsExact(double last_d2, double float_cutoff)
{
  return last_d2 < float_cutoff * (1.0 - 1e-5);
}

/// The curvature tensor T = F S F^T of an estimated record (F = [u v], S its
/// shape operator): a later pass's starting point.
inline Eigen::Matrix3d
recordTensor(const CurvatureRecord& rec)
{
  Eigen::Matrix<double, 3, 2> F;
  F.col(0) = rec.u.cast<double>();
  F.col(1) = rec.v.cast<double>();
  Eigen::Matrix2d S;
  S << rec.s_uu, rec.s_uv, rec.s_uv, rec.s_vv;
  return F * S * F.transpose();
}

/// Neighbour data of one point, relative to the centre (double precision).
struct Neighbour
{
  Eigen::Vector3d p; ///< position minus the centre position
  Eigen::Vector3d n; ///< unit normal
  std::uint32_t index;
};

/// A neighbour's sort key: squared distance to the centre, cloud index (ties).
struct DistanceKey
{
  double d2;
  std::uint32_t index;
};

/// \brief Sorts `keys` by (d2, index), exactly as std::sort with that order
/// would (the order is total, so the result is the same), in expected linear
/// time for a neighbourhood: keys are first spread over buckets of equal
/// squared-distance width (equal counts on a uniformly sampled surface, whose
/// area grows with the squared radius), then each bucket is sorted. `spare`
/// and `counts` are scratch buffers.
LOCUS_EXPORTS void sortByDistance(std::vector<DistanceKey>& keys,
                                  std::vector<DistanceKey>& spare,
                                  std::vector<std::uint32_t>& counts);

/// \brief Scratch buffers reused across points (one per thread): after the
/// first few points the per-point work allocates nothing.
/// \details Samples are stored as structure of arrays (one contiguous array
/// per coordinate) so that the IRLS loops stream through memory.
struct CurvatureWorkspace
{
  std::vector<double> ax, ay;        ///< projected dp per sample
  std::vector<double> bx, by, bz;    ///< dn in the frame per sample
  std::vector<double> geo;           ///< geometric weight per sample
  std::vector<double> w;             ///< combined weight per sample
  std::vector<double> gm;            ///< Geman-McClure weight (0 trimmed)
  std::vector<double> r;             ///< residuals
  std::vector<double> scratch;       ///< for the median
  std::vector<std::uint16_t> pj, pk; ///< pair endpoints (region positions)
  std::vector<Neighbour> minimum;    ///< the minimum neighbourhood + centre
  std::vector<double> acc;           ///< per-point weight sums
  std::vector<int> chosen;           ///< minimum-neighbourhood positions
  /// Per-point coordinates in the frame (position, normal, squared distance).
  std::vector<double> qx, qy, qd2, mx, my, mz;
  /// Pair midpoints in the frame per sample (the first-order tensor's).
  std::vector<double> cu, cv;
  /// Per-rung final weights of the scale ladder (selectScale), rung after
  /// rung in one array.
  std::vector<double> keep_w, keep_gm;
  std::size_t size() const { return ax.size(); }
  /// Set by the caller before a point's estimate: with select_scale, the
  /// operating region this point must use, in h_i (an earlier pass's choice,
  /// smoothed); 0 = choose it.
  double fixed_factor{0.0};
  /// Set by the caller: an earlier pass's residual scale of this point (a
  /// hint that speeds the first median up; 0 = none).
  double sigma_hint{0.0};
  void clearSamples();
};

/// \brief Tangent basis with `u` along the projection of the nearest candidate
/// (the sectors then turn with the cloud: rotation-equivariant, independent of
/// the world axes); falls back to tangentBasis when no candidate projects.
LOCUS_EXPORTS void alignedTangentBasis(const Eigen::Vector3d& w,
                                       const std::vector<Neighbour>& candidates,
                                       Eigen::Vector3d& u,
                                       Eigen::Vector3d& v);

/// \brief The 60-degree sector (0-5) of the tangent-plane direction `(x, y)`,
/// `(x, y) != 0`: sector `s` holds the angles `[s pi/3 - pi/6, s pi/3 + pi/6)`
/// from `u`, as `floor((atan2(y, x) + pi/6) / (pi/3))` wrapped (sector 3 also
/// holds the angle pi). Decided by the signs of the direction against the
/// three sector boundary lines, which gives the atan2 formula's sector, digit
/// for digit, wherever the direction is more than 1e-9 of its size from a
/// boundary; nearer one (or for subnormal directions) it evaluates the formula.
LOCUS_EXPORTS int tangentSector(double x, double y);

/// \brief Six-sector minimum neighbourhood.
/// \param candidates neighbours sorted by distance (centre excluded)
/// \param w centre normal; \param threshold sector-emptiness radius (absolute)
/// \param chosen positions in `candidates` of the chosen points (<= 6)
/// \return true when two or more contiguous sectors are empty (boundary)
LOCUS_EXPORTS bool minimumNeighbourhood(const std::vector<Neighbour>& candidates,
                                        const Eigen::Vector3d& u,
                                        const Eigen::Vector3d& v,
                                        double threshold,
                                        std::vector<int>& chosen);

/// Result of the robust fit at one point.
struct FitResult
{
  bool ok{false};
  Eigen::Matrix<double, 3, 2> G{Eigen::Matrix<double, 3, 2>::Zero()};
  double sigma{0.0};
  double confidence{0.0};
  int iterations{0};
};

/// The first-order tensor of a fit (RobustCurvatureOptions::first_order):
/// `dn = C phi`, `phi = (a_u, a_v, m_u a_u, m_u a_v, m_v a_u, m_v a_v)` for a
/// sample's projected `dp = a` and midpoint `m`; the first two columns are the
/// tensor `G` at the centre.
using FirstOrderTensor = Eigen::Matrix<double, 3, 6>;

/// \brief The IRLS of the first-order tensor model over the samples in `ws`
/// (built by buildSamples), started from the constant fit `fit`, with the
/// same weights, scale and trimming rules as robustFit. On success `fit`
/// holds the centre tensor, scale, confidence and iterations, `ws.w` and
/// `ws.gm` its final weights, and `C` the whole model; false (and `fit`, `ws`
/// unchanged in meaning) when the first-order system is degenerate (the
/// midpoints do not span the plane). `normal_matrix`, when given, receives
/// the 6x6 normal matrix at the final weights.
LOCUS_EXPORTS bool firstOrderFit(const RobustCurvatureOptions& opt,
                                 CurvatureWorkspace& ws,
                                 FitResult& fit,
                                 FirstOrderTensor& C,
                                 Eigen::Matrix<double, 6, 6>* normal_matrix = nullptr);

/// \brief Least squares (weights `w`, or all 1 when null) of the sample
/// equation over the samples in `ws`; false when the system is degenerate.
LOCUS_EXPORTS bool solveSampleEquation(const CurvatureWorkspace& ws,
                                       const double* w,
                                       SampleEquation equation,
                                       Eigen::Matrix<double, 3, 2>& G);

/// Which pairs buildSamples keeps when there are more than `max_pairs`.
enum class PairSubset
{
  /// Every stride-th pair of the j-major pair list (the fixed region's).
  Strided,
  /// The pairs whose hash of their region positions `(j, k)` falls below
  /// `max_pairs / (all pairs)`: a uniform subset like the stride, but nested
  /// across radii (a pair kept in a larger region, at a lower rate, is kept
  /// in every smaller one that holds both points), so the scale ladder's
  /// nested estimates share their samples. Depends on the distance ranks
  /// only: deterministic and shuffle-invariant.
  Hashed
};

/// \brief Fills the samples of the pairs among the first `count` of `points`
/// (positions relative to the centre), in the frame (u, v, w), at most about
/// `max_pairs` of them (0 = all) chosen by `subset`. Pairs with coincident
/// points are skipped. `h_i` sets the geometric-weight floor.
LOCUS_EXPORTS void buildSamples(const std::vector<Neighbour>& points,
                                std::size_t count,
                                const Eigen::Vector3d& u,
                                const Eigen::Vector3d& v,
                                const Eigen::Vector3d& w,
                                double h_i,
                                double geometric_floor,
                                std::size_t max_pairs,
                                CurvatureWorkspace& ws,
                                PairSubset subset = PairSubset::Strided);

/// \brief IRLS with Geman-McClure weights from the initial guess `G` over
/// the first `ws.size()` samples. With `fixed_sigma > 0` the residual scale
/// is that value (pooled from a larger fit) instead of each iteration's
/// 1.4826 median residual. `median_hint` (> 0), a close guess of the first
/// median residual, speeds its selection up (the result is the same).
LOCUS_EXPORTS FitResult robustFit(const Eigen::Matrix<double, 3, 2>& initial,
                                  const RobustCurvatureOptions& opt,
                                  CurvatureWorkspace& ws,
                                  double fixed_sigma = 0.0,
                                  double median_hint = 0.0);

/// \brief The same median of `values` (not reordered; `buffer` is scratch),
/// found faster when `hint` (> 0) is close to it: one branch-free sweep splits
/// the values into those below, within and above `hint (1 +- band)`, and the
/// selection runs on the part that holds each middle rank (the band alone
/// when the hint is good).
LOCUS_EXPORTS double medianNear(const double* values,
                                std::size_t n,
                                double hint,
                                double band,
                                std::vector<double>& buffer);

/// \brief The median of the square roots of `squares` (>= 0; not reordered),
/// as medianNear with `hint` and `band` on the roots: the residual norms' median
/// from their squares, one square root per middle value.
LOCUS_EXPORTS double medianRootNear(const double* squares,
                                    std::size_t n,
                                    double hint,
                                    double band,
                                    std::vector<double>& buffer);

/// \brief Second half of estimatePoint once the candidates are known
/// (non-template). `region` holds the points within the largest radius the
/// fit may use, the centre first, then sorted by distance; the fit uses a
/// prefix of it, whose length is returned in `used` (0 on failure). `prior`
/// (optional) is a previous estimate of the 3D normal-derivative tensor
/// (dn = T dp) that starts the IRLS instead of the least-squares fit over the
/// minimum neighbourhood (later passes start from the previous pass). Only a
/// `final_pass` computes the covariance of S (CurvatureRecord::s_cov) and so
/// the umbilic and flat flags: an earlier pass's are never read.
LOCUS_EXPORTS bool estimateFromRegion(const Eigen::Vector3d& w,
                                      const Eigen::Vector3d& u,
                                      const Eigen::Vector3d& v,
                                      std::uint32_t centre_index,
                                      const std::vector<Neighbour>& candidates,
                                      const std::vector<int>& chosen,
                                      const Eigen::Matrix3d* prior,
                                      bool boundary,
                                      double h_i,
                                      const std::vector<Neighbour>& region,
                                      double spacing,
                                      const RobustCurvatureOptions& opt,
                                      CurvatureWorkspace& ws,
                                      CurvatureRecord& record,
                                      std::size_t& used,
                                      std::vector<float>& region_weights,
                                      bool final_pass = true);

/// The number of scales the significance rule tests (1 + the growth steps
/// from region_factor to umbilic_max_factor); each test runs at the
/// Bonferroni level `1 - (1 - confidence) / scales`.
LOCUS_EXPORTS int significanceScales(const RobustCurvatureOptions& opt);

/// \brief The umbilic and flat flags (FLAG_UMBILIC, FLAG_FLAT) of a record
/// with its curvatures and covariance set, by `opt.umbilic_rule` (point by
/// point; the estimator then settles small regions, see
/// settleUmbilicComponents). A flat point is umbilic too; a point whose
/// covariance is unknown is umbilic (its directions cannot be trusted).
LOCUS_EXPORTS std::uint32_t shapeFlags(const CurvatureRecord& record,
                                       double spacing,
                                       const RobustCurvatureOptions& opt);

/// \brief Settles the umbilic flags by region (significance rule): over the
/// graph of the minimum neighbourhoods (made symmetric), a connected set of
/// umbilic points, or of non-umbilic points, with fewer than `min_component`
/// points takes the other label when every neighbour it has carries it
/// (decided on the point-by-point labels, so the result does not depend on
/// the order); then the same for the flat flag (a point made flat is made
/// umbilic, one made non-umbilic is made non-flat). A test at probability p calls about
/// 1 - p of the points of a round surface anisotropic by chance, as isolated specks;
/// this removes them (and isolated umbilic specks on a clearly anisotropic surface).
/// \param position_of the model record of each surface point (-1 = none)
/// \return the number of flag changes
LOCUS_EXPORTS std::size_t
settleUmbilicComponents(CurvatureModel& model,
                        const std::vector<std::int64_t>& position_of,
                        std::size_t min_component);

/// \brief The significance rule across scales
/// (RobustCurvatureOptions::umbilic_max_factor): when `record` is umbilic or
/// flat over its operating region (the first `used` points of `region`),
/// fits over regions grown by `umbilic_growth` up to `umbilic_max_factor h_i`
/// while each wider fit agrees with the narrower one within its error, and
/// clears each flag some scale contradicts. Only the flags change.
/// `region` holds the operating region first (sorted, the centre first).
/// `search(radius, region)` fills it with the points within a radius (as
/// `region_of` of estimatePoint, at most the same number of points each
/// time) and returns true when it holds that most, so that a wider search
/// would find the same points; it is called only as far as the test goes (a
/// little beyond each scale's radius, as the search's cut is in float). An
/// empty `search`: `region` already holds every point within
/// `umbilic_max_factor h_i`.
using WideRegionSearch = std::function<bool(double, std::vector<Neighbour>&)>;
LOCUS_EXPORTS void widenShapeTest(std::vector<Neighbour>& region,
                                  const WideRegionSearch& search,
                                  std::size_t used,
                                  double h_i,
                                  double spacing,
                                  const RobustCurvatureOptions& opt,
                                  CurvatureWorkspace& ws,
                                  CurvatureRecord& record);

/// The largest operating-region radius the options may use, in h_i.
inline double
maxRegionFactor(const RobustCurvatureOptions& opt)
{
  return opt.select_scale ? std::max(opt.scale_max_factor, opt.region_factor)
                          : opt.region_factor;
}

/// \brief The frame, minimum neighbourhood and local base of one point.
/// \return false when the normal is unusable or fewer than two candidates
/// project into the tangent plane.
LOCUS_EXPORTS bool localFrame(const Eigen::Vector3d& normal,
                              const std::vector<Neighbour>& candidates,
                              double boundary_threshold,
                              Eigen::Vector3d& w,
                              Eigen::Vector3d& u,
                              Eigen::Vector3d& v,
                              std::vector<int>& chosen,
                              bool& boundary,
                              double& h_i);

/// \brief The whole estimate at one point.
/// \param candidates k-NN candidates (relative, sorted by distance, centre out)
/// \param region_of callback `(radius, out, max_points)` filling the region
///        of a radius (relative positions, the centre first with p = 0, then
///        sorted by distance; at most max_points)
/// \param prior optional starting tensor (see estimateFromRegion)
/// \param spacing the cloud's h
/// \param record out: the curvature record
/// \param minimum out: cloud indices of the minimum neighbourhood
/// \param region_indices, region_weights out: w_i[p_j] normalised to sum 1
/// \param final_pass run the umbilic test across scales (the flags of earlier
///        passes are not used)
template <typename RegionFn>
bool
estimatePoint(const Eigen::Vector3d& normal,
              std::uint32_t centre_index,
              const std::vector<Neighbour>& candidates,
              RegionFn&& region_of,
              const Eigen::Matrix3d* prior,
              double spacing,
              const RobustCurvatureOptions& opt,
              CurvatureWorkspace& ws,
              std::vector<Neighbour>& region,
              CurvatureRecord& record,
              std::vector<std::uint32_t>& minimum,
              std::vector<std::uint32_t>& region_indices,
              std::vector<float>& region_weights,
              bool final_pass = true)
{
  record = CurvatureRecord();
  minimum.clear();
  region_indices.clear();
  region_weights.clear();
  Eigen::Vector3d w, u, v;
  bool boundary = false;
  double h_i = 0.0;
  if (!localFrame(normal,
                  candidates,
                  opt.boundary_radius * spacing,
                  w,
                  u,
                  v,
                  ws.chosen,
                  boundary,
                  h_i))
    return false;
  minimum.reserve(ws.chosen.size()); // exact sizes: these rows are kept
  for (int c : ws.chosen)
    minimum.push_back(candidates[static_cast<std::size_t>(c)].index);
  region_of(maxRegionFactor(opt) * h_i, region, kMaxRegionPoints);
  std::size_t used = 0;
  if (!estimateFromRegion(w,
                          u,
                          v,
                          centre_index,
                          candidates,
                          ws.chosen,
                          prior,
                          boundary,
                          h_i,
                          region,
                          spacing,
                          opt,
                          ws,
                          record,
                          used,
                          region_weights,
                          final_pass))
    return false;
  region_indices.reserve(used);
  for (std::size_t j = 0; j < used; ++j)
    region_indices.push_back(region[j].index);
  if (final_pass && opt.umbilic_rule == UmbilicRule::Significance &&
      (record.flags & (FLAG_UMBILIC | FLAG_FLAT)) &&
      opt.umbilic_max_factor * h_i > region[used - 1].p.norm()) {
    const double grow = opt.umbilic_max_factor / maxRegionFactor(opt);
    const auto cap = static_cast<std::size_t>(
        std::min(kMaxRegionPoints * grow * grow, kMaxWideRegionPoints));
    const auto search = [&](double radius, std::vector<Neighbour>& out) {
      region_of(radius, out, cap);
      return out.size() >= cap;
    };
    widenShapeTest(region,
                   grow > 1.0 ? WideRegionSearch(search) : WideRegionSearch(),
                   used,
                   h_i,
                   spacing,
                   opt,
                   ws,
                   record);
  }
  return true;
}

} // namespace detail
} // namespace locus
