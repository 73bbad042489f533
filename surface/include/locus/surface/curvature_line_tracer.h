/// \file curvature_line_tracer.h
/// \brief CurvatureLineTracer: lines of principal curvature traced on the
/// cloud from given seeds (paper section 5.1; ALGORITHM.md stage 5).
/// \ingroup surface
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/features/principal_direction_field.h>
#include <locus/surface/surface_cells.h>

#include <pcl/PolygonMesh.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/surface/reconstruction.h>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace locus {

/// \brief Options of CurvatureLineTracer (the class has a setter of the same
/// name for each field). Lengths are in multiples of the cloud's spacing `h`
/// unless said otherwise.
struct CurvatureLineTracerOptions
{
  /// Every step starts at this fraction of the local nearest-neighbour
  /// distance (the paper's `s0`: half of it) and is then limited.
  double step_fraction{0.5};
  /// Step tolerance `tau` of the paper: a step `s` is limited to `s sqrt(tau /
  /// Delta)`, `Delta = |c' - c''| / s` (first against second order).
  double step_tolerance{0.01};
  /// Accept the second-order estimate `c''` (the direction averaged over the
  /// step: Heun's method) rather than the paper's backward-Euler `c'`; the
  /// error estimate `|c' - c''|` is the same. An extension: `c'` drifts by
  /// about `kappa_g s / 2` per unit length on a line of geodesic curvature
  /// `kappa_g` (docs/algorithm.md).
  bool second_order{true};
  /// A step limited by the tolerance is taken again at its new length, at most
  /// this many times (the last length is then accepted).
  int step_retries{3};
  /// A step limited below this fraction of `s0` stops the line (the direction
  /// turns faster than the sampling resolves: a singularity).
  double min_step_fraction{0.02};
  /// LOP iterations of each projection (ALGORITHM.md: 4-5).
  int lop_iterations{5};
  /// Width of the distance kernel of the projection and of the interpolation,
  /// in multiples of the local base `h_i` of the nearest data point: `theta(r)
  /// = exp(-(r / (kernel_width h_i))^2)` (LOP's `exp(-r^2 / (h/4)^2)` with its
  /// support `h = 4 kernel_width h_i`).
  double kernel_width{1.0};
  /// The line tolerance `eps` of the paper's density rule, a fraction of the
  /// bounding-box diagonal: lines of one family stop within `d(kappa) = 2
  /// sqrt(eps (2 / |kappa| - eps))` of each other, `kappa` the curvature
  /// across the line (ALGORITHM.md: 1e-4).
  double line_tolerance{1e-4};
  /// Clamp of `d(kappa)` from below (h).
  double min_separation{2.0};
  /// Clamp of `d(kappa)` from above (h).
  double max_separation{10.0};
  /// Constant line spacing `S` (h); 0 = the curvature-adaptive rule above.
  double spacing{0.0};
  /// With a constant spacing, a line stops within this fraction of `S` of
  /// another line of its family (Jobard and Lefer; ALGORITHM.md: 0.4).
  double stop_fraction{0.4};
  /// A line stops where its direction turns by more than this within one
  /// step (degrees): a crease or a singularity the step control missed.
  double max_turn{45.0};
  /// A step whose normal turns by more than this (degrees) beyond what the
  /// estimated curvature explains (`max(|k1|, |k2|)` times the step) crosses a
  /// crease: the line stops before it. Needed because the corrected normals
  /// blend across a crease within a few spacings, so that the umbilic regions
  /// of a cube's faces join through the edges (measured: 24 regions, one of
  /// them over three faces, on a clean 12k cube).
  double crease_angle{5.0};
  /// A flow point farther than this from its nearest data point, in multiples
  /// of that point's local base `h_i`, has left the data (a hole, a rim).
  /// Random samples leave gaps: 1.5 stopped 2 of 59 lines of a clean 20k torus
  /// network 1.7 and 3.5 h from the nearest point.
  double max_gap{2.5};
  /// Stop at a rim: where the nearest data point's cell is open
  /// (SurfaceCells::boundary), or at least half of the interpolation weight is
  /// on points flagged FLAG_BOUNDARY and a cell adjacent to the nearest one is
  /// open. FLAG_BOUNDARY alone does not stop a line: random sampling sets it
  /// on closed surfaces too (measured: it stopped 2 of 24 lines on a clean 20k
  /// torus, 2 of 24 on the ellipsoid); cells are open only at rims.
  bool stop_at_boundary{true};
  /// Bound on a line's length, in bounding-box diagonals.
  double max_length{10.0};
  /// Bound on a line's steps (both halves together).
  int max_steps{100000};
  /// In the constant-spacing mode a candidate seed starts a line only when no
  /// line of its family lies within this fraction of `S` (Jobard and Lefer:
  /// candidates are placed at `S` beside each line, so the test needs a
  /// margin below 1). In the adaptive mode the separation `d(kappa)` itself.
  double seed_fraction{0.9};
  /// Bound on the lines of a network (traceNetwork).
  int max_lines{200000};
  /// The network takes no seed inside an umbilic region smaller than a disc of
  /// this radius (h; at 4 h^2 of area per point): the small regions around
  /// isolated umbilics (the ellipsoid's, 50-62 points at 20k) have no lines
  /// of curvature, only the cross a region is given; large ones (a cube's
  /// face, a sphere) keep their lines. Default twice max_separation.
  double seed_region_radius{20.0};
  /// Where the field followed was smoothed globally (the model's
  /// directionsSmoothed(): PrincipalDirectionField with smoothing > 0), lines
  /// cross the boundaries of umbilic regions instead of stopping there: the
  /// paper's remedy for surfaces of umbilic and non-umbilic patches (section
  /// 5.1, "the global optimization ... can be used to globally smooth the
  /// directions"), whose region stops exist because an unsmoothed field jumps
  /// at those boundaries. Measured on the bunny's vertices (25% umbilic, 666
  /// regions): without it 611 of 764 line ends stop at a region and the mesh
  /// covers 32% of the points at 10 h; with it 97-99% at 5-6 h. False keeps
  /// the region stops of an unsmoothed field everywhere.
  bool cross_smoothed_regions{true};
  /// Where lines cross regions, the umbilics they stop at are the
  /// singularities of the smoothed field (PrincipalDirectionField's index
  /// test): a line stops when its nearest data point lies within this radius
  /// (h) of one, and no seed is taken there (the paper's stop 3, "the current
  /// flow point has distance less than the step size to an umbilic").
  double singularity_radius{2.0};
  /// Where lines cross regions, they still stop at an umbilic region whose
  /// unsmoothed field has a singularity (CurvatureModel::singularRegion) when a
  /// singularity of the smoothed field lies within this distance (h) of it:
  /// an isolated umbilic (the smoothing keeps it, if displaced: 3 to 13 h on
  /// the ellipsoid), not a pair of noise singularities the smoothing
  /// cancelled (the bunny: 305 singularities before smoothing, 53 after).
  double singular_region_reach{10.0};
  /// With a constant `spacing`, the spacing used shrinks on curved shapes when
  /// this is > 0: `S = clamp(spacing_turn / (k75 h), min_spacing, spacing)`,
  /// `k75` the 75th percentile of `max(|k1|, |k2|)` over the estimated points,
  /// so that neighbouring lines of a family are at most about `spacing_turn`
  /// radians of normal turn apart on three quarters of the surface. 0 = the
  /// spacing as given. CurvatureQuadMesher sets 0.4 (the reference torus,
  /// `k h = 0.035`, keeps 10 h; the bunny, `k75 h = 0.084`, gets 5 h).
  double spacing_turn{0.0};
  /// The smallest spacing `spacing_turn` chooses (h).
  double min_spacing{5.0};
  /// The field the lines follow, computed when the model given has no umbilic
  /// labels (it did not come from PrincipalDirectionField) or none is given
  /// (then its `curvature_options` estimate the model first). Smoothing 0.5 by
  /// default (DirectionFieldOptions).
  DirectionFieldOptions direction_options{};
  /// The surface-restricted Voronoi cells the segments are registered in.
  SurfaceCellsOptions cell_options{};
};

namespace detail {
/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const CurvatureLineTracerOptions& options,
                                OptionCheck& check);
} // namespace detail

/// Why one end of a line stopped.
enum class LineStop : std::uint8_t
{
  None,       ///< not stopped (an end still being traced)
  Closed,     ///< back at its start after having left it: a closed line
  Spiral,     ///< near its own earlier samples
  Proximity,  ///< within the separation of another line of its family
  Umbilic,    ///< reached an umbilic region other than its own
  LeftRegion, ///< left the umbilic region it started in
  Boundary,   ///< at a rim (an open cell, or mostly FLAG_BOUNDARY support)
  Crease,     ///< the normal turned faster than the curvature explains
  OffSurface, ///< no data under the flow point (beyond `max_gap`, no support)
  Turn,       ///< the direction turned by more than `max_turn` in a step
  StepLimit,  ///< the step control asked for less than `min_step_fraction`
  MaxLength,  ///< the length bound
  MaxSteps,   ///< the step bound
  InvalidSeed ///< the seed has no estimate, no cell or no direction
};
/// Number of LineStop values.
constexpr std::size_t kLineStopCount = 14;
/// Lower-case name of a stop reason ("closed", "proximity", ...).
LOCUS_EXPORTS const char* toString(LineStop stop);

/// One sample of a line of curvature (a flow point).
struct LineSample
{
  Eigen::Vector3f position{Eigen::Vector3f::Zero()};
  Eigen::Vector3f normal{Eigen::Vector3f::Zero()}; ///< interpolated, unit
  /// Unit tangent, oriented from the line's first sample to its last.
  Eigen::Vector3f direction{Eigen::Vector3f::Zero()};
  /// Principal curvature along the line (`k1` on a `d1` line, family 0).
  float k_along{0.f};
  /// Principal curvature across it (`k2` on a `d1` line): the density rule's.
  float k_across{0.f};
  /// Interpolated fit confidence of the data points under it, in [0, 1].
  float confidence{0.f};
  /// Signed arc length from the seed (negative on the backward half), as
  /// registered in SurfaceCells (FlowSegment::s0, s1).
  float arc{0.f};
  /// The nearest data point (the cell the sample lies in).
  std::uint32_t site{0};
};

/// Step statistics of one line.
struct LineStepStats
{
  std::size_t steps{0};          ///< accepted steps
  std::size_t retries{0};        ///< steps taken again, shorter, by the tolerance
  std::size_t lop_iterations{0}; ///< LOP iterations over every projection
  std::size_t projections{0};    ///< projections (three per attempt)
  double min_step{0.0};          ///< shortest accepted step (absolute)
  double max_step{0.0};          ///< longest
  double mean_step{0.0};         ///< mean accepted step
};

/// \brief A line of curvature: its samples from one end to the other, the
/// cells it crosses and why each end stopped.
struct CurvatureLine
{
  std::uint32_t id{0};        ///< its id in the registry (SurfaceCells' line)
  int family{0};              ///< 0: follows `d1` (curvature `k1`); 1: `d2`
  std::uint32_t seed{0};      ///< the data point it was seeded at
  std::size_t seed_sample{0}; ///< index of the seed's sample in `samples`
  std::vector<LineSample> samples;
  /// Closed: the last sample joins the first (the polyline repeats it).
  bool closed{false};
  /// Distance from the closing segment to the first sample (closed lines).
  double closure_gap{0.0};
  LineStop stop_start{LineStop::None}; ///< why the first sample's end stopped
  LineStop stop_end{LineStop::None};   ///< why the last sample's end stopped
  /// The cells it crosses, in order along the line (consecutive repeats
  /// removed).
  std::vector<std::uint32_t> cells;
  LineStepStats stats;
  /// Length of the polyline (the closing segment included).
  double length() const;
};

/// A seed of CurvatureLineTracer::reconstruct(): a data point and a family.
struct LineSeed
{
  std::uint32_t point{0}; ///< index into the input cloud
  int family{-1};         ///< 0 (`d1`), 1 (`d2`) or -1 (both, `d1` first)
};

/// \brief What the tracer did since its input was last set.
struct CurvatureLineTracerReport : StageStatus
{
  std::size_t points{0}; ///< of the input cloud
  std::size_t lines{0};  ///< traced (empty ones included)
  std::size_t lines_per_family[2]{0, 0};
  std::size_t closed_lines{0};
  std::size_t samples{0};   ///< over every line
  double total_length{0.0}; ///< absolute
  std::size_t steps{0};
  std::size_t retries{0};
  std::size_t lop_iterations{0};
  /// Why the ends stopped, indexed by LineStop (two ends per open line, one
  /// `closed` per closed line).
  std::array<std::size_t, kLineStopCount> stops{};
  double field_seconds{0.0};      ///< the model and field (when computed here)
  double cells_seconds{0.0};      ///< SurfaceCells::compute()
  double trace_seconds{0.0};      ///< tracing
  bool field_computed{false};     ///< the direction field was computed here
  std::size_t umbilic_regions{0}; ///< of the field followed
  /// Lines crossed umbilic regions (cross_smoothed_regions on a smoothed field).
  bool regions_crossed{false};
  /// Singularities of the field lines stop at (when regions_crossed).
  std::size_t singularities{0};
  /// The constant spacing used (h; spacing_turn may shrink it), 0 in the
  /// curvature-adaptive mode.
  double spacing{0.0};
  /// `k75 h`: the 75th percentile of `max(|k1|, |k2|)` times h.
  double curvature_75{0.0};
  std::size_t boundary_points{0}; ///< data points flagged FLAG_BOUNDARY
  /// traceNetwork(): seeds looked at, and those that started a line.
  std::size_t seeds_tried{0};
  std::size_t seeds_used{0};
  /// traceNetwork(): per family, the fraction of the estimated data points
  /// within the local line spacing (`d(kappa_across)` or `S`) of a line of
  /// that family.
  double coverage[2]{0.0, 0.0};
};

/// \brief A network of lines: what the mesher takes.
struct CurvatureLines
{
  std::vector<CurvatureLine> lines;
  /// The cells with every line's segments registered (a copy owned here).
  std::shared_ptr<const SurfaceCells> cells;
  /// The model the lines followed.
  CurvatureModel::ConstPtr model;
  /// Per family, as CurvatureLineTracerReport::coverage.
  double coverage[2]{0.0, 0.0};
};

namespace detail {

/// \brief The tracer's non-template core: the field, the cells, the per-point
/// data and the integrator (curvature_line_tracer.cpp).
class LOCUS_EXPORTS LineTracerEngine
{
public:
  /// \brief The field and the cells of `cloud`: `given` used as it is when it
  /// has umbilic labels, else PrincipalDirectionField run on it (or on an
  /// estimate when null). Returns false with `report.message` set.
  bool prepare(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
               const CurvatureModel::ConstPtr& given,
               const CurvatureLineTracerOptions& options,
               unsigned int threads,
               const ProgressCallback& progress,
               CurvatureLineTracerReport& report);
  bool ready() const { return ready_; }
  void reset();
  /// Traces and registers one line from data point `seed` (id = lines so
  /// far).
  CurvatureLine
  trace(std::uint32_t seed, int family, const CurvatureLineTracerOptions& options);
  /// Traces and registers one line from the position `x` (projected first;
  /// `reference` orients its direction, `hint` a data point near it).
  CurvatureLine traceAt(const Eigen::Vector3d& x,
                        const Eigen::Vector3d& reference,
                        std::uint32_t hint,
                        int family,
                        const CurvatureLineTracerOptions& options);
  /// Forgets every line (the field and the cells stay).
  void clearLines();
  /// \brief The network (see CurvatureLineTracer::traceNetwork), appended to
  /// `lines`; false when `progress` cancelled it.
  bool traceNetwork(const CurvatureLineTracerOptions& options,
                    const ProgressCallback& progress,
                    std::vector<CurvatureLine>& lines,
                    CurvatureLineTracerReport& report);
  /// Per family: the fraction of estimated points with a registered piece of
  /// that family within the local line spacing.
  double coverage(int family, const CurvatureLineTracerOptions& options) const;
  const CurvatureModel::ConstPtr& model() const { return model_; }
  /// `options` as the integrator runs them on this field: the spacing chosen
  /// by `spacing_turn` (see CurvatureLineTracerOptions).
  CurvatureLineTracerOptions resolve(const CurvatureLineTracerOptions& options) const;
  /// True when lines cross umbilic regions (cross_smoothed_regions on a
  /// smoothed field).
  bool crossesRegions(const CurvatureLineTracerOptions& options) const;
  /// `k75 h` of the field (see spacing_turn).
  double curvature75() const { return curvature_75_; }
  const SurfaceCells& cells() const { return cells_; }
  std::uint32_t lineCount() const { return lines_; }

  /// What a projection of a point onto the data gives.
  struct Projection
  {
    bool ok{false};
    Eigen::Vector3d position{Eigen::Vector3d::Zero()};
    Eigen::Vector3d normal{Eigen::Vector3d::Zero()};
    Eigen::Vector3d direction{Eigen::Vector3d::Zero()}; ///< the family's, tangent
    double k_along{0.0}, k_across{0.0}, confidence{0.0};
    std::uint32_t site{0};
    int lop_iterations{0};
    /// Share of the interpolation weight on points of the line's umbilic
    /// region (label `region` of project(); -1: on points of no region).
    double region_share{0.0};
    /// The umbilic label holding the most interpolation weight (-1: points of
    /// no region).
    std::int32_t majority_region{-1};
    /// Share of the interpolation weight on points flagged FLAG_BOUNDARY.
    double boundary_share{0.0};
  };
  /// \brief Projects `x` on the data under it (the corrector of one step): the
  /// points with non-zero weight in the fit of the nearest data point, LOP
  /// iterations keeping the normal component, the interpolation of normal,
  /// curvatures and direction (oriented along `reference`), re-projection.
  Projection project(const Eigen::Vector3d& x,
                     const Eigen::Vector3d& reference,
                     std::uint32_t hint,
                     int family,
                     std::int32_t region,
                     const CurvatureLineTracerOptions& options) const;
  /// The line separation at a sample (absolute): `d(kappa)` clamped, or the
  /// constant spacing's stop distance.
  double separation(double k_across, const CurvatureLineTracerOptions& options) const;
  /// The first step `s0` at data point i (absolute).
  double firstStep(std::uint32_t i, const CurvatureLineTracerOptions& options) const;
  /// The bounding-box diagonal of the valid points.
  double diagonal() const { return diagonal_; }

private:
  /// What crossing regions needs: flat_regions_, and (when lines cross
  /// regions) near_singularity_ and stop_regions_ from the singularities of
  /// the field; returns their count.
  std::size_t prepareCrossing(const CurvatureLineTracerOptions& options,
                              unsigned int threads);
  struct Half; // one half of a line being traced (curvature_line_tracer.cpp)
  /// Both halves from the projected seed `p0` into `line` (id, family set).
  void traceFrom(const Projection& p0,
                 std::int32_t region,
                 const CurvatureLineTracerOptions& options,
                 CurvatureLine& line);
  struct Support; // the data points under a projection
  /// Normal, curvatures, direction and confidence at `x` (into `out`).
  bool interpolate(const Support& support,
                   const Eigen::Vector3d& x,
                   const Eigen::Vector3d& reference,
                   int family,
                   Projection& out) const;
  /// LOP iterations moving `x` along `out.normal`.
  bool lop(const Support& support,
           const CurvatureLineTracerOptions& options,
           Eigen::Vector3d& x,
           Projection& out) const;
  /// Traces one half from the seed's projection along `sign` times its
  /// direction; appends samples; returns why it stopped.
  LineStop traceHalf(Half& half, const CurvatureLineTracerOptions& options);
  /// One step of a half; false with `stop` set when the line ends there.
  bool step(Half& half, const CurvatureLineTracerOptions& options, LineStop& stop);
  /// The same-family pieces that may lie within `sep` of the half's last
  /// sample, into `half.near` (cached across steps).
  void nearPieces(Half& half, double sep) const;
  /// The stopping rules at a new sample (proximity, spiral, closure, regions,
  /// boundary, bounds).
  LineStop stopAt(Half& half,
                  const Eigen::Vector3d& prev,
                  const CurvatureLineTracerOptions& options);
  /// True when the flow point `p` with nearest data point `q` is at a rim
  /// (stop_at_boundary).
  bool atRim(std::uint32_t q, const Projection& p) const;
  /// Where less than half of the weight at `next` is on the half's territory
  /// (its umbilic region, or points of none): true when the line goes on into
  /// the territory of most of the weight (crossesRegions(), and not from one
  /// region straight into another), updating `half.region`.
  bool enterRegion(Half& half, const Projection& next) const;
  /// True when the step from the half's last sample to `next` crosses a
  /// crease (crease_angle).
  bool creaseBetween(const Half& half,
                     const Projection& next,
                     const CurvatureLineTracerOptions& options) const;
  /// The seeds of the priority queue: estimated points with a cell, outside
  /// umbilic regions smaller than a disc of `seed_region_radius` (h), by
  /// decreasing confidence `sum_i w_i[p_j]`, ties by index.
  std::vector<std::uint32_t> seedOrder(double seed_region_radius) const;
  /// The network of one family.
  bool traceFamily(int family,
                   const std::vector<std::uint32_t>& order,
                   const CurvatureLineTracerOptions& options,
                   const std::function<bool(double)>& progress,
                   std::vector<CurvatureLine>& lines,
                   CurvatureLineTracerReport& report);
  /// A candidate seed (constant spacing) on the surface at `spacing` from the
  /// sample `s` on the side `across`; false when off the data.
  bool candidateBeside(const LineSample& s,
                       const Eigen::Vector3d& across,
                       double spacing,
                       int family,
                       const CurvatureLineTracerOptions& options,
                       Eigen::Vector3d& x) const;
  /// The distance a seed must keep from lines of its family.
  double seedSeparation(double k_across,
                        const CurvatureLineTracerOptions& options) const;
  /// Registers the segment between the half's last two samples.
  void registerSegment(Half& half);
  /// The id of a new line of `family`: lines so far, or (while the families
  /// are traced at once) the family's own count, placed afterwards.
  std::uint32_t newId(int family)
  {
    return split_ids_ ? family_ids_[family & 1]++ : lines_++;
  }
  /// Both families at once, one thread each (traceNetwork with 2 or more
  /// threads), with the serial result.
  bool traceFamiliesAtOnce(const std::vector<std::uint32_t>& order,
                           const CurvatureLineTracerOptions& options,
                           const ProgressCallback& progress,
                           std::vector<CurvatureLine>& lines,
                           CurvatureLineTracerReport& report);

  bool ready_{false};
  CurvatureModel::ConstPtr model_;
  SurfaceCells cells_;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<double> nearest_;          ///< nearest-neighbour distance per point
  std::vector<Eigen::Vector3d> normals_; ///< corrected (else input) normals
  double diagonal_{0.0};
  double spacing_{0.0};
  double curvature_75_{0.0}; ///< k75 h (spacing_turn)
  /// Per point: within singularity_radius of a singularity of the field
  /// (computed when lines cross regions).
  std::vector<std::uint8_t> near_singularity_;
  /// Per umbilic region: lines crossing regions stop at it
  /// (singular_region_reach).
  std::vector<std::uint8_t> stop_regions_;
  /// Per umbilic region: most of its points are FLAG_FLAT.
  std::vector<std::uint8_t> flat_regions_;
  std::uint32_t lines_{0};
  unsigned int threads_{1};
  bool split_ids_{false};
  std::uint32_t family_ids_[2]{0, 0};
};

} // namespace detail

/// \brief Lines of principal curvature on a point cloud (Kalogerakis,
/// Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of curvature from
/// noisy point clouds", CAD 41(4), 2009, section 5.1), from given seeds.
///
/// \details **Input.** A cloud with normals (usually the denoised one) and,
/// optionally, its CurvatureModel. A model from PrincipalDirectionField (it
/// has umbilic labels) is followed as it is; any other model gets the field
/// of `direction_options` first (smoothing 0.5 by default), and without a
/// model the cloud's is estimated with `direction_options.curvature_options`.
/// The field's model and the cells are computed once per input (the first
/// traceLine() or reconstruct()). Indices (setIndices) are not used: lines run
/// over the whole cloud.
///
/// **A line** (traceLine(seed, family)): the seed's data point is projected
/// onto the data (below), and the line is traced along `+d` and then along
/// `-d` of its family (`d1` for family 0, `d2` for 1); the two halves are one
/// line, its samples ordered from the end of the backward half to the end of
/// the forward one. Each step (paper, ALGORITHM.md):
///  1. `c = c_prev + s d_prev`, `s` starting at `s0 = step_fraction` times
///     the nearest-neighbour distance of the nearest data point;
///  2. the **projection**: the nearest data point `q` (SurfaceCells::locate);
///     the points with non-zero weight in `q`'s fit (CurvatureModel::
///     regionIndices / regionWeights); `lop_iterations` LOP iterations on
///     them, each moving `c` by the normal component of the LOP update (with
///     one point, LOP's repulsion vanishes and its update is the weighted
///     L1-median step `sum_j alpha_j p_j / sum_j alpha_j`, `alpha_j = w_q[p_j]
///     theta(|c - p_j|) / |c - p_j|`; its tangential part would pull `c` back
///     toward the data); the interpolation of normal, `k1`, `k2` and the
///     family's direction by the weights `w_q[p_j] theta(|c - p_j|)` (the
///     directions sign-aligned with `d_prev`: a line field); a second
///     projection with the interpolated normal;
///  3. `c' = proj(c_prev + s d')`, `d'` the direction at `proj(c)` (the
///     paper's backward Euler step), and the second-order estimate `c'' =
///     proj(c_prev + s (d_prev + d') / 2)`; `Delta = |c' - c''| / s`; when `s
///     sqrt(tau / Delta) < s` the step is taken again at that length (at most
///     `step_retries` times); `c'` is accepted;
///  4. the segment `c_prev -> c'` is split at the cell crossings and
///     registered in SurfaceCells (a documented equivalent of the paper's step
///     limit at each crossing: the pieces are the same);
///  5. the stopping rules. First those that drop the new sample: the step
///     bound (`max_steps`); `OffSurface` (no support, or the nearest data point
///     farther than `max_gap h_i`); `Boundary` (with `stop_at_boundary`: its
///     cell is open, or at least half of the interpolation weight is on points
///     flagged FLAG_BOUNDARY next to an open cell); `Umbilic` / `LeftRegion` (less than
///     half of the interpolation weight on points of the seed's umbilic region, or, for
///     a line seeded outside the regions, on points of no region; on a smoothed field,
///     with `cross_smoothed_regions`, a line seeded outside the flat regions crosses
///     instead, and stops (`Umbilic`) only from one region straight into another, at
///     a region around an umbilic the smoothing kept, or within
///     `singularity_radius` of a singularity of the field); `StepLimit` also when a
///     step lands where it began (a stalled line); `Crease` (a step
///     onto a point that neither its own fit nor the last site's kept, or a normal that
///     turns by more than `crease_angle` beyond the estimated curvature times the
///     step); `Turn` (more than `max_turn` within a step, after halving it);
///     `StepLimit` (the tolerance asks for less than `min_step_fraction s0`). Then, the
///     sample kept and registered: `MaxLength`; `Closed` (forward half: after having
///     left the ball of two reaches, a reach being two steps, and run four, the start
///     lies within a reach ahead or the last segment passed within a reach of it; the
///     closing segment is registered); `Proximity` (within the separation of
///     another registered line of its family: `d(kappa_across)` clamped to
///     `[min_separation, max_separation] h`, or `stop_fraction S`); `Spiral`
///     (within the separation of its own samples farther than twice the
///     separation plus four steps along the line; the start zone excepted on
///     the forward half, where closure decides).
///
/// **Sharp features**: the projection and the interpolation use only the
/// points the nearest point's robust fit kept, so near a crease a line stays
/// on its side (on the cube each face is a flat umbilic region: lines stop at
/// its edges).
///
/// **Deviations** (each measured in docs/algorithm.md): the cells are the
/// surface-restricted ones (SurfaceCells); a step is split at crossings
/// rather than shortened to them; the distance kernel in the interpolation and
/// the floor of LOP's `1 / r` at `h_i / 4`; the interpolation by a weighted
/// linear fit (the paper's weighted average is its degree-0 case); the
/// second-order step accepted (`second_order`); `Delta` relative to the step,
/// not to `|c'|` (the paper's `|c_i'|` depends on the origin); `s0` from the
/// nearest neighbour floored at `0.15 h_i`; the umbilic rule by the region's
/// share of the weight (the paper: within a step of an umbilic point); the
/// `Crease`, `Turn`, `StepLimit`, `OffSurface` and bound rules.
///
/// **The network** (traceNetwork(), or reconstruct() without seeds): per
/// family, seeds by the paper's priority queue, or evenly spaced (Jobard and
/// Lefer) with a constant spacing; see traceNetwork().
///
/// **Output** of reconstruct(pcl::PolygonMesh&): the seeds of setSeeds(),
/// traced in order (each line registered before the next, so later lines stop
/// against earlier ones), or the network when no seeds are set; `output.cloud` holds
/// every sample (fields x y z normal_x normal_y normal_z k_along k_across confidence
/// arc line_id family), one `pcl::Vertices` per line in sample order (PCL's
/// `addPolylineFromPolygonMesh` draws it); a closed line repeats its first
/// index at its end. Lines of fewer than two samples are left out.
///
/// **Contract.** Sequential tracing: deterministic, and the field and cells
/// are bit-identical for any thread count. Bad input (no or empty cloud, a
/// model of another cloud, bad options, a seed out of range): PCL_ERROR, false or an
/// empty line whose ends say `InvalidSeed`, and getReport().message says why.
///
/// \code
/// locus::CurvatureLineTracer<pcl::PointNormal> tracer;
/// tracer.setInputCloud(cloud);                 // with normals
/// tracer.setCurvatureModel(field.getModel());  // optional
/// const locus::CurvatureLine line = tracer.traceLine(seed, 0);  // along d1
/// std::cout << line.samples.size() << " samples, "
///           << locus::toString(line.stop_end) << "\n";
/// tracer.setSeeds({{seed, -1}});               // both families
/// pcl::PolygonMesh lines;
/// tracer.reconstruct(lines);                   // pcl_viewer draws it
/// \endcode
template <typename PointT>
class CurvatureLineTracer : public pcl::PCLSurfaceBase<PointT>
{
protected:
  using PointCloud = pcl::PointCloud<PointT>;
  using PointCloudConstPtr = typename PointCloud::ConstPtr;
  using pcl::PCLSurfaceBase<PointT>::input_;

public:
  using Ptr = std::shared_ptr<CurvatureLineTracer<PointT>>;
  using ConstPtr = std::shared_ptr<const CurvatureLineTracer<PointT>>;

  /// \param[in] nr_threads threads of the field and the cells (0 = all cores)
  explicit CurvatureLineTracer(unsigned int nr_threads = 0)
  {
    setNumberOfThreads(nr_threads);
  }

  /// Threads (0 = all cores) of the field, the cells and the network (with 2
  /// or more, its two families are traced at once). Not an option: results do
  /// not depend on it.
  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }

  /// The cloud the lines run on; forgets the field, the cells and the lines.
  void setInputCloud(const PointCloudConstPtr& cloud) override;
  /// \brief The model of the input cloud (see the class doc). \return false
  /// (PCL_ERROR, not taken) when it does not match the input cloud.
  bool setCurvatureModel(const CurvatureModel::ConstPtr& model);
  void resetCurvatureModel();

  /// \brief All options at once (CurvatureLineTracerOptions documents each
  /// field); forgets the field and the cells. Checked by validate().
  void setOptions(const CurvatureLineTracerOptions& options);
  const CurvatureLineTracerOptions& getOptions() const { return options_; }
  void setStepFraction(double f) { options_.step_fraction = f; }
  void setStepTolerance(double tau) { options_.step_tolerance = tau; }
  void setStepRetries(int n) { options_.step_retries = n; }
  void setSecondOrder(bool on) { options_.second_order = on; }
  void setMinStepFraction(double f) { options_.min_step_fraction = f; }
  void setLopIterations(int n) { options_.lop_iterations = n; }
  void setKernelWidth(double w) { options_.kernel_width = w; }
  void setLineTolerance(double eps) { options_.line_tolerance = eps; }
  void setMinSeparation(double d) { options_.min_separation = d; }
  void setMaxSeparation(double d) { options_.max_separation = d; }
  void setSpacing(double s) { options_.spacing = s; }
  void setStopFraction(double f) { options_.stop_fraction = f; }
  void setMaxTurn(double degrees) { options_.max_turn = degrees; }
  void setCreaseAngle(double degrees) { options_.crease_angle = degrees; }
  void setMaxGap(double g) { options_.max_gap = g; }
  void setStopAtBoundary(bool stop) { options_.stop_at_boundary = stop; }
  void setMaxLength(double diagonals) { options_.max_length = diagonals; }
  void setMaxSteps(int n) { options_.max_steps = n; }
  void setSeedFraction(double f) { options_.seed_fraction = f; }
  void setMaxLines(int n) { options_.max_lines = n; }
  void setSeedRegionRadius(double r) { options_.seed_region_radius = r; }
  /// The field's options (forgets the field and the cells).
  void setDirectionOptions(const DirectionFieldOptions& options);
  /// The cells' options (forgets the field and the cells).
  void setCellOptions(const SurfaceCellsOptions& options);
  /// Progress in [0, 1] of the preparation and of reconstruct(); return false
  /// to cancel. Called on the calling thread only.
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// \brief Checks every option and the input (a non-empty cloud, a model
  /// that matches it); PCL_ERROR names the bad option; the reason goes to
  /// `message` when given.
  bool validate(std::string* message = nullptr) const;

  /// \brief Computes the field and the cells now (traceLine() and
  /// reconstruct() do it when needed). \return getReport().success
  bool prepare();

  /// \brief Traces one line from data point `seed` along family `family` (0:
  /// `d1`, 1: `d2`) and registers it, so that later lines stop against it. A
  /// bad seed or input gives an empty line whose ends say `InvalidSeed`
  /// (PCL_ERROR says why).
  CurvatureLine traceLine(std::uint32_t seed, int family);
  /// Forgets every traced line (their registration included).
  void clearLines();
  /// \brief Clears the lines and traces the network over the whole cloud
  /// (paper section 5.1): per family, seeds from the priority queue of data
  /// points by confidence `sum_i w_i[p_j]` (highest first, ties by index),
  /// none inside umbilic regions smaller than `seed_region_radius`;
  /// a seed within the separation of a line of its family starts none. With a
  /// constant spacing `S` (setSpacing) the lines are evenly spaced (Jobard and
  /// Lefer): candidate seeds at `S` on both sides of every traced line, every
  /// `S / 2` along it, are taken first, and a candidate starts a line when no
  /// line of its family lies within `seed_fraction S`; the queue is used when
  /// no candidate is left. Lines of fewer than two samples are not kept.
  /// Sequential: the same lines for any thread count. Coverage per family in
  /// the report and `out`. \return getReport().success (false on bad input or
  /// cancellation).
  bool traceNetwork(CurvatureLines& out);
  /// The lines traced since the input was set, in order.
  const std::vector<CurvatureLine>& getLines() const { return lines_; }

  /// The seeds reconstruct() traces, in order.
  void setSeeds(std::vector<LineSeed> seeds) { seeds_ = std::move(seeds); }
  const std::vector<LineSeed>& getSeeds() const { return seeds_; }

  /// \brief Clears the lines, traces the seeds of setSeeds() (or, when there
  /// are none, the network: traceNetwork()) and writes them as polylines (see
  /// the class doc). On failure `output` is left empty.
  void reconstruct(pcl::PolygonMesh& output) override;

  /// What the tracer did since the input was set.
  const CurvatureLineTracerReport& getReport() const { return report_; }
  /// The model the lines follow (null before prepare()).
  CurvatureModel::ConstPtr getModel() const { return engine_.model(); }
  /// The cells and the registry of the traced segments.
  const SurfaceCells& getCells() const { return engine_.cells(); }

protected:
  std::string getClassName() const override { return "CurvatureLineTracer"; }

private:
  /// Forgets the field, the cells and the lines (their input changed).
  void forget();
  /// Adds a finished line to the report's counts.
  void count(const CurvatureLine& line);

  CurvatureLineTracerOptions options_;
  unsigned int threads_{1};
  ProgressCallback progress_;
  CurvatureModel::ConstPtr input_model_;
  detail::LineTracerEngine engine_;
  std::vector<CurvatureLine> lines_;
  std::vector<LineSeed> seeds_;
  CurvatureLineTracerReport report_;
};

/// \brief The lines as one polyline mesh (the cloud of every sample, one
/// `pcl::Vertices` per line of at least two samples; a closed line repeats its
/// first index).
LOCUS_EXPORTS void linesToPolygonMesh(const std::vector<CurvatureLine>& lines,
                                      pcl::PolygonMesh& output);

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/surface/impl/curvature_line_tracer.hpp>
#endif
