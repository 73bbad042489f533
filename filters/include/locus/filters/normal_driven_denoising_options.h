/// \file normal_driven_denoising_options.h
/// \brief The options of NormalDrivenDenoising, apart from the class, so that
/// the energy (compiled once) and the tool read them without the filter.
/// \ingroup filters
#pragma once

#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/features/robust_curvature_options.h>
#include <locus/filters/crease_targets.h>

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
/// NormalDrivenDenoising for their meaning; the class has a setter of the same
/// name for each field).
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
  double normal_gate{0.0};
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
  /// The knobs of the crease-aware targets (CreaseTargetOptions).
  CreaseTargetOptions crease_options{};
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
  /// The spacing h (absolute), the unit of the variables and of every length
  /// option; 0 = the model's (computed).
  double spacing{0.0};
  /// Options of the estimates the filter runs (no model given, and every later
  /// outer iteration): the estimator's, with **one pass** (the paper's single
  /// fit): the estimator's own default of two passes differentiates the
  /// bisecting corrected normals at edges again, measured worse here
  /// (docs/algorithm.md).
  RobustCurvatureOptions curvature_options{onePass()};

  /// The estimator's defaults with one pass, and without umbilic and flat
  /// flags (UmbilicRule::None: no covariance, no test across scales): the
  /// filter reads no such flag, and the wider fits cost up to 4x on flat
  /// surfaces.
  static RobustCurvatureOptions onePass()
  {
    RobustCurvatureOptions o;
    o.passes = 1;
    o.umbilic_max_factor = 0.0;
    o.umbilic_rule = UmbilicRule::None;
    return o;
  }
};

namespace detail {
/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const NormalDenoisingOptions& options,
                                OptionCheck& check);
} // namespace detail

} // namespace locus
