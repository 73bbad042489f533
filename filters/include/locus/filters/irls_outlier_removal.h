/// \file irls_outlier_removal.h
/// \brief IRLSOutlierRemoval: surface outliers rejected by the votes of the
/// robust curvature fits' final IRLS weights (paper section 4.1).
/// \ingroup filters
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/features/robust_curvature_options.h>

#include <pcl/filters/filter_indices.h>

#include <Eigen/Geometry>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace locus {

/// Why a point was removed (the first rule that claimed it).
enum class OutlierReason : std::uint8_t
{
  Kept = 0,         ///< not removed
  NonFinite,        ///< non-finite coordinates, or a zero or non-finite normal
  Voted,            ///< more than the vote fraction of its votes say "outlier"
  IsolatedBoundary, ///< an isolated boundary point (paper; see the class doc)
  Unsupported,      ///< no coherent surface around it (extension; class doc)
  SmallComponent    ///< a small support-graph component far from the surface
};

/// Which of the points a fit uses vote about it (see IRLSOutlierRemoval).
enum class OutlierVoteScope
{
  /// Only partners each inside the other's operating region (ALGORITHM.md).
  /// The default.
  Mutual,
  /// Every point `p_j` the fit at `p_i` uses; when `p_i` lies outside `p_j`'s
  /// operating region, `w_j[p_i] = 0` (the paper's sparse weight vectors are
  /// zero there) and the vote says "outlier". Measured: a point whose region is
  /// larger than its neighbours' collects such votes from its rim: 1 to 2% of
  /// the surface points of a torus or sphere with outliers are voted out.
  Used
};

/// When the fit at `p_j` accepts `p_i` (see IRLSOutlierRemoval).
enum class OutlierAcceptance
{
  /// The weight test alone (the paper's `w_j[p_i] > 0`, read as "not
  /// negligible").
  Weight,
  /// The weight test and the height test (extension). The default.
  WeightAndHeight,
  /// The height test alone.
  Height
};

/// Edges of the graph of the component rule (see IRLSOutlierRemoval).
enum class OutlierComponentEdges
{
  /// Two reliable fits that accept each other; a point whose own fit is
  /// unreliable joins the nearest reliable fit that accepts it. The default.
  Accepted,
  /// Only two reliable fits that accept each other.
  Mutual
};

/// \brief What the last filter() did. Counts are of points of the input's
/// indices; each removed point is counted once, under the first rule that
/// claimed it (rules run in the order of the fields).
struct IRLSOutlierReport : StageStatus
{
  std::size_t input_points{0};       ///< points considered (the indices)
  std::size_t non_finite{0};         ///< non-finite xyz, zero or non-finite normal
  std::size_t voted_out{0};          ///< removed by the votes
  std::size_t isolated_boundary{0};  ///< isolated boundary points
  std::size_t unsupported{0};        ///< no reliable fit around them (extension)
  std::size_t small_components{0};   ///< in small components far from the surface
  std::size_t removed{0};            ///< total removed (the sum of the above)
  std::size_t components_removed{0}; ///< number of components removed
  int iterations{0};                 ///< vote rounds run
  int estimations{0};                ///< curvature estimates computed
  bool converged{false};             ///< the last round removed nothing
  double spacing{0.0};               ///< h used by the length rules
};

/// \brief Options of IRLSOutlierRemoval (the class documents what each rule
/// does; the class has a setter of the same name for each field).
struct IRLSOutlierOptions
{
  /// A point is voted out when more than this fraction of its votes say
  /// "outlier" (the paper's "over half"), in [0, 1).
  double vote_fraction{0.5};
  /// Who votes.
  OutlierVoteScope vote_scope{OutlierVoteScope::Mutual};
  /// Votes weighted by the voter's weight in the suspect's fit (true), or
  /// counted, as the paper does (false).
  bool weighted_votes{false};
  /// Fits with a robust scale sigma above this do not vote (units of normal
  /// difference; <= 0 lets every estimated fit vote).
  double max_voter_scale{1.0};
  /// A weight `w_j[p_i]` below this fraction of its row's mean weight counts
  /// as zero (0 = the literal `> 0`).
  double weight_threshold{0.1};
  /// A point whose normal is within this angle (degrees, [0, 90)) of the
  /// normal a fit predicts at it passes that fit's weight test whatever its
  /// weight (0 = the weight alone).
  double normal_tolerance{10.0};
  /// When a fit accepts a point.
  OutlierAcceptance acceptance{OutlierAcceptance::WeightAndHeight};
  /// Half-width of the height test, in robust scales of the fitted surface's
  /// heights (> 0).
  double height_band{4.0};
  /// Floor of the height test's robust scale, in h_i.
  double height_floor{0.05};
  /// A boundary point whose minimum neighbourhood holds fewer points than this
  /// is isolated (0 turns the count test off).
  int isolated_minimum_neighbourhood{3};
  /// A point with no other point within this distance (in h; the estimator's
  /// default boundary radius) is isolated; 0 turns it off.
  double isolation_radius{6.0};
  /// The unsupported-point rule (extension).
  bool remove_unsupported{true};
  /// The small-component rule (extension).
  bool component_removal{true};
  /// A component is small below this many points ...
  std::size_t min_component_points{50};
  /// ... or below this fraction of the points considered ([0, 1]).
  double min_component_fraction{0.01};
  /// Small components farther than this from the surface go (in h).
  double component_distance{3.0};
  /// Edges of the component graph.
  OutlierComponentEdges component_edges{OutlierComponentEdges::Accepted};
  /// Where the cloud is complete, when it is a part of a larger scan (a tile
  /// with its halo, `locus tile`): a small component with a point within
  /// `component_distance` h of this box's faces may go on beyond it, so the
  /// component rule keeps it (the tile that owns its points sees it whole).
  /// Faces may be infinite (the scan's own ends). Empty (the default): the
  /// cloud is the whole scan.
  Eigen::AlignedBox3d complete_region{};
  /// The spacing h of the length rules, absolute (also given to the
  /// estimator, unless `curvature_options.spacing` is set); 0: the mean
  /// nearest-neighbour distance of the points that survive the votes.
  double spacing{0.0};
  /// Vote rounds (>= 1): with more, the survivors are re-estimated and vote
  /// again until a round removes nothing or the cap is reached.
  int max_iterations{1};
  /// Re-estimate the model on the survivors at the end.
  bool compute_survivor_model{true};
  /// Options of the estimates the filter computes (the estimator's defaults,
  /// two passes: estimateCurvatureModel()).
  RobustCurvatureOptions curvature_options{};

  /// \brief These options for a caller that reads no umbilic or flat flag of
  /// the filter's models: without the estimator's umbilic and flat flags
  /// (`curvature_options.umbilic_rule = UmbilicRule::None`: no covariance, no
  /// test across scales, and `umbilic_max_factor = 0`), which set only those
  /// flags and `s_cov`. The votes
  /// read none, so the outliers are the same, in less time (the pipeline and
  /// the tools use it).
  IRLSOutlierOptions votesOnly() const
  {
    IRLSOutlierOptions o = *this;
    o.curvature_options.umbilic_rule = UmbilicRule::None;
    o.curvature_options.umbilic_max_factor = 0.0;
    return o;
  }
};

namespace detail {

/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const IRLSOutlierOptions& options, OptionCheck& check);

/// What one round found besides the per-point reasons.
struct OutlierRoundResult
{
  double spacing{0.0};               ///< h used by the component rule
  std::size_t components_removed{0}; ///< small far components removed
  /// Per point: the share of its vote weight that says "outlier" (NaN: no vote).
  std::vector<float> against;
};

/// \brief One round on one model: `reason[i]` for every point of the model's
/// cloud (`positions`, same size). Points with `active[i] == 0` take no part
/// (they neither vote nor are judged) and keep their reason. Deterministic for
/// any thread count.
LOCUS_EXPORTS OutlierRoundResult
classifyOutliers(const CurvatureModel& model,
                 const std::vector<Eigen::Vector3f>& positions,
                 const std::vector<std::uint8_t>& active,
                 const IRLSOutlierOptions& rules,
                 unsigned int threads,
                 std::vector<OutlierReason>& reason);

} // namespace detail

/// \brief Outlier removal by the votes of robust curvature fits (Kalogerakis,
/// Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of curvature from
/// noisy point clouds", CAD 41(4), 2009, section 4.1).
///
/// \details The filter reads the final IRLS weights of RobustCurvatureEstimation
/// (a CurvatureModel): `w_i[p_j] = sum_k w^i_jk`, how much `p_j` counts in the
/// fit at `p_i`, each row normalised to sum 1. One vote round:
///
///  1. **Votes (the paper).** For two points `p_1, p_2` each inside the other's
///     operating region: `w_1[p_2] > 0` and `w_2[p_1] = 0` is a vote by `p_2`
///     that `p_1` is an outlier; both positive is a vote that it is an inlier;
///     `w_1[p_2] = 0` is no vote about `p_1`. So the votes about `p_i` are cast
///     by the partners its own fit uses, each saying whether its fit accepts
///     `p_i` back, and `p_i` is voted out when more than the vote fraction
///     (default 0.5, the paper's "over half") of them say "outlier"; votes are
///     counted (`setWeightedVotes(true)` weights each by `w_i[p_j]`).
///  2. **Isolated boundary points (the paper).** A boundary point (FLAG_BOUNDARY)
///     whose minimum neighbourhood holds fewer than 3 points
///     (`setIsolatedMinimumNeighbourhood`), or that no other point's reliable
///     fit accepts; a point without an estimate that no reliable fit accepts;
///     and a point with no other point within the isolation radius (6 h, the
///     estimator's default boundary radius: all six sectors empty).
///  3. **Unsupported points (extension).** A point that no other point's reliable
///     fit accepts is removed even when it is not a boundary point
///     (`setRemoveUnsupported`). An outlier a few `h` off the surface lies
///     outside every surface point's `3 h_i` ball while its own, larger ball
///     holds them: it gets no vote from the surface, only from other outliers.
///  4. **Small components (extension, on by default).** Among the points left,
///     two reliable fits that accept each other are joined; a point whose own
///     fit is unreliable joins the nearest reliable fit that accepts it (it
///     never bridges two components: the fits of a blob and of the surface
///     under it may both accept a point between them). A
///     component is small when it has fewer than 50 points or less than 1% of
///     the points considered (`setMinComponentPoints`, `setMinComponentFraction`); a
///     small component farther than 3 h (`setComponentDistance`) from every component
///     that is not small (the largest always counts) is removed. Votes need surface
///     points within reach: a dense blob off the surface only sees itself.
///
/// **Acceptance.** "The fit at `p_j` accepts `p_i`" reads the paper's
/// `w_j[p_i] > 0` with three documented refinements, each measured necessary:
///  - *Negligible weights are zero.* A Geman-McClure fit keeps every sample
///    below `2 sigma`, so a point of a far outlier with one lucky pair gets a
///    weight of 1e-4 of a row's mean; a weight below 0.1 times the row's mean
///    weight (`setWeightThreshold`) counts as zero. A point whose normal lies
///    within 10 degrees (`setNormalTolerance`) of the normal the fit predicts
///    there (`n' + S t`) passes whatever its weight: on noise-free data the
///    robust scale collapses and the fit rejects normals a fraction of a degree
///    off (noise-free cube with 5% outliers: precision 0.70 without it, 0.98
///    with it).
///  - *The height test.* The normal-variation samples see normals, not
///    positions: an outlier whose (PCA) normal agrees with the surface's, a few
///    `h` above it, fits every sample, like a point of a parallel offset
///    surface. So a fit also requires `p_i` to lie within 4 robust scales
///    (`setHeightBand`) of its surface: the fit's quadric (corrected normal,
///    shape operator) plus a robust plane through the heights of the points its
///    weights accept (Geman-McClure IRLS, scale `1.4826 median |r|` floored at
///    `0.05 h_i`). `setAcceptance` chooses the weight or height test alone.
///  - *Reliable fits.* A fit whose robust scale `sigma` (units of normal
///    difference; random unit normals give about 2) exceeds 1
///    (`setMaxVoterScale`) found no surface in its region and accepts nearly
///    anything: it casts no vote, accepts nobody, and only joins components
///    through the reliable fits that accept it.
///
/// **Estimates.** Without a model the filter runs RobustCurvatureEstimation
/// (estimateCurvatureModel()) on the valid points of the indices with
/// `curvature_options`: the estimator's defaults, **two passes** (the second on
/// the corrected normals; with one, a surface point whose PCA normal a nearby
/// outlier tilted is voted out by its neighbours: docs/algorithm.md).
/// With `setMaxIterations(n > 1)` the survivors get new minimum neighbourhoods
/// and a new estimate (as the paper prescribes after rejection) and vote again
/// until a round removes nothing or n rounds ran (measured: a few points more
/// per round, at the cost of an estimate each; default 1). Finally the model is
/// re-estimated on the survivors (`getCurvatureModel()`; skipped with
/// `setComputeSurvivorModel(false)`): it matches the filtered cloud. The votes
/// read no umbilic or flat flag: a caller that keeps no model (or reads none
/// of those flags) can use IRLSOutlierOptions::votesOnly() for the same
/// outliers in less time, which the pipeline and the tools do (up to 2.7
/// times faster on a planar scan, docs/algorithm.md).
///
/// **Lengths.** `h` is the mean nearest-neighbour distance of the points that
/// survive the votes of the round (outliers inflate a raw cloud's spacing:
/// 1.5 times at 20% uniform outliers); `setSpacing` fixes it (and the
/// estimator's).
///
/// **Invalid points.** Points with a non-finite coordinate or a zero or
/// non-finite normal are removed, listed in the removed indices like any other
/// and counted apart (IRLSOutlierReport::non_finite).
///
/// **PCL semantics** (as `pcl::StatisticalOutlierRemoval`): the result is
/// indices into the input, in the order of the indices; with
/// `setNegative(true)` the removed points instead; `getRemovedIndices()` (with
/// `extract_removed_indices`) lists the points of the indices not returned;
/// `setKeepOrganized(true)` keeps the cloud's size and sets the xyz of the points
/// not returned to `setUserFilterValue` (NaN by default). An empty input gives
/// an empty result. Indices outside the input, or given twice, are refused
/// (PCL_ERROR, `getReport().success` false, nothing returned).
///
/// **Threads.** `setNumberOfThreads` (0 = all cores) reaches the estimator and
/// the votes; the result is identical for any thread count.
///
/// The measured precision and recall of these defaults, and of the paper's
/// rule alone, are in docs/algorithm.md ("Outlier rejection as measured").
///
/// | option | default | unit |
/// |---|---|---|
/// | vote fraction | 0.5 | share of the votes |
/// | vote scope / counting | Mutual / counted | - |
/// | weight threshold | 0.1 | of the row's mean weight |
/// | normal tolerance | 10 | degrees |
/// | height band | 4 | robust scales of the heights |
/// | reliable fit: sigma at most | 1 | normal difference |
/// | isolated: minimum neighbourhood below | 3 | points |
/// | isolation radius | 6 | h |
/// | small component: below | 50 or 1% | points / of the points |
/// | small component: farther than | 3 | h |
/// | vote rounds | 1 | - |
/// | estimator passes (`curvature_options.passes`) | 2 | - |
///
/// \code
/// pcl::PointCloud<pcl::PointNormal>::Ptr cloud = ...;  // oriented normals
/// locus::IRLSOutlierRemoval<pcl::PointNormal> filter(true);
/// filter.setInputCloud(cloud);
/// pcl::PointCloud<pcl::PointNormal> clean;
/// filter.filter(clean);
/// pcl::IndicesConstPtr removed = filter.getRemovedIndices();
/// locus::CurvatureModel::ConstPtr model = filter.getCurvatureModel(); // of clean
/// std::printf("%zu voted out\n", filter.getReport().voted_out);
/// \endcode
/// \tparam PointT a point type with `x y z` and `normal_x normal_y normal_z`
/// (instantiated for pcl::PointNormal, pcl::PointXYZRGBNormal and
/// locus::PointCurvature; define PCL_NO_PRECOMPILE for others)
/// \ingroup filters
template <typename PointT>
class IRLSOutlierRemoval : public pcl::FilterIndices<PointT>
{
protected:
  using PointCloud = typename pcl::FilterIndices<PointT>::PointCloud;
  using PointCloudPtr = typename PointCloud::Ptr;
  using PointCloudConstPtr = typename PointCloud::ConstPtr;

public:
  using Ptr = std::shared_ptr<IRLSOutlierRemoval<PointT>>;
  using ConstPtr = std::shared_ptr<const IRLSOutlierRemoval<PointT>>;

  /// \param[in] extract_removed_indices keep the removed indices
  /// (getRemovedIndices), as in pcl::StatisticalOutlierRemoval
  explicit IRLSOutlierRemoval(bool extract_removed_indices = false) :
      pcl::FilterIndices<PointT>(extract_removed_indices)
  {
    filter_name_ = "IRLSOutlierRemoval";
  }

  /// \brief A curvature model of the input cloud (one record per input point).
  /// \return false (with PCL_ERROR, model not taken) when an input cloud is set
  /// and the model does not match it; checked again at filter time.
  bool setCurvatureModel(const CurvatureModel::ConstPtr& model);
  /// Forgets the model given (the next filter() estimates one).
  void resetCurvatureModel() { input_model_.reset(); }

  /// \brief The model re-estimated on the survivors: it matches the filtered
  /// cloud (`pcl::copyPointCloud(*input, getSurvivorIndices())`). Null when
  /// setComputeSurvivorModel(false) and the last round changed the cloud.
  CurvatureModel::ConstPtr getCurvatureModel() const { return survivor_model_; }
  /// Same as getCurvatureModel().
  CurvatureModel::ConstPtr getSurvivorModel() const { return survivor_model_; }
  /// The model the first vote used (the one given, or the one computed on the
  /// valid points of the indices).
  CurvatureModel::ConstPtr getInputModel() const { return first_model_; }
  /// Input indices of the survivors, in input order (the records of the
  /// survivor model), whatever setNegative says.
  const pcl::Indices& getSurvivorIndices() const { return survivors_; }
  /// Per input point: why it was removed (Kept for survivors and for points
  /// outside the indices).
  const std::vector<OutlierReason>& getRemovalReasons() const { return reasons_; }
  /// Counts of the last filter().
  const IRLSOutlierReport& getReport() const { return report_; }

  /// Threads of the estimator and the votes (0 = all cores; default 0). Not an
  /// option: results do not depend on it.
  void setNumberOfThreads(unsigned int nr_threads) { threads_ = nr_threads; }
  unsigned int getNumberOfThreads() const { return threads_; }

  /// \brief All options at once (IRLSOutlierOptions documents each field and
  /// its default); checked by validate() in filter().
  void setOptions(const IRLSOutlierOptions& options) { options_ = options; }
  const IRLSOutlierOptions& getOptions() const { return options_; }
  void setVoteFraction(double fraction) { options_.vote_fraction = fraction; }
  void setVoteScope(OutlierVoteScope scope) { options_.vote_scope = scope; }
  void setWeightedVotes(bool weighted) { options_.weighted_votes = weighted; }
  void setMaxVoterScale(double sigma) { options_.max_voter_scale = sigma; }
  void setWeightThreshold(double fraction) { options_.weight_threshold = fraction; }
  void setNormalTolerance(double degrees) { options_.normal_tolerance = degrees; }
  void setAcceptance(OutlierAcceptance acceptance) { options_.acceptance = acceptance; }
  void setHeightBand(double band) { options_.height_band = band; }
  void setHeightFloor(double floor) { options_.height_floor = floor; }
  void setIsolatedMinimumNeighbourhood(int points)
  {
    options_.isolated_minimum_neighbourhood = points;
  }
  void setIsolationRadius(double h_multiple) { options_.isolation_radius = h_multiple; }
  void setRemoveUnsupported(bool on) { options_.remove_unsupported = on; }
  void setComponentRemoval(bool on) { options_.component_removal = on; }
  void setMinComponentPoints(std::size_t points)
  {
    options_.min_component_points = points;
  }
  void setMinComponentFraction(double fraction)
  {
    options_.min_component_fraction = fraction;
  }
  void setComponentDistance(double h_multiple)
  {
    options_.component_distance = h_multiple;
  }
  void setComponentEdges(OutlierComponentEdges edges)
  {
    options_.component_edges = edges;
  }
  void setSpacing(double h) { options_.spacing = h; }
  void setMaxIterations(int iterations) { options_.max_iterations = iterations; }
  void setComputeSurvivorModel(bool on) { options_.compute_survivor_model = on; }
  void setCurvatureOptions(const RobustCurvatureOptions& options)
  {
    options_.curvature_options = options;
  }
  /// Progress over the whole filter() in [0, 1]; return false to cancel (the
  /// result is then empty and getReport().success false).
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// \brief Checks every option and the input (a cloud, a model that matches
  /// it); PCL_ERROR names the bad option; the reason goes to `message` when
  /// given. filter() calls it (from applyFilter).
  bool validate(std::string* message = nullptr) const;

protected:
  using pcl::PCLBase<PointT>::input_;
  using pcl::PCLBase<PointT>::indices_;
  using pcl::Filter<PointT>::filter_name_;
  using pcl::Filter<PointT>::getClassName;
  using pcl::FilterIndices<PointT>::negative_;
  using pcl::FilterIndices<PointT>::extract_removed_indices_;
  using pcl::FilterIndices<PointT>::removed_indices_;
  using pcl::FilterIndices<PointT>::applyFilter;

  /// \brief Fills `indices` (input order) with the survivors, or with the
  /// removed points when negative; fills removed_indices_ with the rest.
  void applyFilter(pcl::Indices& indices) override;

private:
  /// Estimates a model on the xyz and normals of `points` (input indices);
  /// null on failure or cancellation (report_.message says why).
  CurvatureModel::ConstPtr estimate(const pcl::Indices& points, int stage, int stages);
  /// \brief The vote rounds on the valid points `current` (shrunk to the
  /// survivors); `model` returns the model of the survivors when a round
  /// ended with one, else null. False when an estimate failed.
  bool voteRounds(pcl::Indices& current, CurvatureModel::ConstPtr& model, int stages);
  /// Counts a removal in report_.
  void countRemoval(OutlierReason reason);

  IRLSOutlierOptions options_;
  unsigned int threads_{0};
  ProgressCallback progress_;
  bool cancelled_{false};

  CurvatureModel::ConstPtr input_model_;
  CurvatureModel::ConstPtr first_model_;
  CurvatureModel::ConstPtr survivor_model_;
  pcl::Indices survivors_;
  std::vector<OutlierReason> reasons_;
  IRLSOutlierReport report_;
};

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/filters/impl/irls_outlier_removal.hpp>
#endif
