/// \file irls_outlier_removal.h
/// \brief IRLSOutlierRemoval: surface outliers rejected by the votes of the
/// robust curvature fits' final IRLS weights (paper section 4.1).
/// \ingroup filters
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/features/robust_curvature_core.h>

#include <pcl/filters/filter_indices.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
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

/// Which partners vote about a point (see IRLSOutlierRemoval).
enum class OutlierVoteScope
{
  /// Every point `p_j` the fit at `p_i` uses (`w_i[p_j] > 0`); `p_j` votes
  /// "outlier" when `w_j[p_i] = 0`, whether `p_j`'s fit rejected `p_i` or `p_i`
  /// lies outside `p_j`'s operating region (the paper's sparse weight vectors
  /// are zero there). The default.
  Used,
  /// Only partners each inside the other's operating region
  /// (ALGORITHM.md's literal restriction).
  Mutual
};

/// When the fit at `p_j` accepts `p_i` (see IRLSOutlierRemoval).
enum class OutlierAcceptance
{
  /// The paper's: `w_j[p_i]` is not negligible.
  Weight,
  /// The weight, and `p_i` lies on the surface fitted at `p_j` (height test).
  WeightAndHeight,
  /// The height test alone.
  Height
};

/// \brief What the last filter() did. Counts are of points of the input's
/// indices; each removed point is counted once, under the first rule that
/// claimed it (rules run in the order of the fields).
struct IRLSOutlierReport
{
  std::size_t input_points{0};      ///< points considered (the indices)
  std::size_t non_finite{0};        ///< non-finite xyz, zero or non-finite normal
  std::size_t voted_out{0};         ///< removed by the votes
  std::size_t isolated_boundary{0}; ///< isolated boundary points
  std::size_t unsupported{0};       ///< no reliable fit around them (extension)
  std::size_t small_components{0};  ///< in small components far from the surface
  std::size_t removed{0};           ///< total removed (the sum of the above)
  std::size_t components_removed{0}; ///< number of components removed
  int iterations{0};                 ///< vote rounds run
  int estimations{0};                ///< curvature estimates computed
  bool converged{false};             ///< the last round removed nothing
  double spacing{0.0};               ///< h used by the length rules
  bool ok{false};                    ///< false after an error or cancellation
};

namespace detail {

/// Rules of one vote round (see IRLSOutlierRemoval for their meaning).
struct OutlierRules
{
  double vote_fraction{0.5};
  OutlierVoteScope scope{OutlierVoteScope::Mutual};
  bool weighted_votes{true};
  double max_voter_sigma{1.0};
  double weight_threshold{0.1};
  OutlierAcceptance acceptance{OutlierAcceptance::WeightAndHeight};
  double position_band{4.0};
  double position_floor{0.05};
  int isolated_minimum{3};
  bool remove_unsupported{true};
  bool components{true};
  std::size_t component_points{50};
  double component_fraction{0.01};
  double component_distance{3.0};
  double spacing{0.0}; ///< 0: mean NN distance of the points surviving the votes
};

/// What one round found besides the per-point reasons.
struct OutlierRoundResult
{
  double spacing{0.0};            ///< h used by the component rule
  std::size_t components_removed{0}; ///< small far components removed
  /// Per point: the share of its vote weight that says "outlier" (NaN: no vote).
  std::vector<float> against;
};

/// \brief One round on one model: `reason[i]` for every point of the model's
/// cloud (`positions`, same size). Points with `active[i] == 0` take no part
/// (they neither vote nor are judged) and keep their reason. Deterministic for
/// any thread count.
LOCUS_EXPORTS OutlierRoundResult classifyOutliers(const CurvatureModel& model,
                                      const std::vector<Eigen::Vector3f>& positions,
                                      const std::vector<std::uint8_t>& active,
                                      const OutlierRules& rules,
                                      unsigned int threads,
                                      std::vector<OutlierReason>& reason);

} // namespace detail

/// \brief Outlier removal by the votes of robust curvature fits (Kalogerakis,
/// Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of curvature from
/// noisy point clouds", CAD 41(4), 2009, section 4.1).
///
/// \details The filter reads the final IRLS weights of RobustCurvatureEstimation
/// (the CurvatureModel): `w_i[p_j] = sum_k w^i_jk`, how much `p_j` counts in the
/// fit at `p_i` (normalised per row; a point inside the operating region but
/// rejected by the robust fit has weight 0). Per vote round:
///
///  1. **Votes (the paper).** For a pair `p_1, p_2`: `w_1[p_2] > 0` and
///     `w_2[p_1] = 0` is a vote by `p_2` that `p_1` is an outlier; `w_1[p_2] > 0`
///     and `w_2[p_1] > 0` a vote that it is an inlier; `w_1[p_2] = 0` is no vote
///     about `p_1`. So **the votes about `p_i` are cast by the points its own fit
///     uses** (`w_i[p_j] > 0`), each saying whether it uses `p_i` back. `p_i` is
///     voted out when more than the vote fraction (default 0.5, the paper's
///     "over half") of its votes say "outlier". Choices beyond the paper's
///     text, each settable:
///     - *Scope* (OutlierVoteScope): by default every point the fit uses votes,
///       and `w_j[p_i] = 0` also when `p_i` lies outside `p_j`'s operating region
///       (the paper's sparse vectors are zero there). ALGORITHM.md restricts
///       votes to pairs each inside the other's region (`Mutual`); measured on
///       uniform bounding-box outliers this finds only the outliers within reach
///       of the surface's regions (recall 0.17 at 20% on a torus): an outlier a
///       few `h` off the surface lies outside the surface points' `3 h_i` balls
///       while its own, larger ball uses them.
///     - *Weights*: each vote counts with the voter's weight `w_i[p_j]` in the
///       fit at `p_i` (default; `setWeightedVotes(false)` counts votes), so the
///       points that decide `p_i`'s curvature decide its fate, and the rim of a
///       larger region, where `3 h_j < |p_i - p_j| < 3 h_i`, counts little.
///     - *Reliable voters*: a fit whose robust scale `sigma` (in units of
///       normal difference: random unit normals give about 2) exceeds the
///       maximum voter scale (default 1) has found no surface in its region; it
///       accepts nearly everything, so it casts no vote. Points whose fit failed
///       (FLAG_NOT_ESTIMATED) cast none either.
///  2. **Isolated boundary points (the paper).** A boundary point (FLAG_BOUNDARY)
///     whose minimum neighbourhood holds fewer than `isolated_minimum` points
///     (default 3), or that no other point's reliable fit uses, is removed; so
///     is a point without an estimate that no other reliable fit uses.
///  3. **Unsupported points (extension beyond the paper).** A point that casts
///     no reliable vote itself (its own fit is unreliable) and receives none
///     (no reliable fit uses it) lies where no coherent surface is: removed
///     (`setRemoveUnsupported`, default on). This catches the far outliers of a
///     cloud with many outliers, which only see each other.
///  4. **Small components (extension beyond the paper, on by default).** The
///     support graph joins `p_i` and `p_j` when each fit uses the other
///     (`w_i[p_j] > 0` and `w_j[p_i] > 0`, the inlier votes) among the points
///     left by steps 1-3. A component is small when it has fewer than
///     `component_points` (50) points or fewer than `component_fraction` (1%) of
///     the points considered; a small component farther than `component_distance`
///     (3 h) from every component that is not small (the largest always counts)
///     is removed. Votes need surface points within reach of a suspect; a dense
///     blob off the surface only sees itself, and this rule removes it.
///
/// With more than one iteration (`setMaxIterations`, default 1) the survivors
/// get new minimum neighbourhoods and a new estimate (as the paper prescribes
/// after rejection) and vote again, until a round removes nothing or the cap.
/// Finally the model is re-estimated on the survivors (`getCurvatureModel()`,
/// unless `setComputeSurvivorModel(false)`): it matches the filtered cloud.
///
/// Lengths: `h` is the mean nearest-neighbour distance of the points that
/// survive the votes of the round (outliers would inflate a raw cloud's
/// spacing; `setSpacing` overrides it).
///
/// Points with a non-finite coordinate or a zero or non-finite normal are
/// removed and counted apart (IRLSOutlierReport::non_finite).
///
/// **PCL semantics** (as `pcl::StatisticalOutlierRemoval`): the result are
/// indices into the input in input order; with `setNegative(true)` the removed
/// points instead; `getRemovedIndices()` (with `extract_removed_indices`) lists
/// the points of the indices not returned; `setKeepOrganized(true)` keeps the
/// cloud's size and sets the xyz of the points not returned to
/// `setUserFilterValue` (NaN by default).
///
/// **Model.** `setCurvatureModel()` takes a model of the input cloud (stage 1's
/// `getModel()`); a model of another cloud is rejected. Without one, the filter
/// runs RobustCurvatureEstimation at its defaults (`setCurvatureOptions`) on the
/// valid points of the indices.
///
/// **Threads.** `setNumberOfThreads` (0 = all cores) reaches the estimator and
/// the votes; the result is identical for any thread count.
///
/// \code
/// pcl::PointCloud<pcl::PointNormal>::Ptr cloud = ...;  // oriented normals
/// locus::IRLSOutlierRemoval<pcl::PointNormal> filter(true);
/// filter.setInputCloud(cloud);
/// pcl::PointCloud<pcl::PointNormal> clean;
/// filter.filter(clean);
/// pcl::IndicesConstPtr removed = filter.getRemovedIndices();
/// locus::CurvatureModel::ConstPtr model = filter.getCurvatureModel(); // of clean
/// const locus::IRLSOutlierReport& report = filter.getReport();
/// \endcode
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
  /// Progress in [0, 1]; return false to cancel.
  using ProgressCallback = std::function<bool(double)>;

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

  /// Threads of the estimator and the votes (0 = all cores; default 0).
  void setNumberOfThreads(unsigned int nr_threads) { threads_ = nr_threads; }
  unsigned int getNumberOfThreads() const { return threads_; }

  /// \brief A point is voted out when more than this fraction of its votes say
  /// "outlier" (default 0.5, the paper's "over half"), in [0, 1).
  void setVoteFraction(double fraction) { rules_.vote_fraction = fraction; }
  double getVoteFraction() const { return rules_.vote_fraction; }
  /// Who votes (default OutlierVoteScope::Used).
  void setVoteScope(OutlierVoteScope scope) { rules_.scope = scope; }
  OutlierVoteScope getVoteScope() const { return rules_.scope; }
  /// Votes weighted by the voter's weight in the suspect's fit (default true)
  /// or counted.
  void setWeightedVotes(bool weighted) { rules_.weighted_votes = weighted; }
  bool getWeightedVotes() const { return rules_.weighted_votes; }
  /// \brief Fits with a robust scale sigma above this do not vote (units of
  /// normal difference; default 1; <= 0 lets every estimated fit vote).
  void setMaxVoterScale(double sigma) { rules_.max_voter_sigma = sigma; }
  double getMaxVoterScale() const { return rules_.max_voter_sigma; }
  /// \brief A weight `w_j[p_i]` below this fraction of its row's mean weight
  /// counts as zero (default 0.1; 0 = the literal `> 0`).
  void setWeightThreshold(double fraction) { rules_.weight_threshold = fraction; }
  double getWeightThreshold() const { return rules_.weight_threshold; }
  /// When a fit accepts a point (default OutlierAcceptance::WeightAndHeight).
  void setAcceptance(OutlierAcceptance acceptance) { rules_.acceptance = acceptance; }
  OutlierAcceptance getAcceptance() const { return rules_.acceptance; }
  /// \brief Half-width of the height test, in robust scales of the fitted
  /// surface's heights (default 4).
  void setHeightBand(double band) { rules_.position_band = band; }
  double getHeightBand() const { return rules_.position_band; }
  /// \brief A boundary point whose minimum neighbourhood holds fewer points than
  /// this is isolated (default 3; 0 turns the count test off).
  void setIsolatedMinimumNeighbourhood(int points) { rules_.isolated_minimum = points; }
  int getIsolatedMinimumNeighbourhood() const { return rules_.isolated_minimum; }
  /// The unsupported-point rule (extension; default on).
  void setRemoveUnsupported(bool on) { rules_.remove_unsupported = on; }
  bool getRemoveUnsupported() const { return rules_.remove_unsupported; }

  /// The small-component rule (extension; default on).
  void setComponentRemoval(bool on) { rules_.components = on; }
  bool getComponentRemoval() const { return rules_.components; }
  /// \brief A component is small below `points` points (default 50) or below
  /// `fraction` of the points considered (default 0.01).
  void setMinComponentSize(std::size_t points, double fraction)
  {
    rules_.component_points = points;
    rules_.component_fraction = fraction;
  }
  std::size_t getMinComponentPoints() const { return rules_.component_points; }
  double getMinComponentFraction() const { return rules_.component_fraction; }
  /// Small components farther than this from the surface go (in h; default 3).
  void setComponentDistance(double h_multiple)
  {
    rules_.component_distance = h_multiple;
  }
  double getComponentDistance() const { return rules_.component_distance; }
  /// \brief The spacing h of the length rules, absolute; 0 (default): the mean
  /// nearest-neighbour distance of the points that survive the votes.
  void setSpacing(double h) { rules_.spacing = h; }
  double getSpacing() const { return rules_.spacing; }

  /// \brief Vote rounds (default 1): with more, the survivors are re-estimated
  /// and vote again until a round removes nothing or the cap is reached.
  void setMaxIterations(int iterations) { max_iterations_ = iterations; }
  int getMaxIterations() const { return max_iterations_; }
  /// Re-estimate the model on the survivors at the end (default true).
  void setComputeSurvivorModel(bool on) { survivor_model_wanted_ = on; }
  bool getComputeSurvivorModel() const { return survivor_model_wanted_; }
  /// Options of the estimates the filter computes (default: the estimator's).
  void setCurvatureOptions(const RobustCurvatureOptions& options)
  {
    curvature_options_ = options;
  }
  const RobustCurvatureOptions& getCurvatureOptions() const
  {
    return curvature_options_;
  }
  /// Progress over the whole filter() in [0, 1]; return false to cancel (the
  /// result is then empty and getReport().ok false).
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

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
  /// Estimates a model on `cloud`; null on failure or cancellation.
  CurvatureModel::Ptr estimate(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
                               int stage,
                               int stages);

  detail::OutlierRules rules_;
  RobustCurvatureOptions curvature_options_;
  unsigned int threads_{0};
  int max_iterations_{1};
  bool survivor_model_wanted_{true};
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
