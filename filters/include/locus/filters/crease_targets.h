/// \file crease_targets.h
/// \brief The options of NormalDrivenDenoising's crease-aware targets
/// (deviation from the paper; docs/algorithm.md explains each step and its
/// measurements).
/// \ingroup filters
#pragma once

#include <locus/common/export.h>
#include <locus/common/stage.h>

namespace locus {

/// \brief The crease-aware targets and fans of NormalDrivenDenoising (used when
/// NormalDenoisingOptions::crease_targets is on): a centre takes the candidate
/// among its own and its nearest region points' normals whose plane through
/// those points fits best (Geman-McClure score), and its fan keeps only the
/// neighbours that plane supports. Lengths in robust noise scales `s` unless
/// said otherwise.
struct CreaseTargetOptions
{
  /// Residual, in robust noise scales, beyond which a neighbour is not
  /// supported by the centre's plane (with crease_targets).
  double support_scales{3.0};
  /// Rounds of the crease-aware choice (each one choosing among the previous
  /// round's targets).
  int rounds{4};
  /// A neighbour's normal replaces the centre's own only when its score is
  /// lower by this fraction (with crease_targets; 0: any better score;
  /// zone_margin in a crease zone).
  double margin{0.1};
  /// When positive, only centres whose own plane's mean Geman-McClure misfit
  /// exceeds this many times the lower quartile over centres look for another
  /// normal, and only their fans are cut to the supported neighbours
  /// (with crease_targets; 0: every centre).
  double gate{1.5};
  /// When positive, also only centres whose region the fitted quadric (stage
  /// 1's tensor) leaves a mean Geman-McClure misfit of more than this many
  /// times pure noise's (0.344) look for another normal: a smooth or clean
  /// patch, which the quadric explains, keeps its corrected normal
  /// (with crease_targets; default 0 = off; with gate 0 it keeps a clean
  /// sphere still).
  double quadric_gate{0.0};
  /// An edge point (two faces) needs at least this share of its local set
  /// within line_band noise scales (at least h) of its faces' line: a
  /// sharp edge has
  /// points on its line, while a rounded edge (a fillet), which two planes
  /// also explain, leaves it empty, its surface a sagitta away (0: no test).
  double line_share{0.2};
  /// See line_share.
  double line_band{2.0};
  /// Crease zones: after each outer iteration the coherent edge points (those
  /// with at least zone_support edge points in their operating region
  /// whose lines run within zone_angle of theirs and pass within the
  /// support band of their line), grown zone_hops times by the
  /// operating regions, mark the crease zone of the next one (the first outer
  /// iteration's comes from a trial energy on the input). In a zone every
  /// centre makes the crease-aware choice (no gate; quadric_gate
  /// still applies) with zone_margin, and a coherent edge point's final
  /// snap is limited by snap_reach only, not snap_limit. An
  /// isolated edge point on a noisy smooth patch marks nothing (with crease_targets;
  /// default on).
  bool zones{true};
  /// See zones.
  int zone_support{3};
  /// See zones (degrees).
  double zone_angle{20.0};
  /// See zones.
  double zone_margin{0.0};
  /// The zone: the coherent edge points grown this many times by the
  /// operating regions (zones).
  int zone_hops{2};
  /// The crease-aware choice, the refit and the two-plane test use the
  /// centre's `K` nearest region points, `K = points * max(1, (s /
  /// (points_noise h))^2)`: a local set, so that near a crease it holds
  /// little of the other face, grown with the noise so that the plane's
  /// noise-limited normal stays as precise as at `s = points_noise h`
  /// (0: the whole operating region).
  int points{38};
  /// See points.
  double points_noise{0.6};
  /// Crease-aware candidate planes pass through the centre (their offset
  /// limited to 2 noise scales) instead of taking the median height of the
  /// region: the median follows the region's majority face, which near an edge
  /// is often the other face (with crease_targets; default on).
  bool anchor{true};
  /// The chosen candidate plane is refitted to the region by a robust
  /// (Geman-McClure weighted) plane fit, so that a target is a face's fitted
  /// normal rather than a neighbour's noisy estimate (with crease_targets; default
  /// on).
  bool refine{true};
  /// The refit's Geman-McClure scale, in noise scales (refine): below 1
  /// it follows the face the plane starts on instead of tilting towards the
  /// other face's points near the edge.
  double refine_scale{0.5};
  /// The two-plane side test of the crease-aware choice: the centre takes the
  /// face (half-plane of the chosen plane or of the other face's, bounded by
  /// their intersection) it is nearer to (with crease_targets; default on).
  bool wedge{true};
  /// The two-plane test: the first plane's outliers lie beyond this many
  /// noise scales, and the second plane explains at least this share of the
  /// points (wedge).
  double wedge_band{3.0};
  /// See wedge_band.
  double wedge_share{0.15};
  /// Edge points (within the noise band of the wedge's edge line) keep both
  /// faces: their fan triangles on the second face target its normal, and
  /// they may move across the edge by the normal bound (wedge; default
  /// on).
  bool two_face{true};
  /// Crease-aware centres and edge points build their fans from their this
  /// many nearest region points (0: the minimum neighbourhood, as other
  /// centres): more neighbours per face average an edge point's two planes.
  int fan_points{10};
  /// The crease fans grow with the noise as the local set does (points):
  /// `fan_points max(1, (s / (points_noise h))^2)` points, so that each
  /// face's plane in the fan stays as precise as at `s = points_noise h`
  /// (false: fan_points at every noise).
  bool fan_grows{true};
  /// The grown fan's largest size (0: no limit; never below fan_points):
  /// bounded work per point on very noisy clouds (a torus at 1% of its
  /// diagonal, `s` about 2 h, would otherwise take 110 points).
  int fan_points_max{40};
  /// After the last outer iteration each edge point is placed on the line of
  /// its two faces, both refitted to its region of the moved cloud
  /// (two_face; default on).
  bool snap{true};
  /// The snap moves a point by at most this many noise scales (snap).
  double snap_reach{3.0};
  /// ... and stays within this many spacings h of its input position (the
  /// drift bound: under one spacing per point), except at coherent edge
  /// points (zones), which only the reach limits.
  double snap_limit{0.75};
  /// Crease-aware candidates: only normals turned by at least this many
  /// degrees from the centre's own target compete with it.
  double min_turn{10.0};
  /// Crease-aware candidates include the input normals of the region.
  bool input_candidates{true};
};

namespace detail {
/// Checks every field of `options`, each named with `prefix` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const CreaseTargetOptions& options,
                                OptionCheck& check,
                                const char* prefix = "");
} // namespace detail
} // namespace locus
