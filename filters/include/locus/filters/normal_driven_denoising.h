/// \file normal_driven_denoising.h
/// \brief NormalDrivenDenoising: points moved so that the triangles of their
/// neighbourhood fans agree with the robustly corrected normals (paper section
/// 4.2), the global energy minimised with Ceres' L-BFGS.
/// \ingroup filters
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/features/robust_curvature_core.h>
#include <locus/filters/lbfgs.h>

#include <pcl/filters/filter.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace locus {

/// The variables of the denoising energy.
enum class DenoisingMotion
{
  /// Every coordinate of every free point (3 per point): the paper's.
  Free,
  /// Each free point moves along its target normal (`n_i'` or its
  /// crease-aware choice) of the outer iteration (1 per point; extension): no
  /// tangential drift by construction.
  AlongNormal,
  /// Every coordinate, in the frame of the target normal, each one bounded
  /// smoothly: `q = p0 + h (bt tanh(x_u / bt) u + bt tanh(x_v / bt) v + bn
  /// tanh(x_n / bn) n)` (extension): tangential drift under `sqrt(2) bt` h by
  /// construction, motion along the normal under `bn` h.
  Bounded
};

/// \brief Options of the denoising energy and of its solver (see
/// NormalDrivenDenoising for their meaning; the class has a setter for each).
struct NormalDenoisingOptions
{
  /// Smoothing of the square root at zero: `phi(x) = (x^2 + eps^2)^(1/4) -
  /// sqrt(eps)` with `x = |n_i' - s t|` (dimensionless; about an angle in rad).
  double epsilon{0.01};
  /// Triangles with an area below this many `h_i^2` are down-weighted by a
  /// smooth ramp (weight 0 at area 0, 1 from this area on).
  double degenerate_area{0.001};
  /// Fan triangles: pairs of the minimum neighbourhood whose directions,
  /// projected on the tangent plane of `n_i'`, are this far apart at `p_i`
  /// (degrees).
  double min_angle{20.0};
  double max_angle{160.0};
  /// L-BFGS iteration cap per outer iteration (Ceres' default 50).
  int max_iterations{50};
  /// Ceres' function tolerance (relative decrease of the energy; default 1e-6).
  double function_tolerance{1e-6};
  /// Ceres' gradient tolerance (on the gradient in units of the spacing h).
  double gradient_tolerance{1e-10};
  /// Ceres' parameter tolerance (relative step; default 1e-8).
  double parameter_tolerance{1e-8};
  /// L-BFGS rank (Ceres' max_lbfgs_rank; default 20).
  int lbfgs_rank{20};
  /// Outer iterations: each one after the first re-estimates the minimum
  /// neighbourhoods and corrected normals on the moved points (default 3;
  /// the paper: 1).
  int outer_iterations{3};
  /// Weight each triangle by how much the robust fit at `p_i` used its two
  /// neighbours (extension; default false): `c_j = min(1, w_i[q_j] / (0.25
  /// mean_j w_i))`, `a_ijk *= c_j c_k`.
  bool use_fit_weights{false};
  /// Neighbours whose corrected normal is more than this many degrees from
  /// `n_i'` take no part in `p_i`'s fan (weight ramping smoothly from 1 at half
  /// the angle to 0; extension; 0 = off).
  double normal_gate_degrees{0.0};
  /// How the points may move (default DenoisingMotion::Bounded; the paper's
  /// is DenoisingMotion::Free).
  DenoisingMotion motion{DenoisingMotion::Bounded};
  /// DenoisingMotion::Bounded: tangential bound `bt` in h.
  double tangent_bound{0.3};
  /// DenoisingMotion::Bounded: normal bound `bn` in h; 0 = automatic, four
  /// robust noise scales (at least one h).
  double normal_bound{0.0};
  /// Crease-aware targets and fans (deviation, default on; see
  /// NormalDrivenDenoising): a centre takes the candidate among its own and
  /// its nearest region points' normals whose plane through those points fits
  /// best (Geman-McClure score), and its fan keeps only the neighbours that
  /// plane supports.
  bool crease_targets{true};
  /// Residual, in robust noise scales, beyond which a neighbour is not
  /// supported by the centre's plane (crease_targets).
  double support_scales{3.0};
  /// Rounds of the crease-aware choice (each one choosing among the previous
  /// round's targets).
  int crease_rounds{4};
  /// A neighbour's normal replaces the centre's own only when its score is
  /// lower by this fraction (crease_targets; 0: any better score;
  /// crease_zone_margin in a crease zone).
  double crease_margin{0.1};
  /// When positive, only centres whose own plane's mean Geman-McClure misfit
  /// exceeds this many times the lower quartile over centres look for another
  /// normal, and only their fans are cut to the supported neighbours
  /// (crease_targets; 0: every centre).
  double crease_gate{1.5};
  /// When positive, also only centres whose region the fitted quadric (stage
  /// 1's tensor) leaves a mean Geman-McClure misfit of more than this many
  /// times pure noise's (0.344) look for another normal: a smooth or clean
  /// patch, which the quadric explains, keeps its corrected normal
  /// (crease_targets; default 0 = off; with crease_gate 0 it keeps a clean
  /// sphere still).
  double crease_quadric_gate{0.0};
  /// An edge point (two faces) needs at least this share of its local set
  /// within crease_line_band noise scales (at least h) of its faces' line: a
  /// sharp edge has
  /// points on its line, while a rounded edge (a fillet), which two planes
  /// also explain, leaves it empty, its surface a sagitta away (0: no test).
  double crease_line_share{0.2};
  /// See crease_line_share.
  double crease_line_band{2.0};
  /// Crease zones: after each outer iteration the coherent edge points (those
  /// with at least crease_zone_support edge points in their operating region
  /// whose lines run within crease_zone_angle of theirs and pass within the
  /// support band of their line), grown crease_zone_hops times by the
  /// operating regions, mark the crease zone of the next one (the first outer
  /// iteration's comes from a trial energy on the input). In a zone every
  /// centre makes the crease-aware choice (no crease_gate; crease_quadric_gate
  /// still applies) with crease_zone_margin, and a coherent edge point's final
  /// snap is limited by crease_snap_reach only, not crease_snap_limit. An
  /// isolated edge point on a noisy smooth patch marks nothing (crease_targets;
  /// default on).
  bool crease_zones{true};
  /// See crease_zones.
  int crease_zone_support{3};
  /// See crease_zones (degrees).
  double crease_zone_angle{20.0};
  /// See crease_zones.
  double crease_zone_margin{0.0};
  /// The zone: the coherent edge points grown this many times by the
  /// operating regions (crease_zones).
  int crease_zone_hops{2};
  /// The crease-aware choice, the refit and the two-plane test use the
  /// centre's `K` nearest region points, `K = crease_points * max(1, (s /
  /// (crease_points_noise h))^2)`: a local set, so that near a crease it holds
  /// little of the other face, grown with the noise so that the plane's
  /// noise-limited normal stays as precise as at `s = crease_points_noise h`
  /// (0: the whole operating region).
  int crease_points{38};
  /// See crease_points.
  double crease_points_noise{0.6};
  /// Crease-aware candidate planes pass through the centre (their offset
  /// limited to 2 noise scales) instead of taking the median height of the
  /// region: the median follows the region's majority face, which near an edge
  /// is often the other face (crease_targets; default on).
  bool crease_anchor{true};
  /// The chosen candidate plane is refitted to the region by a robust
  /// (Geman-McClure weighted) plane fit, so that a target is a face's fitted
  /// normal rather than a neighbour's noisy estimate (crease_targets; default
  /// on).
  bool crease_refine{true};
  /// The refit's Geman-McClure scale, in noise scales (crease_refine): below 1
  /// it follows the face the plane starts on instead of tilting towards the
  /// other face's points near the edge.
  double crease_refine_scale{0.5};
  /// The two-plane side test of the crease-aware choice: the centre takes the
  /// face (half-plane of the chosen plane or of the other face's, bounded by
  /// their intersection) it is nearer to (crease_targets; default on).
  bool crease_wedge{true};
  /// The two-plane test: the first plane's outliers lie beyond this many
  /// noise scales, and the second plane explains at least this share of the
  /// points (crease_wedge).
  double crease_wedge_band{3.0};
  /// See crease_wedge_band.
  double crease_wedge_share{0.15};
  /// Edge points (within the noise band of the wedge's edge line) keep both
  /// faces: their fan triangles on the second face target its normal, and
  /// they may move across the edge by the normal bound (crease_wedge; default
  /// on).
  bool crease_two_face{true};
  /// Crease-aware centres and edge points build their fans from their this
  /// many nearest region points (0: the minimum neighbourhood, as other
  /// centres): more neighbours per face average an edge point's two planes.
  int crease_fan_points{10};
  /// After the last outer iteration each edge point is placed on the line of
  /// its two faces, both refitted to its region of the moved cloud
  /// (crease_two_face; default on).
  bool crease_snap{true};
  /// The snap moves a point by at most this many noise scales (crease_snap).
  double crease_snap_reach{3.0};
  /// ... and stays within this many spacings h of its input position (the
  /// drift bound: under one spacing per point), except at coherent edge
  /// points (crease_zones), which only the reach limits.
  double crease_snap_limit{0.75};
  /// Crease-aware candidates: only normals turned by at least this many
  /// degrees from the centre's own target compete with it.
  double crease_min_turn{10.0};
  /// The noise scale `s` (absolute, the standard deviation of the noise along
  /// the normal) when known; 0 estimates it robustly from the cloud.
  double noise_scale{0.0};
  /// Per-triangle targets: the corrected normal transported to the triangle's
  /// centroid by the fitted curvature tensor (not at edge points, nor where a
  /// crease-aware target turned by crease_min_turn or more).
  bool transport_targets{true};
  /// The estimated noise scale uses each point's this many nearest region
  /// points (0: the whole operating region).
  int noise_neighbours{16};
  /// Crease-aware candidates include the input normals of the region.
  bool crease_input_candidates{true};
};

namespace detail {

/// \brief One fan triangle `(p_i, q_j, q_k)`: `j`, `k` are slots of the centre's
/// slot list (slot 0 is the centre itself), `sign` is `s = +-1`.
struct DenoisingTriangle
{
  std::uint8_t j{0};
  std::uint8_t k{0};
  std::int8_t sign{1};
  std::uint8_t face{0}; ///< 0: the centre's target, 1: its second face's
  /// Fixed weight of the fit weights (1 without setUseFitWeights).
  float weight{1.f};
};

/// \brief The denoising energy of one outer iteration on plain arrays.
/// \details Variables: the displacements of the free points in units of the
/// spacing `h`, `x[3 v + c]` for free point `free_points[v]` (`q = p0 + h x`),
/// or with DenoisingMotion::AlongNormal one per point, `q = p0 + h x[v] t_v`
/// (`t_v` the target normal; points without one are then fixed), or with
/// DenoisingMotion::Bounded three bounded ones in the frame of `t_v`.
/// Fixed points keep their positions. Evaluation is parallel (OpenMP) and
/// bit-identical for any number of threads: each centre writes the gradients of
/// its slots into its own buffer, energies are summed and slot gradients
/// gathered in a fixed order.
class LOCUS_EXPORTS NormalDenoisingEnergy
{
public:
  /// \param[in] positions start positions of every point (fixed ones included)
  /// \param[in] free per point: 1 when the point is a variable
  /// \param[in] model the curvature model of `positions` (neighbourhoods,
  /// corrected normals, `h_i`)
  /// \param[in] centre_ok per point: 1 when the point's fan may form terms
  /// \param[in] spacing the unit of the variables (h)
  /// \param[in] candidates extra crease candidates per point (input normals)
  /// \param[in] crease_seeds per point: 1 at a coherent edge point of the
  /// previous outer iteration (the crease zone's seeds)
  /// \param[in] choice_only stop after the crease-aware targets and edge
  /// points (a trial energy for coherentEdgePoints: no terms, no variables)
  NormalDenoisingEnergy(const std::vector<Eigen::Vector3d>& positions,
                        const std::vector<std::uint8_t>& free,
                        const CurvatureModel& model,
                        const std::vector<std::uint8_t>& centre_ok,
                        double spacing,
                        const NormalDenoisingOptions& options,
                        unsigned int threads,
                        const std::vector<Eigen::Vector3d>& candidates = {},
                        const std::vector<std::uint8_t>& crease_seeds = {},
                        bool choice_only = false);

  /// Number of variables (3 per free point, or 1 with DenoisingMotion::AlongNormal).
  /// The normal bound used (in h) with DenoisingMotion::Bounded.
  double normalBound() const { return normal_bound_; }
  int numParameters() const { return static_cast<int>(dims_ * free_points_.size()); }
  /// Fan triangles over all centres.
  std::size_t numTriangles() const { return triangles_.size(); }
  /// Energy (and gradient when `gradient` is not null) at `x`.
  bool evaluate(const double* x, double* cost, double* gradient) const;
  /// Positions of every point at `x`.
  void positions(const double* x, std::vector<Eigen::Vector3d>& out) const;
  /// Per point: the unit target normal of its fan (the corrected normal, or
  /// the crease-aware choice), NaN for points with no fan.
  const std::vector<Eigen::Vector3d>& targetNormals() const { return targets_; }
  /// Centres whose crease-aware target is not their own corrected normal.
  std::size_t numRetargeted() const { return retargeted_; }
  std::size_t numEdgePoints() const
  {
    std::size_t k = 0;
    for (std::size_t i = 0; i < second_.size(); ++i)
      k += twoFace(i);
    return k;
  }
  /// Places each free edge point on the line of its two faces, both refitted
  /// to its operating region of `positions` (crease_snap).
  /// A point moves towards its line only so far as it stays within `limit`
  /// (absolute) of its position in `origin` (the input).
  /// Points flagged in `unlimited` (coherent edge points) are limited by the
  /// reach only.
  void snapEdgePoints(std::vector<Eigen::Vector3d>& positions,
                      const CurvatureModel& model,
                      const std::vector<Eigen::Vector3d>& origin,
                      double limit,
                      const std::vector<std::uint8_t>& unlimited = {}) const;
  /// Per point: 1 where it is a coherent edge point: at least `support` other
  /// edge points of its operating region in `model` have a line within
  /// `angle_degrees` of its own and their line point within the support band
  /// (support_scales noise scales) of its line (crease_zones).
  std::vector<std::uint8_t> coherentEdgePoints(const CurvatureModel& model,
                                               double angle_degrees,
                                               int support) const;
  /// Points in a crease zone (crease_zones) in this energy.
  std::size_t numZonePoints() const { return zone_points_; }
  /// Per point: 1 where it is an edge point (two faces).
  std::vector<std::uint8_t> edgePointMask() const
  {
    std::vector<std::uint8_t> m(start_.size(), 0);
    for (std::size_t i = 0; i < second_.size(); ++i)
      m[i] = twoFace(i) ? 1 : 0;
    return m;
  }
  /// The robust noise scale (absolute) of the crease-aware targets and of
  /// the automatic normal bound (0 when neither is used).
  double noiseScale() const { return noise_scale_; }

private:
  void chooseCreaseTargets(const std::vector<Eigen::Vector3d>& positions,
                           const CurvatureModel& model,
                           const std::vector<std::uint8_t>& centre,
                           std::vector<double>& offset,
                           std::vector<std::uint8_t>& crease_centre,
                           const NormalDenoisingOptions& options);
  Eigen::Vector3d displacement(const double* x, std::size_t v) const
  {
    if (dims_ == 1)
      return spacing_ * x[v] * directions_[v];
    if (bounded_) {
      const Eigen::Vector3d* f = &directions_[3 * v];
      const double b1 = boundOf(v, 1);
      return spacing_ *
             (tangent_bound_ * std::tanh(x[3 * v] / tangent_bound_) * f[0] +
              b1 * std::tanh(x[3 * v + 1] / b1) * f[1] +
              normal_bound_ * std::tanh(x[3 * v + 2] / normal_bound_) * f[2]);
    }
    return spacing_ * Eigen::Vector3d(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
  }
  /// Bound of frame axis e of variable v (an edge point's second axis, across
  /// the edge, takes the normal bound).
  double boundOf(std::size_t v, std::size_t e) const
  {
    if (e == 2)
      return normal_bound_;
    if (e == 1 && !wide_.empty() && wide_[v])
      return std::min(normal_bound_, 3.0 * tangent_bound_);
    return tangent_bound_;
  }
  bool twoFace(std::size_t i) const
  {
    return !second_.empty() && second_[i].allFinite();
  }
  void estimateNoiseScale(const std::vector<Eigen::Vector3d>& positions,
                          const CurvatureModel& model,
                          const std::vector<std::uint8_t>& centre);

  std::vector<Eigen::Vector3d> start_;
  std::vector<Eigen::Vector3d> candidates_; // extra crease candidates per point
  std::vector<std::uint8_t> zone_;          // per point: in a crease zone
  std::size_t zone_points_{0};
  std::vector<Eigen::Vector3d> line_point_; // edge point: its line's nearest
                                            // point, relative to it
  double refine_scale_{0.5};                // crease_refine_scale
  double support_scales_{3.0};
  double snap_reach_{3.0};               // crease_snap_reach
  std::vector<Eigen::Vector3d> targets_; // per point, NaN = no fan
  std::size_t retargeted_{0};
  double noise_scale_{0.0};
  std::size_t noise_neighbours_{16};
  std::vector<std::uint32_t> free_points_;  // variable v -> point
  std::vector<Eigen::Vector3d> directions_; // AlongNormal: unit direction per
                                            // v; Bounded: frame (u, v, n) per v
  bool bounded_{false};
  double tangent_bound_{0.3};
  double normal_bound_{1.0};
  std::size_t dims_{3};                         // variables per free point
  std::vector<std::int32_t> variable_;          // point -> variable or -1
  std::vector<std::uint32_t> centres_;          // points with terms
  std::vector<Eigen::Vector3d> normals_;        // n_i' per centre
  std::vector<Eigen::Vector3d> second_normals_; // second face per centre
  std::vector<Eigen::Vector3d> tri_normals_;    // per triangle (transport_)
  bool transport_{false};
  std::vector<Eigen::Vector3d> second_; // per point, NaN = one face
  std::vector<double> second_offset_;
  std::vector<Eigen::Vector3d> edge_dir_;
  std::vector<std::uint8_t> wide_;          // per variable: an edge point's frame
  std::vector<double> area_scale_;          // degenerate area per centre
  std::vector<std::uint64_t> slot_offsets_; // per centre, into slots_
  std::vector<std::uint32_t> slots_;        // point of each slot
  std::vector<std::uint64_t> tri_offsets_;  // per centre, into triangles_
  std::vector<DenoisingTriangle> triangles_;
  std::vector<std::uint64_t> gather_offsets_; // per variable, into gather_
  std::vector<std::uint64_t> gather_;         // slot ids, ascending
  mutable std::vector<double> slot_gradient_; // 3 per slot
  mutable std::vector<double> centre_energy_;
  mutable std::vector<Eigen::Vector3d> current_;
  double spacing_{1.0};
  double epsilon_{0.05};
  double sqrt_epsilon_{0.0};
  unsigned int threads_{1};
};

/// What one solve did.
using NormalDenoisingSolveResult = LbfgsResult;

/// \brief Minimises `energy` from `x` (in place) with Ceres'
/// GradientProblemSolver (L-BFGS, Wolfe line search). `progress` (may be empty)
/// receives the fraction of the iteration cap done; false aborts.
LOCUS_EXPORTS NormalDenoisingSolveResult
solveNormalDenoising(const NormalDenoisingEnergy& energy,
                     const NormalDenoisingOptions& options,
                     std::vector<double>& x,
                     const std::function<bool(double)>& progress);

} // namespace detail

/// \brief Denoising by the global normal energy of Kalogerakis,
/// Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of curvature from
/// noisy point clouds", CAD 41(4), 2009, section 4.2.
///
/// \details The points move so that the normals of the triangles
/// `(p_i, q_j, q_k)` over each point's neighbours agree with the robustly
/// corrected normal `n_i'` of RobustCurvatureEstimation:
///
///   `E = sum_i sum_{(j,k) in T(i)} a_ijk phi(|n_i' - s_ijk unit((q_j - p_i) x
///   (q_k - p_i))|)`
///
/// minimised over every position, from the input positions and without a
/// position penalty, as in the paper, with an analytic gradient and Ceres'
/// GradientProblemSolver (L-BFGS). Choices the paper leaves open and
/// deviations from its text, each one named:
///  - **Neighbours and triangles (deviation).** The paper sums over all pairs of
///    the `K = 6` nearest neighbours. Here `T(i)` is the fan over the six-sector
///    minimum neighbourhood of stage 1, restricted to pairs whose directions,
///    projected on the tangent plane of `n_i'`, are 20 to 160 degrees apart at
///    `p_i` (setFanAngles; ALGORITHM.md measured 40-140, which LOCUS used until
///    the crease-aware targets below made the wider fan pay: fandisk at 0.25 h,
///    near-edge RMS 0.00266 with 40-140 and eps 0.05, 0.00235 with 20-160 and
///    eps 0.01; torus at 1% of the diagonal 65% -> 62% reduction).
///    ALGORITHM.md's measurements: the literal reading makes clean clouds worse
///    (thin triangles with ill-defined normals), the fan halves the noise. The
///    fan and `s` are fixed for an outer iteration.
///  - **Orientation `s = +-1`**: the sign that makes the triangle normal agree
///    with `n_i'` at the start of the outer iteration (the sign of the angle from
///    `q_j` to `q_k` about `n_i'`), then held fixed, so that the energy is smooth
///    and a triangle that flips during the solve is penalised instead of
///    silently re-oriented.
///  - **Square root smoothed at zero**: `phi(x) = (x^2 + eps^2)^(1/4) -
///    sqrt(eps)` (`eps` = setEpsilon, default 0.01; `phi(0) = 0`, `phi(x) ->
///    sqrt(x)` for `x >> eps`). With unit `n_i'`, `x^2 = 2 - 2 s n_i'.t`.
///  - **Degenerate triangles** get the weight `a_ijk = ramp(A / (a h_i^2))`,
///    `A` the triangle's area, `a` = setDegenerateArea (default 0.001), `ramp(r)
///    = 3 r^2 - 2 r^3` on [0, 1] and 1 above: smooth (C1), never a hard skip,
///    which would make collapsing a triangle free. Any down-weighting rewards
///    collapse a little, so the threshold is small: the fan's angle rule
///    already keeps thin triangles out (measured on a 20k torus at 0.5 h
///    with exact normals: 55% reduction at 1e-4, 39% at 0.05).
///  - **Transported targets (deviation, default on;
///    setOptions().transport_targets).** A triangle inscribed in a curved
///    surface is not parallel to the tangent plane at `p_i`: asking it to be
///    flattens the surface (a clean 4k sphere moved 0.049 h RMS after two
///    outer iterations, 0.060 h after three, nearly all of it along the
///    normal). Each triangle's target is instead `n_i'` transported to the
///    triangle's centroid `c` by stage 1's fitted tensor, `unit(n_i' + S c_t)`
///    (the tensor's own relation `dn = S dp`; the paper's corrected normal uses
///    the same prediction), fixed for the outer iteration. Not at crease-aware
///    centres, whose target is a face's plane. Clean sphere: 0.021 h after two
///    outer iterations, 0.026 h after three; noisy shapes about unchanged
///    (torus at 1% of the diagonal 64% -> 63% reduction, cube at 0.5 h
///    near-edge 0.00214 -> 0.00216), and it makes the third outer iteration
///    affordable.
///  - **Outer iterations (deviation: default 3, the paper solves once).**
///    Each further one re-estimates the minimum neighbourhoods and corrected
///    normals (RobustCurvatureEstimation on the moved points, with the
///    previous target normals as input normals) and solves again. With free
///    motion this runs away (cube 20k at 0.25 h: RMS +104% after three); with
///    the bounded motion below it pays (measured during development): cube 20k
///    at 0.5 h, RMS -55% after one, -66% after two, -71% after three; torus at
///    1% of the diagonal 57%, 60%, 62%. At the current defaults, two -> three:
///    torus at 1% of the diagonal 63% -> 65%, cube 20k at 0.5 h near-edge
///    0.00216 -> 0.00211, at 0.25 h 0.00096 -> 0.00088, fandisk at 0.25 h
///    0.00211 -> 0.00213 and at 0.5 h 0.00528 -> 0.00563 (worse); a clean
///    sphere 0.021 -> 0.026 h (the test's bound is 0.05 h; without the
///    transported targets a third iteration broke it). The noise scale `s`
///    below is estimated once, on the input,
///    and kept: re-estimated on a half-denoised cloud it shrinks to the
///    residual of the faces while the edges still carry the input's noise
///    (cube 20k at 0.5 h: near-edge RMS 0.00239 re-estimated, 0.00220 kept).
///  - **The estimator the filter runs** (no model given, and every later
///    outer iteration) uses one pass, the paper's (setCurvaturePasses; the
///    estimator's own default is two, measured worse for denoising).
///  - **Crease-aware targets and fans (deviation, default on;
///    setCreaseTargets(false) gives the paper's).** Near a sharp edge the
///    corrected normals bisect the two faces (the robust fit keeps the
///    same-side pairs of both faces: measured on the cube, median error 38
///    degrees within 0.02 of an edge, 0.8 away), and fans that straddle the
///    edge pull far-side points into the centre's plane: the paper's reading
///    rounds the edges (cube 20k, near-edge RMS +84% at 0.25 h). Here, with a
///    robust noise scale `s` (1.4826 times the median over points of the
///    median absolute deviation of the heights of their 16 nearest region
///    points over the plane of `n_i'`: setOptions().noise_neighbours; the whole
///    region overestimates it on a CAD part, where most regions reach across a
///    crease: fandisk at 0.5 h, 0.97 h instead of about 0.6 h; or given:
///    setOptions().noise_scale), a centre whose own plane fits its operating
///    region poorly
///    (mean Geman-McClure misfit `rho(r / s) = r^2 / (r^2 + s^2)` above 1.5
///    times the lower quartile over centres: setOptions().crease_gate; the
///    quartile because on a CAD part a third of the points are near creases)
///    takes as its target the normal, among its own and those of its region's
///    targets turned by at least 10 degrees from it (crease_min_turn: on a
///    smooth patch a slightly tilted plane can fit a little better by chance),
///    whose plane **through the centre** (its offset the Geman-McClure mean
///    height near 0, within 2 `s`: crease_anchor; the median height instead
///    follows the region's majority face, often the other one near an edge)
///    fits the region best; four rounds (crease_rounds) let face normals from
///    beyond the smeared band reach the points at the edge; another normal must
///    score at least 10% lower than the centre's own (crease_margin). The
///    chosen plane is refitted to the region (three Geman-McClure weighted PCA
///    steps at scale `s`: crease_refine), so that a target is a face's fitted
///    normal, not a neighbour's noisy one. Then the **two-plane side test**
///    (crease_wedge): the best candidate turned by more than 25 degrees from
///    that plane, fitted to its outliers (beyond 3 `s`) and refitted, is the
///    other face, if it holds at least 15% of the region and the two explain
///    80% of it; the faces are the half-planes bounded by the planes' line,
///    on the side of their inliers, and the centre takes the one it is nearer
///    to: the majority decides which plane fits best, the position decides
///    which face the centre's nearest true surface point lies on. A centre
///    within 3 `s` of that line is an **edge point** (crease_two_face): it
///    keeps both faces, its fan triangles whose two neighbours lie on the
///    second face target the second face's normal (the energy term is the
///    paper's with a per-triangle target), and it may move across the edge
///    by three tangential bounds (below), so that it can reach the edge line;
///    with one target it can only reach one face's plane, often beyond the
///    edge. Measured, near-edge RMS of the 20k cube at 0.5 h / the 6475-vertex
///    fandisk at 0.25 h: median-height planes (the previous rule) 0.00298 /
///    0.00376; through the centre and refitted 0.00295 / 0.00266; with eps 0.01
///    and the 20-160 degree fans 0.00297 / 0.00235; with the side test
///    0.00255 / 0.00223; with edge points 0.00239 / 0.00212; with the kept
///    local noise scale and 3 `s` fans 0.00214 / 0.00208. Such a centre's fan keeps
///    only the neighbours within 3 `s` of its plane (or planes: support_scales).
///    Targets and fans are fixed for an
///    outer iteration, so they reward no motion; the energy is the paper's
///    with other `n_i'`. Smooth shapes are left mostly alone (the gate; a
///    gate on the median instead of the lower quartile, or none, cost torus 5k
///    at 0.5% of the diagonal up to 15 points of reduction).
///    Refinements of this choice (measured on the fandisk at 0.5 h over noise
///    seeds 7 / 11 / 13, near-edge RMS, and the 20k torus at 1% of the
///    diagonal; before them 0.00553 / 0.00565 / 0.00604 and 65%):
///    - **A local set** (crease_points, crease_points_noise): the choice, the
///      refit and the side test use the centre's `K` nearest region points,
///      `K = 38 max(1, (s / 0.6 h)^2)`, not the whole operating region, which
///      at high noise reaches far across a crease (fandisk at 0.5 h: 62
///      points at the median, 127 at the 90th percentile). `K` grows with the
///      noise so that the plane's noise-limited normal stays as precise: with
///      38 points at every noise the torus at 1% of the diagonal (`s` about 2
///      h) lost up to 13 points of reduction.
///    - **A sharper refit** (crease_refine_scale 0.5): Geman-McClure weights
///      at `s / 2`, which follow the face the plane starts on instead of
///      tilting towards the other face's points near the edge (fandisk at 0.5
///      h: 0.00553 -> 0.00513 for seed 7).
///    - **Input normals as candidates** (crease_input_candidates): the
///      region's input normals compete too (0.00563 -> 0.00553; at 0.25 h
///      0.00213 -> 0.00201).
///    - **Wider crease fans** (crease_fan_points 10): a crease-aware centre's
///      fan is its 10 nearest region points (still cut to those its plane or
///      planes support) instead of the six-sector minimum neighbourhood, so
///      that an edge point's two planes are each set by more than two or
///      three neighbours.
///    - **Edge points snapped to their line** (crease_snap): after the last
///      outer iteration each edge point is placed on the line of its two
///      faces, refitted to its operating region of the moved cloud (four
///      steps: each point on the nearer plane, Geman-McClure weights at `s /
///      2`, weighted PCA per plane). The energy alone leaves such a point on
///      one face's plane, often beyond the edge: its square roots let one face's
///      triangles win. The move is at most 3 `s` (crease_snap_reach) and keeps
///      the point within 0.75 h of its input position (crease_snap_limit: the
///      drift bound; coherent edge points are exempt, see the crease zones);
///      unlimited everywhere, it gave the fandisk at 0.5 h about 10% more, but
///      moved points on a noisy torus's spurious edges by up to 1.9 h.
///    - **Transport where the target is the corrected normal**: a
///      crease-aware centre whose target stayed within crease_min_turn of its
///      corrected normal, and which is not an edge point, keeps the
///      transported per-triangle targets.
///    - **The on-line test** (crease_line_share 0.2, crease_line_band 2): a
///      centre becomes an edge point only if at least 20% of its local set
///      lies within max(2 `s`, h) of its faces' line. A sharp edge has points
///      on its line; a rounded edge (a fillet), which two planes also
///      explain, leaves the line empty, its surface a sagitta away, and the
///      two-face terms pulled its points onto the corner: the fandisk's
///      fillets (tessellated at 11-23 degrees per facet edge) held 56 edge
///      points 3-12 h from any sharp edge, moved 0.6 h off the surface. A
///      fillet of radius 4 h at 0.25 h noise ends at 0.111 h RMS instead of
///      0.140 h, a sharp edge as before.
///    - **Crease zones** (crease_zones, crease_zone_support 3,
///      crease_zone_angle 20, crease_zone_hops 2, crease_zone_margin 0): a
///      coherent edge point has at least 3 edge points in its operating
///      region whose lines run within 20 degrees of its own and pass within
///      the support band of its line; a noisy smooth surface's spurious edge
///      points are isolated. The coherent edge points of one outer iteration,
///      grown twice by the operating regions, are the next one's crease zone
///      (the first outer iteration takes them from a trial energy built on
///      the input). In a zone every centre makes the crease-aware choice (no
///      crease_gate) and any better plane wins (margin 0), and the final snap
///      of a coherent edge point is limited by its reach (3 `s`) only, not by
///      crease_snap_limit. Letting every centre choose everywhere gave the
///      fandisk as much but cost the torus at 1% of the diagonal 11 points of
///      reduction (70% -> 59%), and the unlimited snap everywhere moved points
///      on a noisy torus's spurious edges by up to 1.9 h; a torus gets no zone.
///    Together (four crease rounds): fandisk at 0.5 h 0.00411 / 0.00413 /
///    0.00422 (seeds 7 / 11 / 13; CGAL bilateral, tuned per cell on the truth,
///    0.00419 / 0.00425 / 0.00458), at 0.25 h 0.00175 / 0.00184 / 0.00171;
///    torus at 1% of the diagonal 69%. Before the zones and the on-line test
///    0.00486 / 0.00466 / 0.00516 and 0.00181 / 0.00205 / 0.00194.
///    Tried and not kept: comparing plane and quadric misfits (stage 1's
///    tensor) to keep curved patches or fillets out; at these noise levels
///    the fitted quadric bends across creases and does not separate them.
///  - **Bounded motion (deviation, default; setMotion(DenoisingMotion::Free)
///    gives the paper's).** The energy is invariant to tangential sliding and
///    its square roots let a point jump: with free motion a few points slide
///    up to 3 h, and a few are thrown 3 to 6 h off the surface in the first
///    L-BFGS iterations and never come back. DenoisingMotion::Bounded
///    parameterises each point's displacement in the frame `(u, v, n)` of its
///    target normal with smooth bounds, `q = p0 + h (bt tanh(x_u / bt) u + bt
///    tanh(x_v / bt) v + bn tanh(x_n / bn) n)`: `bt` = setOptions().
///    tangent_bound (default 0.3 h, shared by the outer iterations, so that the
///    total tangential drift in those frames stays under `sqrt(2) bt`), `bn` =
///    normal_bound (default: four noise scales `s`, at least h). No term is
///    added to the energy; its minimum is sought inside the bounds.
///  - **Optional weights (extensions, off by default).** setUseFitWeights
///    scales each triangle by the robust fit's weights `w_i[q_j] w_i[q_k]`
///    (relative to the row mean); setNormalGate drops neighbours whose corrected
///    normal is far from `n_i'` (a smooth cut). Both are fixed per outer
///    iteration, so they reward no motion.
///  - **Fixed points (extension).** Points with non-finite coordinates, a zero
///    or non-finite normal, no curvature estimate, outside the filter's indices,
///    and every copy of an exact duplicate but the first are held fixed (not
///    variables); they form no terms of their own (a fixed neighbour still
///    shapes its neighbours' triangles). Fewer than seven valid points: the
///    output is the input and PCL_ERROR reports it.
///  - **Variables** are the displacements in units of the spacing `h` (only a
///    change of units: the energy is scale invariant). Extension:
///    setMotion(DenoisingMotion::AlongNormal) moves each point along its
///    corrected normal only (one variable per point).
///
/// **Output.** Same size and order as the input, every field copied; `x y z`
/// moved and the normal fields set to the target normals (corrected normals
/// `n_i'`, or their crease-aware choice) the last outer iteration used (fixed
/// points keep theirs). The curvature model is
/// given with setCurvatureModel() (it must match the input: `matches()`) or
/// computed at the estimator's defaults. Threads: OpenMP for the energy and
/// the estimator; the result is bit-identical for any thread count.
///
/// \code
/// locus::NormalDrivenDenoising<pcl::PointNormal> denoise;
/// denoise.setInputCloud(cloud);                // xyz + normals
/// denoise.setCurvatureModel(est.getModel());   // optional: stage 1's model
/// denoise.setOuterIterations(1);             // the paper: one solve (default 3)
/// pcl::PointCloud<pcl::PointNormal> smooth;
/// denoise.filter(smooth);                      // same points, moved
/// std::cout << denoise.getSolverSummary() << "\n";
/// \endcode
template <typename PointT>
class NormalDrivenDenoising : public pcl::Filter<PointT>
{
protected:
  using PointCloud = typename pcl::Filter<PointT>::PointCloud;
  using pcl::Filter<PointT>::filter_name_;
  using pcl::Filter<PointT>::input_;
  using pcl::Filter<PointT>::indices_;

public:
  using Ptr = std::shared_ptr<NormalDrivenDenoising<PointT>>;
  using ConstPtr = std::shared_ptr<const NormalDrivenDenoising<PointT>>;
  /// Progress in [0, 1]; return false to cancel (the output is then the input).
  using ProgressCallback = std::function<bool(double)>;

  /// \param[in] nr_threads threads of the energy and of the estimator (0 = all)
  explicit NormalDrivenDenoising(unsigned int nr_threads = 0)
  {
    filter_name_ = "NormalDrivenDenoising";
    setNumberOfThreads(nr_threads);
  }

  /// Threads (0 = all cores).
  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }

  /// \brief The curvature model of the input cloud for the first outer
  /// iteration. \return false (PCL_ERROR, model not taken) when an input cloud
  /// is set and the model does not match it; checked again at filter time.
  bool setCurvatureModel(const CurvatureModel::ConstPtr& model);
  /// Forgets the model given (the next filter() estimates one).
  void resetCurvatureModel() { input_model_.reset(); }
  /// The model the last outer iteration used (of the positions it started from).
  CurvatureModel::ConstPtr getCurvatureModel() const { return last_model_; }
  /// Options of the estimator run when no model is given and in later outer
  /// iterations (default: RobustCurvatureOptions' defaults).
  void setCurvatureOptions(const RobustCurvatureOptions& options)
  {
    curvature_options_ = options;
  }
  const RobustCurvatureOptions& getCurvatureOptions() const
  {
    return curvature_options_;
  }

  /// All energy and solver options at once.
  void setOptions(const NormalDenoisingOptions& options) { options_ = options; }
  const NormalDenoisingOptions& getOptions() const { return options_; }
  /// Smoothing epsilon of the square root (default 0.01).
  void setEpsilon(double eps) { options_.epsilon = eps; }
  double getEpsilon() const { return options_.epsilon; }
  /// Area below which triangles are down-weighted, in h_i^2 (default 0.001).
  void setDegenerateArea(double area) { options_.degenerate_area = area; }
  double getDegenerateArea() const { return options_.degenerate_area; }
  /// Fan pairs: tangent-plane angle at p_i in [min, max] degrees (20, 160).
  void setFanAngles(double min_degrees, double max_degrees)
  {
    options_.min_angle = min_degrees;
    options_.max_angle = max_degrees;
  }
  /// L-BFGS iteration cap per outer iteration (default 50).
  void setMaxIterations(int n) { options_.max_iterations = n; }
  int getMaxIterations() const { return options_.max_iterations; }
  /// Ceres' function tolerance (default 1e-6).
  void setFunctionTolerance(double tol) { options_.function_tolerance = tol; }
  double getFunctionTolerance() const { return options_.function_tolerance; }
  /// L-BFGS rank (default 20).
  void setLbfgsRank(int rank) { options_.lbfgs_rank = rank; }
  int getLbfgsRank() const { return options_.lbfgs_rank; }
  /// Triangles weighted by the robust fit's weights of their neighbours
  /// (extension; default false = the paper's unweighted sum).
  void setUseFitWeights(bool on) { options_.use_fit_weights = on; }
  bool getUseFitWeights() const { return options_.use_fit_weights; }
  /// Bounded (default), free (the paper's) or along the target normals.
  void setMotion(DenoisingMotion motion) { options_.motion = motion; }
  DenoisingMotion getMotion() const { return options_.motion; }
  /// Neighbours whose corrected normal differs from n_i' by more than this
  /// (degrees) leave p_i's fan (extension; default 0 = off).
  void setNormalGate(double degrees) { options_.normal_gate_degrees = degrees; }
  double getNormalGate() const { return options_.normal_gate_degrees; }
  /// Crease-aware targets and fans (extension; see the class notes).
  /// Per-triangle targets transported by the fitted tensor (default on; off:
  /// the paper's one target per point).
  void setTransportTargets(bool on) { options_.transport_targets = on; }
  bool getTransportTargets() const { return options_.transport_targets; }
  void setCreaseTargets(bool on) { options_.crease_targets = on; }
  bool getCreaseTargets() const { return options_.crease_targets; }
  /// Passes of the estimator run when no model is given and in later outer
  /// iterations (RobustCurvatureEstimation::setPasses; default 1, the
  /// paper's single fit: the estimator's own default of two passes
  /// differentiates the bisecting corrected normals at edges again, measured
  /// worse here: cube 20k at 0.5 h near-edge RMS 0.00325 against 0.00311,
  /// fandisk at 0.25 h 0.00491 against 0.00352; 0 = the estimator's
  /// default).
  void setCurvaturePasses(int passes) { curvature_passes_ = passes; }
  int getCurvaturePasses() const { return curvature_passes_; }
  /// Outer iterations (default 3; the paper: 1).
  void setOuterIterations(int n) { options_.outer_iterations = n; }
  int getOuterIterations() const { return options_.outer_iterations; }
  /// The spacing h, absolute; 0 (default) = the model's (or computed).
  void setSpacing(double h) { spacing_ = h; }
  double getSpacing() const { return spacing_; }
  /// Progress callback (outer iterations and L-BFGS iterations).
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// Energy at the input positions (first outer iteration).
  double getInitialEnergy() const { return initial_energy_; }
  /// Energy at the output positions (last outer iteration's fan).
  double getFinalEnergy() const { return final_energy_; }
  /// L-BFGS iterations over all outer iterations.
  int getIterations() const { return iterations_; }
  /// Ceres' brief reports, one line per outer iteration.
  const std::string& getSolverSummary() const { return summary_; }
  /// Wall-clock seconds of the last filter().
  double getSeconds() const { return seconds_; }
  /// Points held fixed in the last filter().
  std::size_t getFixedPoints() const { return fixed_points_; }
  /// Fan triangles of the last outer iteration.
  std::size_t getTriangles() const { return triangles_; }
  /// Centres of the last outer iteration whose crease-aware target is not
  /// their corrected normal.
  std::size_t getRetargeted() const { return retargeted_; }
  /// Edge points (two faces) of the last outer iteration.
  std::size_t getEdgePoints() const { return edge_points_; }
  /// Points in the last outer iteration's crease zone (crease_zones).
  std::size_t getZonePoints() const { return zone_points_; }
  /// Per input point: 1 where it was an edge point (two faces) in the last
  /// outer iteration.
  const std::vector<std::uint8_t>& getEdgePointMask() const { return edge_mask_; }
  /// The noise scale `s` the last filter() used (absolute; estimated on the
  /// input unless setNoiseScale gave one).
  double getNoiseScale() const { return noise_scale_; }
  /// The noise scale `s`: the standard deviation of the noise along the
  /// normal, when known (absolute); 0 (default) estimates it.
  void setNoiseScale(double s) { options_.noise_scale = s; }
  /// True when the last filter() ran (false after an error or cancellation).
  bool succeeded() const { return ok_; }

protected:
  void applyFilter(PointCloud& output) override;

private:
  NormalDenoisingOptions options_;
  RobustCurvatureOptions curvature_options_;
  unsigned int threads_{1};
  double spacing_{0.0};
  ProgressCallback progress_;
  CurvatureModel::ConstPtr input_model_;
  CurvatureModel::ConstPtr last_model_;
  double initial_energy_{0.0};
  double final_energy_{0.0};
  int iterations_{0};
  std::string summary_;
  double seconds_{0.0};
  std::size_t fixed_points_{0};
  std::size_t triangles_{0};
  std::size_t retargeted_{0};
  std::size_t edge_points_{0};
  std::size_t zone_points_{0};
  std::vector<std::uint8_t> edge_mask_;
  double noise_scale_{0.0};
  int curvature_passes_{1};
  bool ok_{false};
};

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/filters/impl/normal_driven_denoising.hpp>
#endif
