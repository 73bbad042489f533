/// \file robust_curvature_options.h
/// \brief The options of RobustCurvatureEstimation, apart from the class, so
/// that every later stage (which estimates a model when none is given) can
/// hold them without including the estimator.
/// \ingroup features
#pragma once

#include <locus/common/export.h>
#include <locus/common/stage.h>

#include <cstddef>

namespace locus {

/// Which form of the paper's sample equation the fit solves.
enum class SampleEquation
{
  /// The paper's three rows per pair (dn.u, dn.v, dn.w) in the six unknowns of
  /// the 3x2 normal-derivative matrix; S is its symmetrised top 2x2 block and
  /// the residual is the 3D norm. The default.
  ThreeRow,
  /// The symmetric two-row reduction: unknowns (e, f, g) of S directly,
  /// residual |dn_t - S dp_t| in the tangent plane.
  TwoRowSymmetric
};

/// How the umbilic (flag 2) and flat (flag 16) points are decided.
enum class UmbilicRule
{
  /// A significance test on the fit's own covariance (the default; see
  /// RobustCurvatureOptions::umbilic_confidence): umbilic where the anisotropy
  /// is not significantly non-zero, flat where neither curvature is; a
  /// criterion that does not depend on the sampling density.
  Significance,
  /// The paper's rule: umbilic when `k1 k2 > 0` and `min/max |k| >
  /// umbilic_ratio`, flat when `max |k| < flat_curvature / h`.
  Ratio,
  /// No umbilic or flat flag and no covariance of the shape operator (`s_cov`
  /// and the written `aniso_sigma` NaN; the jackknife, the test across scales
  /// and the settling by region skipped): for estimates whose flags nobody
  /// reads (the denoiser's and the outlier votes' own estimates). Every other
  /// field is as with the other rules.
  None
};

/// \brief Options of the estimator. Lengths in multiples of the spacing `h`
/// (boundary radius) or of the local base `h_i` (operating region).
struct RobustCurvatureOptions
{
  /// k-NN candidates for the minimum neighbourhood (ALGORITHM.md: about 24).
  int candidates{24};
  /// A sector is empty when it holds no candidate within this radius (in h).
  double boundary_radius{6.0};
  /// Operating region radius, in multiples of h_i.
  double region_factor{3.0};
  /// The form of the sample equation.
  SampleEquation sample_equation{SampleEquation::ThreeRow};
  /// IRLS iteration cap and tolerance (relative Frobenius change of S). The
  /// benchmark (bench/README.md) shows 1e-2 as accurate as 1e-6 to three
  /// digits of relRMS at a third of the iterations.
  int max_iterations{20};
  double tolerance{1e-2};
  /// Samples with residual above trim * sigma are dropped (paper: 2 sigma).
  double trim{2.0};
  /// Floor of sigma, relative to the mean |dn| of the samples (on clean data
  /// the median residual tends to zero).
  double sigma_floor{1e-3};
  /// Floor of the geometric weight 1 / (d^2 + (floor h_i)^2), d^2 the pair's
  /// mean squared distance to the centre: the paper's quadratic variance model.
  double geometric_floor{1.0};
  /// How umbilic and flat points are decided.
  UmbilicRule umbilic_rule{UmbilicRule::Significance};
  /// Significance rule: with `T = ((s_uu - s_vv) / 2, s_uv)` (`|k1 - k2| =
  /// 2 |T|`) and its covariance `Sigma_T` (CurvatureRecord::s_cov), a point is
  /// umbilic when `T' Sigma_T^-1 T` is below the chi-square(2) quantile of this
  /// probability, or when `|k1 - k2| <= umbilic_floor max(|k1|, |k2|)`.
  double umbilic_confidence{0.99};
  double umbilic_floor{0.05};
  /// Significance rule: flat (flag 16, and umbilic) when `s' Sigma_S^-1 s`,
  /// `s = (s_uu, s_uv, s_vv)`, is below the chi-square(3) quantile of this
  /// probability: neither curvature significantly non-zero.
  double flat_confidence{0.99};
  /// The jackknife variance of the final fit is multiplied by this: the
  /// samples reuse each normal in many pairs and neighbouring normals share
  /// their errors (PCA over overlapping neighbourhoods, then the corrected
  /// normals of the first pass), which no within-region estimate sees. The
  /// value is calibrated against the spread of repeated noise draws
  /// (docs/algorithm.md, "Umbilics by significance").
  double covariance_inflation{40.0};
  /// Significance rule, across scales: a point whose anisotropy (or
  /// curvature) is not significant over its operating region is tested again
  /// over regions grown by `umbilic_growth` up to this many h_i (with pairs
  /// in proportion to the radius), as long as each larger fit agrees with the
  /// previous one within its error; it is umbilic (flat) only when no scale
  /// shows a significant anisotropy (curvature). A denser scan needs a larger
  /// region in h_i to see the same curvature through the same relative noise.
  /// The record's curvature stays that of the operating region. 0 = the
  /// operating region only.
  double umbilic_max_factor{12.0};
  double umbilic_growth{2.0};
  /// Significance rule, by region: a connected set of umbilic points (or of
  /// non-umbilic points) with fewer than this many points, every neighbour of
  /// which has the other label, takes that label (0 = point by point only).
  std::size_t umbilic_min_component{4};
  /// Ratio rule (the paper's): umbilic when k1 k2 > 0 and min/max magnitude
  /// above this ratio, or flat: max |k| < flat_curvature / h.
  double umbilic_ratio{0.95};
  double flat_curvature{0.01};
  /// At most this many pairs per operating region (0 = every pair), chosen
  /// deterministically (evenly strided over the pair list). A uniform 3 h_i
  /// region has about 45 points (990 pairs); 300 of them lose 2% of relRMS on
  /// the noisy torus at a third of the cost, and bound the O(m^2) cost where
  /// noise or density inflates the region.
  std::size_t max_pairs{300};
  /// Per-point scale selection, an extension beyond the paper (whose region
  /// is fixed; docs/algorithm.md, "Per-point scale"): each
  /// point fits over `scale_count` nested regions, geometrically spaced from
  /// `scale_min_factor` to `scale_max_factor` h_i, and keeps the largest whose
  /// shape operator stays within the confidence sets of all the smaller ones
  /// (Lepski's rule, the intersection of confidence intervals). false = the
  /// paper's fixed operating region of `region_factor` h_i (with `max_pairs`).
  bool select_scale{false};
  double scale_min_factor{1.5};
  double scale_max_factor{6.0};
  int scale_count{5};
  /// The Wald statistic of the change between two nested estimates (against
  /// the variance of their difference under the noise pooled from the
  /// smallest region) above which the larger region is biased. Tuned by
  /// simulation on the test shapes (bench/curvature_sweep), not a textbook
  /// quantile. Each region fits at most `max_pairs` pairs (a hashed subset,
  /// nested across radii).
  double scale_threshold{100.0};
  /// The variance of the difference of nested estimates is taken as
  /// `(1 + floor) V_small - V_large`.
  double scale_difference_floor{0.1};
  /// The first this many passes choose each point's scale; later passes fit
  /// at the last choice, smoothed (the median of the point's and its minimum
  /// neighbourhood's choices, in h_i). Later passes differentiate the
  /// corrected normals, whose errors are shared over whole regions: the
  /// within-region variance no longer sees them.
  int scale_select_passes{1};
  /// First-order tensor model, an extension beyond the paper (whose tensor is
  /// constant over the operating region; docs/algorithm.md, "First-order
  /// tensor"): each pair's equation uses the tensor at the pair's midpoint
  /// `m`, `dn = (G + m_u G_u + m_v G_v) dp`, and the estimate is `G` at the
  /// centre, by IRLS again from the constant fit. Exact for cubic height
  /// fields: it removes most of the region's bias where the curvature varies
  /// (clean torus with exact normals 0.0090 -> 0.0029 relRMS), but its extra
  /// unknowns cost variance, so it is kept only where it differs
  /// significantly from the constant estimate (`first_order_threshold`). Off
  /// by default. Needs the three-row sample equation and the fixed region
  /// (not select_scale). The umbilic test's covariance stays the constant
  /// tensor's jackknife (at the first-order fit's weights where it is kept).
  bool first_order{false};
  /// With first_order: the first-order estimate is kept where the Wald
  /// statistic of its difference from the constant one, against the
  /// variance of the difference of the two nested estimates under noise alone
  /// (the scale ladder's rule, noise pooled from the first-order residuals),
  /// exceeds this; elsewhere the constant estimate (the lower variance) stays.
  /// Tuned by simulation (bench/curvature_sweep; 100 gains more on clean
  /// shapes and loses up to 3% under noise with PCA normals); 0 = the
  /// first-order estimate everywhere (worse under noise).
  double first_order_threshold{300.0};
  /// Later passes start the IRLS from the previous pass's tensor (in the new
  /// frame) instead of the least-squares fit over the minimum neighbourhood.
  bool warm_start{true};
  /// Passes: 1 is the paper's single estimate; each further pass re-runs the
  /// estimate on the corrected normals of the previous one (ALGORITHM.md's
  /// measured table: the second halves the error under noise). A stage that
  /// estimates a model itself uses its own `curvature_options.passes`.
  int passes{2};
  /// The cloud spacing h (absolute); 0 = the mean nearest-neighbour distance
  /// of the search surface.
  double spacing{0.0};
  /// The sample equation differentiates the input normals, so they must be
  /// consistently oriented: when more than this fraction of neighbouring
  /// pairs (each of up to 4096 evenly spread points with its 8 nearest
  /// neighbours) have opposed normals (more than 120 degrees apart), the
  /// estimate is refused and the message says to orient them first
  /// (locus::NormalOrientation, `locus normals`). 1 turns the check off.
  double max_opposed_normals{0.1};
  /// With locus::PointCurvature outputs, write the corrected normals (true)
  /// or keep the input normals (false).
  bool output_corrected_normals{false};
};

namespace detail {

/// \brief Checks every field of `options` (each failure names the field,
/// prefixed by `prefix`, e.g. "curvature_options.").
LOCUS_EXPORTS void checkOptions(const RobustCurvatureOptions& options,
                                OptionCheck& check,
                                const char* prefix = "");

} // namespace detail
} // namespace locus
