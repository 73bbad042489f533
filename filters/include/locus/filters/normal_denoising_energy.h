/// \file normal_denoising_energy.h
/// \brief The denoising energy of one outer iteration of NormalDrivenDenoising
/// on plain arrays (compiled once), its crease-aware targets and its solve.
/// \ingroup filters
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/lbfgs.h>
#include <locus/filters/normal_driven_denoising_options.h>

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

namespace locus {

namespace detail {

struct TriangleColumns; // evaluate's scratch (normal_denoising_energy.cpp)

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
  struct Fan;      // one centre's fan under construction (normal_denoising_energy.cpp)
  struct FanChunk; // the fans of consecutive centres (normal_denoising_energy.cpp)
  /// The fitted tensor of a centre in its frame (`fu`, `fv`), oriented with
  /// its target: a triangle's target is the centre's carried to the
  /// triangle's centroid `c` by dn = S c (stage 1's model). Kept per centre
  /// and the triangle's target computed in each evaluation, from the starting
  /// positions, with the very operations that made it once (the same
  /// digits), instead of 24 bytes per triangle (about 550 bytes per point).
  struct TransportFrame
  {
    Eigen::Vector3d fu{Eigen::Vector3d::Zero()};
    Eigen::Vector3d fv{Eigen::Vector3d::Zero()};
    double s_uu{0.0}, s_uv{0.0}, s_vv{0.0};
    bool curved{false};
  };
  /// Sets the targets to the unit corrected normals; returns per point 1 where
  /// it may be a centre (a target and `centre_ok`).
  std::vector<std::uint8_t>
  initialTargets(const std::vector<Eigen::Vector3d>& positions,
                 const CurvatureModel& model,
                 const std::vector<std::uint8_t>& centre_ok);
  /// The crease zone: `crease_seeds` grown `hops` times by the operating regions.
  void growCreaseZone(const CurvatureModel& model,
                      const std::vector<std::uint8_t>& crease_seeds,
                      int hops);
  /// The motion (bounds, frames) and the variables of the free points.
  void makeVariables(const std::vector<Eigen::Vector3d>& positions,
                     const std::vector<std::uint8_t>& free,
                     const CurvatureModel& model,
                     const std::vector<std::uint8_t>& centre,
                     const NormalDenoisingOptions& options);
  /// The fans of every centre: their slots, triangles and per-centre data.
  void buildFans(const std::vector<Eigen::Vector3d>& positions,
                 const CurvatureModel& model,
                 const std::vector<std::uint8_t>& centre,
                 const std::vector<double>& offset,
                 const std::vector<std::uint8_t>& crease_centre,
                 double support,
                 const NormalDenoisingOptions& options);
  /// How many nearest region points a crease-aware centre's fan takes
  /// (CreaseTargetOptions::fan_points, grown with the noise scale).
  std::size_t creaseFanSize(const NormalDenoisingOptions& options) const;
  /// The slots of centre `i`'s fan (crease-aware centres: only the neighbours
  /// within `support` of a face's plane) with their fixed weights.
  void collectFan(std::size_t i,
                  const std::vector<Eigen::Vector3d>& positions,
                  const CurvatureModel& model,
                  const std::vector<double>& offset,
                  const std::vector<std::uint8_t>& crease_centre,
                  double support,
                  const NormalDenoisingOptions& options,
                  Fan& fan) const;
  /// Appends the triangles of centre `i`'s fan to `triangles`.
  void addFanTriangles(std::size_t i,
                       const NormalDenoisingOptions& options,
                       const Fan& fan,
                       std::vector<DenoisingTriangle>& triangles) const;
  /// The tensor that carries centre `i`'s target to its triangles'
  /// centroids (transport_targets), or a frame with `curved` false where the
  /// target is not carried (a retargeted centre, an edge point, no tensor).
  TransportFrame transportFrame(std::size_t i,
                                const CurvatureRecord& rec,
                                bool crease_centre,
                                const NormalDenoisingOptions& options) const;
  /// Per-thread scratch of evaluate: one centre's triangles in columns.
  struct TriangleBatch
  {
    TriangleBatch();
    ~TriangleBatch();
    std::unique_ptr<TriangleColumns> columns;
  };
  /// The energy of centre `c` (into centre_energy_) and, with
  /// `want_gradient`, its slots' gradients; false on a non-finite term.
  bool centreTerms(std::size_t c, bool want_gradient, TriangleBatch& batch) const;
  /// Appends one chunk's fans (buildFans).
  void appendFans(const FanChunk& out);
  /// The gather lists: the slots of each variable, in the order of their
  /// centres' points.
  void buildGatherLists();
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
      double t[3];
      boundedTanh(x, v, t);
      return boundedDisplacement(v, t);
    }
    return spacing_ * Eigen::Vector3d(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
  }
  /// The bounded motion's tanh(x / b) of variable v's three frame axes.
  void boundedTanh(const double* x, std::size_t v, double* t) const
  {
    for (std::size_t e = 0; e < 3; ++e)
      t[e] = std::tanh(x[3 * v + e] / boundOf(v, e));
  }
  /// The bounded motion's displacement of variable v from its three tanh
  /// (boundedTanh): h sum_e b_e tanh(x_e / b_e) f_e.
  Eigen::Vector3d boundedDisplacement(std::size_t v, const double* t) const
  {
    const Eigen::Vector3d* f = &directions_[3 * v];
    return spacing_ * (tangent_bound_ * t[0] * f[0] + boundOf(v, 1) * t[1] * f[1] +
                       normal_bound_ * t[2] * f[2]);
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
  // The points in Morton order of their starting positions: the order of the
  // per-point and per-centre loops (for the cache: each result depends on its
  // own point alone, and every sum keeps the point order).
  std::vector<std::uint32_t> order_;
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
  std::vector<std::uint32_t> centres_;          // points with terms, Morton order
  std::vector<std::uint32_t> centre_order_;     // centres by point (sum order)
  std::vector<std::uint32_t> variable_order_;   // variables in Morton order
  std::vector<Eigen::Vector3d> normals_;        // n_i' per centre
  std::vector<Eigen::Vector3d> second_normals_; // second face per centre
  std::vector<TransportFrame> frames_;          // per centre (transport_)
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
  std::vector<std::uint64_t> gather_;         // slot ids, centres by point
  mutable std::vector<double> slot_gradient_; // 3 per slot
  mutable std::vector<double> centre_energy_;
  mutable std::vector<Eigen::Vector3d> current_;
  mutable std::vector<double> tanh_; // Bounded: tanh(x / b) per variable axis
  double spacing_{1.0};
  double epsilon_{0.05};
  double sqrt_epsilon_{0.0};
  unsigned int threads_{1};
};

/// \brief The noise-scale rule's term at one centre: the median absolute
/// deviation of the heights, over the plane through `centre` with unit
/// `normal`, of the nearest `keep` (0 = all) finite points of `region`
/// (indices into `positions`); NaN with fewer than 3. `near` and `r` are
/// scratch.
LOCUS_EXPORTS double regionHeightMad(const std::vector<Eigen::Vector3d>& positions,
                                     const Eigen::Vector3d& centre,
                                     const Eigen::Vector3d& normal,
                                     CurvatureModel::Span<std::uint32_t> region,
                                     std::size_t keep,
                                     std::vector<std::pair<double, double>>& near,
                                     std::vector<double>& r);

/// \brief The crease-aware choice's pick among candidate plane normals (the
/// scoring of each centre's candidates, without the refit; exposed for
/// tests): the index in `normals` of the best plane through the origin over
/// the points `rel` at the robust noise scale `s` (CreaseTargetOptions'
/// defaults otherwise), `normals[0]` unless another fits better by the
/// fraction `margin`; `score` gets its misfit. `bounded`: as the filter
/// runs, each later candidate first bounded below and its misfit stopped at
/// the best so far; otherwise every candidate scored in full. Both must pick
/// the same candidate with the same score.
LOCUS_EXPORTS std::size_t pickCreasePlane(const std::vector<Eigen::Vector3d>& rel,
                                          const std::vector<Eigen::Vector3d>& normals,
                                          double s,
                                          double margin,
                                          bool bounded,
                                          double& score);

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

} // namespace locus
