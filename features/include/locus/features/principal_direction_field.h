/// \file principal_direction_field.h
/// \brief PrincipalDirectionField: umbilic regions, their directions, optional
/// global smoothing of the principal directions (paper sections 4.3 and 5.1)
/// and the singularities of the resulting line field.
/// \ingroup features
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/lbfgs.h>
#include <locus/common/stage.h>
#include <locus/features/robust_curvature_options.h>

#include <pcl/pcl_base.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace locus {

/// \brief Options of PrincipalDirectionField (the class has a setter for each).
struct DirectionFieldOptions
{
  /// Regions of at least this many points get PCA directions (paper: "more
  /// than three points", so 4).
  std::size_t min_region_size{4};
  /// Two umbilic neighbours join one region only when their corrected normals
  /// are also within this angle (degrees; extension, see the class doc).
  double region_normal_angle{30.0};
  /// Two umbilic neighbours join one region only when each lies on the other's
  /// fitted surface (its tangent plane bent by its shape operator) within this
  /// many times the cloud's robust scale of those heights (floored at 0.01 h)
  /// plus their distance times the sine of region_surface_angle; 0 = no such
  /// test (extension, see the class doc).
  double region_surface_tolerance{3.0};
  /// The tilt (degrees) of a fitted plane against its neighbour that the
  /// surface test above forgives (normal errors grow heights with distance).
  double region_surface_angle{10.0};
  /// The PCA spectrum of a region is degenerate when its second eigenvalue is
  /// above this fraction of the first (a square face, a disc, a sphere): the
  /// directions then come from the boundary field or the reference.
  double degenerate_ratio{0.8};
  /// The boundary field decides a degenerate region's directions only when its
  /// 4-theta mean resultant length (0 = no agreement, 1 = every boundary
  /// direction on one cross) is at least this.
  double boundary_agreement{0.5};
  /// Smoothing weight `alpha` in [0, 1) of the global energy; 0 = no
  /// smoothing. Default 0.5: the direction-field benchmark's best over the
  /// torus and the ellipsoid at 0.25 and 0.5 h (docs/algorithm.md), and the
  /// field the line tracer follows.
  double smoothing{0.5};
  /// Clamp of the data term's anisotropy `c_i = max|k| / min|k|` (default 10,
  /// ALGORITHM.md's table).
  double anisotropy_clamp{10.0};
  /// L-BFGS iteration cap (default 200).
  int max_iterations{200};
  /// Ceres' function tolerance (relative decrease of the energy).
  double function_tolerance{1e-9};
  /// Ceres' gradient tolerance.
  double gradient_tolerance{1e-10};
  /// Ceres' parameter tolerance.
  double parameter_tolerance{1e-10};
  /// L-BFGS rank (Ceres' max_lbfgs_rank).
  int lbfgs_rank{20};
  /// Options of the estimate run when no model is given (the estimator's
  /// defaults: estimateCurvatureModel()).
  RobustCurvatureOptions curvature_options{};
};

namespace detail {
/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const DirectionFieldOptions& options,
                                OptionCheck& check);
} // namespace detail

/// Where the directions of an umbilic region came from.
enum class UmbilicDirectionSource : std::uint8_t
{
  Estimate, ///< too small for PCA: the per-point estimates are kept
  Pca,      ///< the leading PCA eigenvectors of region plus neighbours (paper)
  Boundary, ///< degenerate spectrum: the cross of the boundary field
  Reference ///< degenerate, no usable boundary field: the global reference
};

/// \brief One umbilic region: a connected set of umbilic points.
struct UmbilicRegion
{
  std::int32_t label{-1};      ///< its label in CurvatureModel::umbilicRegion()
  std::uint32_t size{0};       ///< umbilic points
  std::uint32_t neighbours{0}; ///< non-umbilic neighbours (its boundary ring)
  std::uint32_t first{0};      ///< lowest point index
  Eigen::Vector3d centroid{Eigen::Vector3d::Zero()}; ///< of the umbilic points
  /// PCA of region plus neighbours: second over first eigenvalue.
  double spectrum_ratio{0.0};
  UmbilicDirectionSource source{UmbilicDirectionSource::Estimate};
  /// The region counts as one cell of the singularity count (it has a closed
  /// boundary loop of neighbours; see PrincipalDirectionField).
  bool has_loop{false};
  /// Index of the line field along that loop (a multiple of 1/2; 0 otherwise).
  double loop_index{0.0};
};

/// \brief A singularity of the `d1` line field.
struct Singularity
{
  Eigen::Vector3d position{Eigen::Vector3d::Zero()}; ///< centroid of its points
  std::uint32_t point{0};          ///< the lowest point index of its cluster
  std::uint32_t points{0};         ///< points of its cluster (or of the region cell)
  double index{0.0};               ///< a non-zero multiple of 1/2
  std::int32_t umbilic_region{-1}; ///< the region cell it is, or -1
};

namespace detail {

/// \brief Labels connected components of umbilic points (estimated points with
/// FLAG_UMBILIC) over the minimum-neighbourhood graph, linking `i` and `j`
/// only when `w_i[p_j] > 0` and `w_j[p_i] > 0`. Labels are numbered by the
/// lowest point index of their region. Returns the region count.
/// `max_normal_angle` (degrees): linked points' corrected normals must also be
/// within this angle (as lines); 180 = no normal test. `surface_tolerance`:
/// each must lie on the other's fitted surface within this many times the
/// cloud's robust scale of such heights plus their distance times the sine of
/// `surface_angle` (DirectionFieldOptions::region_surface_tolerance and
/// region_surface_angle; tolerance 0 = no such test). `positions` one per
/// record.
LOCUS_EXPORTS std::size_t
labelUmbilicRegions(const std::vector<Eigen::Vector3d>& positions,
                    const CurvatureModel& model,
                    std::vector<std::int32_t>& labels,
                    double max_normal_angle,
                    double surface_tolerance,
                    double surface_angle);

/// \brief Sets the directions of the regions in `model` (labels already set),
/// returning one UmbilicRegion per label. `positions` one per record.
LOCUS_EXPORTS std::vector<UmbilicRegion>
assignUmbilicDirections(const std::vector<Eigen::Vector3d>& positions,
                        CurvatureModel& model,
                        const DirectionFieldOptions& options);

/// \brief The singularities of the `d1` field of `model` (see
/// PrincipalDirectionField for the scheme). Fills each region's `has_loop` and
/// `loop_index`. `ring_index` (optional) receives twice each point's ring
/// index (0 where none).
LOCUS_EXPORTS std::vector<Singularity>
findSingularities(const std::vector<Eigen::Vector3d>& positions,
                  const CurvatureModel& model,
                  std::vector<UmbilicRegion>& regions,
                  bool region_cells,
                  unsigned int threads,
                  std::vector<std::int8_t>* ring_index = nullptr);

/// \brief The smoothing energy on plain arrays. Variables: one angle `theta_v`
/// per usable point (estimated, finite frame, position and `d1`), measured
/// from the record's `u` towards `v`.
class LOCUS_EXPORTS DirectionSmoothingEnergy
{
public:
  DirectionSmoothingEnergy(const std::vector<Eigen::Vector3d>& positions,
                           const CurvatureModel& model,
                           const DirectionFieldOptions& options,
                           unsigned int threads);
  int numParameters() const { return static_cast<int>(points_.size()); }
  /// False when the pairs exceed 32-bit pair indices (over 4 billion; about
  /// 100 million points): the energy then has no variables.
  bool usable() const { return !too_many_pairs_; }
  std::size_t numPairs() const { return pair_j_.size(); }
  /// The start angles theta_0 (the current directions).
  const std::vector<double>& initialAngles() const { return theta0_; }
  /// Energy (and gradient when not null) at `x`. Bit-identical for any number
  /// of threads.
  bool evaluate(const double* x, double* cost, double* gradient) const;
  /// Writes d1 = cos(theta) u + sin(theta) v, d2 = w x d1 into `model`.
  void apply(const double* x, CurvatureModel& model) const;

private:
  /// Pair indices: 32 bits while the pairs fit (about 100M points).
  using PairIndex = std::uint32_t;
  /// Variable `a`'s own pairs (rows of the region weights): counted into
  /// pair_offsets_[a + 1], or (`fill`) written at pair_offsets_[a].
  void pairRow(const std::vector<Eigen::Vector3d>& positions,
               const CurvatureModel& model,
               const std::vector<std::int32_t>& variable,
               std::size_t a,
               bool fill);

  std::vector<std::uint32_t> points_;       // variable -> point (Morton order)
  std::vector<double> theta0_;              // per variable
  std::vector<double> data_weight_;         // (1 - alpha) c_i per variable
  std::vector<std::uint64_t> pair_offsets_; // own pairs of each variable
  std::vector<std::uint32_t> pair_j_;       // variable of the partner
  std::vector<double> pair_cos_;            // cos(phi_ij - phi_ji)
  std::vector<double> pair_sin_;            // sin(phi_ij - phi_ji)
  std::vector<std::uint64_t> in_offsets_;   // pairs naming the variable as j
  std::vector<PairIndex> in_pairs_;
  mutable std::vector<double> energy_;        // per variable, summed in order
  mutable std::vector<double> gradient_own_;  // per variable, own pairs
  mutable std::vector<double> pair_gradient_; // per pair, d/dq
  mutable std::vector<double> sin_;           // per variable, sin theta
  mutable std::vector<double> cos_;           // per variable, cos theta
  double alpha_{0.0};
  unsigned int threads_{1};
  bool too_many_pairs_{false};
};

/// What one smoothing solve did.
using DirectionSmoothingResult = LbfgsResult;

/// \brief Minimises `energy` from `x` (in place) with Ceres'
/// GradientProblemSolver (L-BFGS).
LOCUS_EXPORTS DirectionSmoothingResult
solveDirectionSmoothing(const DirectionSmoothingEnergy& energy,
                        const DirectionFieldOptions& options,
                        std::vector<double>& x,
                        const std::function<bool(double)>& progress);

} // namespace detail

/// \brief What the last PrincipalDirectionField::compute() did.
struct DirectionFieldReport : StageStatus
{
  std::size_t points{0};               ///< points of the input
  std::size_t umbilic_points{0};       ///< estimated points flagged umbilic
  std::size_t umbilic_regions{0};      ///< connected umbilic regions
  std::size_t singularities{0};        ///< of the output field
  std::size_t singularities_before{0}; ///< before smoothing
  double index_sum{0.0};               ///< sum of the output's indices
  bool smoothed{false};                ///< the smoothing solve ran and was used
  double initial_energy{0.0};          ///< smoothing energy before
  double final_energy{0.0};            ///< and after
  int iterations{0};                   ///< L-BFGS iterations
  std::string solver_summary;          ///< Ceres' brief report
};

/// \brief The principal-direction field of Kalogerakis, Nowrouzezahrai,
/// Simari, McCrae, Singh, "Extracting lines of curvature from noisy point
/// clouds", CAD 41(4), 2009: umbilic regions (section 5.1) and optional global
/// smoothing (section 4.3); the field the tracer and the mesher read.
///
/// \details Input: a cloud with normals and its CurvatureModel (from
/// RobustCurvatureEstimation; estimated at its defaults when not given).
/// Output: a copy of the model with new `d1`, `d2 = w x d1` and the umbilic
/// region labels (CurvatureModel::umbilicRegion()); `k1`, `k2`, frames and
/// flags unchanged. Steps, with every choice the paper leaves open:
///  1. **Umbilic regions.** Umbilic points are the estimated points the
///     estimator flagged FLAG_UMBILIC (ALGORITHM.md's rule). A region is a
///     connected component over the minimum-neighbourhood graph, an edge
///     `(i, j)` counting only when both fits gave the other a non-zero weight
///     (`w_i[p_j] > 0` and `w_j[p_i] > 0`), so that a crease-preserving fit
///     keeps the faces of a cube apart, **and** (extension) when their
///     corrected normals are within setRegionNormalAngle() (default 30
///     degrees, as lines). Measured: mutual weights alone join the faces of a
///     clean 6k cube with exact normals (6 of 27,511 links cross an edge, with
///     weights about 0.01: a flat fit accepts every coplanar pair, whichever
///     face it lies on), **and** (extension) when each lies on the other's
///     fitted surface: `|w_i . (p_j - p_i) + t' S_i t / 2|` at most
///     setRegionSurfaceTolerance() (default 3) times the cloud's robust scale
///     of these heights over the minimum neighbourhoods (floored at 0.01 h)
///     plus `|p_j - p_i| sin(setRegionSurfaceAngle())` (default 10 degrees,
///     for normal errors).
///     Measured: the corrected normals blend across a cube's edges within a
///     few spacings and the edge fits are uncertain enough to be umbilic, so
///     links of 24-35 degrees chain the faces of a clean 12k cube with exact
///     normals into one region through the edges; a blended normal leaves its
///     neighbours far off its tangent plane. Every region is labelled, in the
///     order of its lowest point index, so that the tracer can stop at its
///     boundary.
///  2. **Region directions.** For a region of more than three points (paper):
///     PCA of the positions of the region plus its non-umbilic neighbours;
///     `d1` is the tangent projection of an eigenvector of the two largest
///     eigenvalues. Which one becomes `d1` (the paper does not say): the
///     leading one, unless the neighbours' `d1` clearly prefer the other (mean
///     of `cos 2 angle` to the leading axis below -0.2), so that the field stays
///     continuous across the boundary and the result does not depend on the normals'
///     orientation (flipping the normals swaps `d1` and `d2` outside the regions).
///     Where the spectrum is degenerate (second eigenvalue above setDegenerateRatio(),
///     default 0.8 of the first: a square face, a disc, a sphere) the shape says
///     nothing: the directions come from the **boundary field**, the cross that the
///     neighbours' `d1`, projected on the region's PCA plane, agree on (mean of
///     `exp(4 i angle)`, used when its length is at least
///     setBoundaryAgreement(), default 0.5; `d1` chosen among the cross's two
///     lines as above); without one (no neighbours, as on a sphere, or a
///     field that turns around the region, as at a generic umbilic) from the
///     **reference**: the tangent projection of +z, or of +x where the normal
///     is (within 1e-3) parallel to z: on a sphere a field with two +1
///     singularities at the poles. Never from the noisy per-point estimates.
///  3. **Smoothing (setSmoothing(alpha), default 0.5; 0 turns it off).** Unknowns:
///     the angle `theta_i` of `d1` from the record's tangent axis `u`. Energy
///     `E = (1 - alpha) sum_i c_i sin^2(theta_i - theta_0i) + alpha sum_i
///     sum_j sin^2((theta_i - phi_ij) - (theta_j - phi_ji))`, `j` over the
///     points with non-zero weight in `i`'s fit, `phi_ij` the angle of `p_i -
///     p_j` projected on `i`'s tangent plane, `theta_0` the field of step 2.
///     This is the paper's energy plus the constant `alpha * #pairs`
///     (`-cos^2 = sin^2 - 1`), so that it is non-negative; it is invariant to
///     `n pi` in each `theta_i` (a line field). The paper's confidence
///     `|k_i1| / |k_i2|` is read as the anisotropy `c_i = max(|k1|, |k2|) /
///     min(|k1|, |k2|)` clamped to [1, setAnisotropyClamp()] (default 10):
///     independent of the normals' orientation (a signed `k1 / k2` is not) and
///     bounded on flat and cylindrical points. Analytic gradient; Ceres'
///     GradientProblemSolver, L-BFGS (the paper uses L-BFGS-B; there are no
///     bounds). Points that are not estimated take no part.
///  4. **Singularities** (LOCUS; the paper counts none). First the index of
///     the line field around the ring of each point's minimum neighbourhood
///     (ordered by angle in the point's tangent plane, every gap below 180
///     degrees): the ring's `d1` projected on that plane, the sum of the
///     wrapped changes of `2 angle` over `4 pi`. A singularity lies inside the
///     rings of a few neighbouring points, and a ring can alias a nearby one,
///     so the points with a non-zero ring index, plus (before smoothing) the
///     cells of the umbilic regions with region directions (points and
///     non-umbilic neighbours; regions of at most 200 points), are dilated by
///     one ring of the symmetrised neighbourhood graph and split into
///     connected clusters. Each cluster counts **once**, with the index of the
///     field along the loop of its outer neighbours (ordered by angle about
///     the cluster's centroid in its PCA plane); a cluster whose loop is not
///     closed (it touches an unestimated point, or two consecutive loop points
///     are 120 degrees or more apart seen from the centroid, as at the rim of
///     an open surface; FLAG_BOUNDARY alone, which noise sets on closed
///     surfaces too, does not open a loop), or of more than 600 points falls
///     back to counting its connected same-index ring points. Two singularities within
///     about two rings of each other are thus resolved together (a +1/2, -1/2 pair
///     cancels). A region cell is needed before smoothing because a region's
///     constant directions push its singularity onto its boundary; after
///     smoothing the regions' directions are variables like the others'.
///     On a closed surface the indices sum to its Euler characteristic when
///     every cluster has a loop (sphere 2, torus 0).
///
/// Deviations from the paper: the normal test on region links, the choice of
/// `d1` among the PCA axes, the boundary-field and reference rules, the
/// non-negative form of the energy, L-BFGS instead of L-BFGS-B, the clamped
/// anisotropy, the singularity count. Threads: OpenMP over points (rings, energy); the
/// result is bit-identical for any thread count. Bad input (empty cloud, a model of
/// another cloud, no estimated point): PCL_ERROR, compute() returns false and
/// the output model is left as it was.
///
/// \code
/// locus::RobustCurvatureEstimation<pcl::PointNormal, pcl::PointNormal,
///                                  locus::PointCurvature> est;
/// ... est.compute(curvatures);
/// locus::PrincipalDirectionField<pcl::PointNormal> field;
/// field.setInputCloud(cloud);
/// field.setCurvatureModel(est.getModel());
/// field.setSmoothing(0.3);                 // optional
/// locus::CurvatureModel directions;
/// if (field.compute(directions))
///   std::cout << field.getSingularities().size() << " singularities, "
///             << directions.umbilicRegionCount() << " umbilic regions\n";
/// \endcode
template <typename PointT>
class PrincipalDirectionField : public pcl::PCLBase<PointT>
{
protected:
  using PointCloud = pcl::PointCloud<PointT>;
  using pcl::PCLBase<PointT>::input_;

public:
  using Ptr = std::shared_ptr<PrincipalDirectionField<PointT>>;
  using ConstPtr = std::shared_ptr<const PrincipalDirectionField<PointT>>;

  /// \param[in] nr_threads threads (0 = all cores)
  explicit PrincipalDirectionField(unsigned int nr_threads = 0)
  {
    setNumberOfThreads(nr_threads);
  }

  /// Threads (0 = all cores). Not an option: results do not depend on it.
  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }

  /// \brief The curvature model of the input cloud. \return false (PCL_ERROR,
  /// not taken) when an input cloud is set and the model does not match it;
  /// checked again in compute().
  bool setCurvatureModel(const CurvatureModel::ConstPtr& model);
  void resetCurvatureModel() { input_model_.reset(); }

  /// \brief All options at once (DirectionFieldOptions documents each field
  /// and its default); checked by validate() in compute().
  void setOptions(const DirectionFieldOptions& options) { options_ = options; }
  const DirectionFieldOptions& getOptions() const { return options_; }
  void setMinRegionSize(std::size_t n) { options_.min_region_size = n; }
  void setRegionNormalAngle(double degrees) { options_.region_normal_angle = degrees; }
  void setRegionSurfaceTolerance(double t) { options_.region_surface_tolerance = t; }
  void setRegionSurfaceAngle(double degrees)
  {
    options_.region_surface_angle = degrees;
  }
  void setDegenerateRatio(double ratio) { options_.degenerate_ratio = ratio; }
  void setBoundaryAgreement(double a) { options_.boundary_agreement = a; }
  void setSmoothing(double alpha) { options_.smoothing = alpha; }
  void setAnisotropyClamp(double clamp) { options_.anisotropy_clamp = clamp; }
  void setMaxIterations(int n) { options_.max_iterations = n; }
  void setFunctionTolerance(double tol) { options_.function_tolerance = tol; }
  void setGradientTolerance(double tol) { options_.gradient_tolerance = tol; }
  void setParameterTolerance(double tol) { options_.parameter_tolerance = tol; }
  void setLbfgsRank(int rank) { options_.lbfgs_rank = rank; }
  void setCurvatureOptions(const RobustCurvatureOptions& options)
  {
    options_.curvature_options = options;
  }
  /// Progress in [0, 1]; return false to cancel (compute() then returns false).
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// \brief Checks every option and the input (a non-empty cloud, a model that
  /// matches it); PCL_ERROR names the bad option; the reason goes to
  /// `message` when given. compute() calls it.
  bool validate(std::string* message = nullptr) const;

  /// \brief Runs the steps on the input cloud. \return getReport().success:
  /// false on bad input or cancellation (PCL_ERROR / PCL_WARN say which);
  /// `output` is then unchanged.
  bool compute(CurvatureModel& output);

  /// What the last compute() did: counts, smoothing energies, seconds.
  const DirectionFieldReport& getReport() const { return report_; }
  /// The model of the last successful compute().
  CurvatureModel::ConstPtr getModel() const { return model_; }
  /// The umbilic regions of the last compute(), by label.
  const std::vector<UmbilicRegion>& getUmbilicRegions() const { return regions_; }
  /// Singularities of the output field.
  const std::vector<Singularity>& getSingularities() const { return singularities_; }
  /// Singularities of the field before smoothing (the same as
  /// getSingularities() without smoothing).
  const std::vector<Singularity>& getSingularitiesBeforeSmoothing() const
  {
    return singularities_before_;
  }

private:
  /// The given model, or one estimated with options_.curvature_options.
  CurvatureModel::ConstPtr modelOfInput();
  /// Fills report_'s counts from the final state.
  void countResults();

  DirectionFieldOptions options_;
  unsigned int threads_{1};
  ProgressCallback progress_;
  CurvatureModel::ConstPtr input_model_;
  CurvatureModel::ConstPtr model_;
  std::vector<UmbilicRegion> regions_;
  std::vector<Singularity> singularities_;
  std::vector<Singularity> singularities_before_;
  DirectionFieldReport report_;
};

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/features/impl/principal_direction_field.hpp>
#endif
