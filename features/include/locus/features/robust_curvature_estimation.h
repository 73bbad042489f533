/// \file robust_curvature_estimation.h
/// \brief RobustCurvatureEstimation: the paper's IRLS M-estimation of the
/// curvature tensor with Geman-McClure weights.
/// \ingroup features
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/point_types.h>
#include <locus/common/stage.h>
#include <locus/features/robust_curvature_core.h>
#include <locus/features/robust_curvature_options.h>

#include <pcl/features/feature.h>

#include <functional>
#include <string>

namespace locus {

template <typename PointT>
class FastKdTree;

/// \brief What the last RobustCurvatureEstimation::compute() did.
struct CurvatureReport : StageStatus
{
  std::size_t points{0};        ///< output records (the indices)
  std::size_t estimated{0};     ///< records with an estimate
  std::size_t not_estimated{0}; ///< NaN records (flag 8)
  std::size_t boundary{0};      ///< boundary points (flag 1)
  std::size_t umbilic{0};       ///< umbilic points, flat ones included (flag 2)
  std::size_t flat{0};          ///< flat points (flag 16)
  /// Points whose umbilic flag the region step changed (significance rule).
  std::size_t umbilic_settled{0};
  int passes{0};       ///< passes run
  int candidates{0};   ///< k-NN candidates (0 with a radius search)
  double spacing{0.0}; ///< the spacing h used
  /// Fraction of the sampled neighbour pairs whose input normals are opposed
  /// (see RobustCurvatureOptions::max_opposed_normals).
  double opposed_normals{0.0};
};

/// \brief Robust statistical estimation of curvature on point clouds
/// (Kalogerakis, Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of
/// curvature from noisy point clouds", CAD 2009, section 3; Kalogerakis et al.,
/// SGP 2007).
/// \details Per point `p_i` with normal `n_i` (frame `u, v, w = n_i`):
///  1. **Minimum neighbourhood**: the k-NN candidates projected on the tangent
///     plane, six 60-degree sectors, the closest point of each sector; two or
///     more contiguous sectors empty within the boundary radius (6 h) make
///     `p_i` a boundary point (flag 1; it is still estimated from the sectors
///     it has). `h_i` = mean distance to the chosen points.
///  2. **Sample equation**: every pair `(p_j, p_k)` gives `dp`, `dn`; the paper's
///     three rows `G [dp.u, dp.v]^T = [dn.u, dn.v, dn.w]^T` in the six unknowns of
///     the 3x2 normal-derivative matrix `G` (S = its symmetrised top block), or,
///     as an option, the symmetric two-row reduction in `(e, f, g)`.
///  3. **Initial guess**: least squares over every pair of the minimum
///     neighbourhood (the centre included).
///  4. **Operating region**: the ball of radius `3 h_i` (factor settable; or
///     data-driven, see below); its pairs (at most `max_pairs`, default 300,
///     evenly strided), geometric weight `1 / (dbar^2 + h_i^2)` with `dbar^2`
///     the pair's mean squared distance to `p_i` (the paper's quadratic
///     variance model, floored by `h_i^2`).
///  5. **IRLS** with Geman-McClure weights `w(x) = 2 / (1 + x^2)^2`, `x = r /
///     sigma`, `sigma = 1.4826 median(r)` (selection) floored at `1e-3 mean
///     |dn|`; samples with `r > 2 sigma` dropped; stop when S changes by less
///     than the tolerance (relative Frobenius, default 1e-2) or at the cap.
///  6. **Corrected normal** `n_i' = unit(sum_j W_j (n_j + G (p_i - p_j)))` with
///     the final weights `W_j = w_i[p_j]`.
///  7. `k1 >= k2`, `d1`, `d2 = n x d1` from S; confidence = the mean
///     Geman-McClure weight of the samples over its maximum.
///  8. **Umbilic and flat by significance** (default; an extension of the
///     paper, whose ratio rule stays as `UmbilicRule::Ratio`): the covariance
///     `Sigma_S` of `s = (s_uu, s_uv, s_vv)` by a delete-one-point jackknife of
///     the final fit, calibrated (`covariance_inflation`); umbilic (flag 2)
///     when the anisotropy `T = ((s_uu - s_vv) / 2, s_uv)` has `T' Sigma_T^-1
///     T` below the chi-square(2) quantile of `umbilic_confidence`, or `k1 - k2
///     <= umbilic_floor max |k|`; flat (flags 16 and 2) when `s' Sigma_S^-1 s`
///     is below the chi-square(3) quantile of `flat_confidence`. Then by
///     region: connected specks smaller than `umbilic_min_component` take the
///     label around them. The test does not depend on the sampling density.
///
/// **Passes (default 2).** The second pass re-runs everything on the
/// corrected normals of the first (ALGORITHM.md's measured table: it halves
/// the error under noise); it reuses the first pass's neighbourhoods and starts
/// the IRLS from the first pass's tensor (`warm_start`). `setPasses(1)` is the
/// paper's single estimate. With a separate search surface one pass runs.
///
/// **Per-point scale (option `select_scale`, off by default; an extension
/// beyond the paper, whose operating region is the fixed `3 h_i` ball).**
/// Each point fits over nested regions from `scale_min_factor` (1.5) to
/// `scale_max_factor` (6) h_i, `scale_count` (5) radii sharing one
/// neighbourhood, each with a hashed subset of at most `max_pairs` pairs
/// nested across radii, and keeps the largest whose shape operator stays within the
/// confidence sets of every smaller one (Lepski's rule): small regions where
/// the curvature changes within a few spacings, large ones where noise
/// dominates. The chosen radius is CurvatureRecord::scale (the `scale` field
/// of locus::PointCurvature). Off, the paper's fixed `region_factor h_i`
/// region runs. The measurements are in docs/algorithm.md.
///
/// **Speed.** Neighbourhood searches once per point (kept across passes),
/// per-thread buffers (no allocation per point after the first few),
/// structure-of-arrays samples with one fused weight-and-accumulate sweep per
/// IRLS iteration, closed-form 2x2 solves, the median by selection, early exit
/// at the tolerance, points processed in Morton order.
///
/// **Neighbourhoods.** The paper's neighbourhood is not PCL's k/radius:
/// `setKSearch(k)` sets the number of k-NN *candidates* of the minimum
/// neighbourhood (default 24, used when neither is set); `setRadiusSearch(r)`
/// instead takes every point within `r` as a candidate. The operating region is
/// always the paper's `3 h_i` ball.
///
/// **Output.** `pcl::PrincipalCurvatures`: `principal_curvature_x/y/z` = `d1`,
/// `pc1 = k1`, `pc2 = k2`, signed curvatures in 1/length (dN = S dp; a sphere
/// with outward normals has `+1/r`). This is a drop-in for
/// `pcl::PrincipalCurvaturesEstimation`, whose pc1/pc2 are eigenvalues of the
/// normal-variation covariance (unsigned, not curvatures). With
/// `locus::PointCurvature` every field is written (xyz copied from the input,
/// the input normal or, with `setOutputCorrectedNormals(true)`, the corrected
/// one). Points that cannot be estimated (non-finite input, zero normal, too
/// few neighbours, degenerate geometry) get NaN and flag 8, and
/// `output.is_dense` is false. The centre normal is `normals[index]` (the
/// normals are those of the search surface, as in PCL; with a separate
/// search surface the centre takes the normal of its nearest surface point).
///
/// **Refusals** (`getReport().success` false, a one-line message, PCL_ERROR;
/// every record NaN with flag 8): bad options (validate()), no or an empty
/// input, normals not one per search-surface point, an index of setIndices()
/// outside the input (repeated indices give one record each), fewer than two
/// distinct finite points, inconsistently oriented normals (more than
/// `max_opposed_normals` of sampled neighbour pairs opposed), cancellation.
/// The search is a k-d tree (locus::FastKdTree: pcl::search::KdTree's
/// neighbours, queried without PCL's per-query overhead) unless
/// setSearchMethod() gave one, whatever the cloud's layout (PCL's default for
/// organized clouds needs a projective camera).
///
/// **Threads.** OpenMP over points; results are bit-identical for any count.
///
/// \code
/// locus::RobustCurvatureEstimation<pcl::PointXYZ, pcl::Normal,
///                                  pcl::PrincipalCurvatures> est;
/// est.setInputCloud(cloud);
/// est.setInputNormals(normals);
/// pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
/// est.compute(curvatures);                  // k1 = pc1, k2 = pc2, d1
/// locus::CurvatureModel::ConstPtr model = est.getModel();  // for later stages
/// \endcode
template <typename PointInT, typename PointNT, typename PointOutT>
class RobustCurvatureEstimation
    : public pcl::FeatureFromNormals<PointInT, PointNT, PointOutT>
{
public:
  using Ptr = std::shared_ptr<RobustCurvatureEstimation<PointInT, PointNT, PointOutT>>;
  using ConstPtr =
      std::shared_ptr<const RobustCurvatureEstimation<PointInT, PointNT, PointOutT>>;
  using PointCloudOut = typename pcl::Feature<PointInT, PointOutT>::PointCloudOut;

  using pcl::Feature<PointInT, PointOutT>::feature_name_;
  using pcl::Feature<PointInT, PointOutT>::input_;
  using pcl::Feature<PointInT, PointOutT>::indices_;
  using pcl::Feature<PointInT, PointOutT>::surface_;
  using pcl::Feature<PointInT, PointOutT>::tree_;
  using pcl::Feature<PointInT, PointOutT>::k_;
  using pcl::Feature<PointInT, PointOutT>::search_radius_;
  using pcl::FeatureFromNormals<PointInT, PointNT, PointOutT>::normals_;

  explicit RobustCurvatureEstimation(unsigned int nr_threads = 0)
  {
    feature_name_ = "RobustCurvatureEstimation";
    setNumberOfThreads(nr_threads);
  }

  /// Threads (0 = all cores). Not an option: results do not depend on it.
  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }

  /// \brief All options at once (RobustCurvatureOptions documents each field
  /// and its default); checked by validate() at compute time.
  void setOptions(const RobustCurvatureOptions& options) { options_ = options; }
  const RobustCurvatureOptions& getOptions() const { return options_; }
  /// \brief k-NN candidates of the minimum neighbourhood (field `candidates`;
  /// PCL's `setKSearch` or `setRadiusSearch`, when set, take precedence).
  void setCandidates(int k) { options_.candidates = k; }
  void setBoundaryRadius(double h_multiple) { options_.boundary_radius = h_multiple; }
  void setRegionFactor(double factor) { options_.region_factor = factor; }
  void setSampleEquation(SampleEquation equation)
  {
    options_.sample_equation = equation;
  }
  void setMaxIterations(int n) { options_.max_iterations = n; }
  void setTolerance(double tol) { options_.tolerance = tol; }
  void setTrim(double sigmas) { options_.trim = sigmas; }
  void setSigmaFloor(double floor) { options_.sigma_floor = floor; }
  void setGeometricFloor(double floor) { options_.geometric_floor = floor; }
  void setUmbilicRule(UmbilicRule rule) { options_.umbilic_rule = rule; }
  void setUmbilicConfidence(double p) { options_.umbilic_confidence = p; }
  void setUmbilicFloor(double floor) { options_.umbilic_floor = floor; }
  void setFlatConfidence(double p) { options_.flat_confidence = p; }
  void setCovarianceInflation(double factor) { options_.covariance_inflation = factor; }
  void setUmbilicMaxFactor(double factor) { options_.umbilic_max_factor = factor; }
  void setUmbilicGrowth(double growth) { options_.umbilic_growth = growth; }
  void setUmbilicMinComponent(std::size_t points)
  {
    options_.umbilic_min_component = points;
  }
  void setUmbilicRatio(double ratio) { options_.umbilic_ratio = ratio; }
  void setFlatCurvature(double c) { options_.flat_curvature = c; }
  void setMaxPairs(std::size_t pairs) { options_.max_pairs = pairs; }
  void setSelectScale(bool on) { options_.select_scale = on; }
  void setWarmStart(bool on) { options_.warm_start = on; }
  void setFirstOrder(bool on) { options_.first_order = on; }
  void setScaleRange(double min_factor, double max_factor)
  {
    options_.scale_min_factor = min_factor;
    options_.scale_max_factor = max_factor;
  }
  void setScaleCount(int count) { options_.scale_count = count; }
  void setScaleThreshold(double threshold) { options_.scale_threshold = threshold; }
  void setPasses(int passes) { options_.passes = passes; }
  void setSpacing(double h) { options_.spacing = h; }
  void setOutputCorrectedNormals(bool on) { options_.output_corrected_normals = on; }
  /// Progress in [0, 1]; return false to cancel (the output is then all NaN).
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// \brief Checks every option and the input (cloud, normals, sizes); on
  /// failure prints PCL_ERROR naming the option and its value, writes the
  /// reason to `message` (when given) and returns false. compute() calls it.
  bool validate(std::string* message = nullptr) const;
  /// What the last compute() did (success, counts, spacing, seconds).
  const CurvatureReport& getReport() const { return report_; }

  /// The model of the last compute(): one record per output point (per input
  /// point when no indices are set), neighbour indices into the search surface.
  CurvatureModel::ConstPtr getModel() const { return model_; }

  /// Per-thread buffers of the per-point kernel (no allocation per point).
  using SortKey = detail::DistanceKey;
  struct Scratch
  {
    detail::CurvatureWorkspace ws;
    std::vector<detail::Neighbour> candidates, region;
    std::vector<SortKey> keys, spare_keys;
    std::vector<std::uint32_t> key_counts;
    pcl::Indices nn, ri;
    std::vector<float> d2, rd2;
  };
  /// The neighbourhoods of one point kept from the first pass for the next
  /// ones (positions do not change between passes, only normals): the sorted
  /// candidate indices and the indices within `radius`, sorted by distance.
  struct NeighbourCache
  {
    std::vector<std::uint32_t> candidates, region;
    double radius{0.0};
    /// How many leading `region` entries are exactly the nearest (all of
    /// them when the search returned every point within `radius`).
    std::size_t exact{0};
    bool valid{false};
  };

protected:
  bool initCompute() override;
  void computeFeature(PointCloudOut& output) override;

  /// \brief The per-point kernel: estimates the surface point `index` with the
  /// given normal field (one normal per surface point); `cache` (optional)
  /// is read when valid and filled otherwise; `prior` (optional) starts the
  /// IRLS from a previous pass's tensor.
  /// \brief The valid neighbours among `ids` (finite position and normal,
  /// not `self`), relative to `centre`, sorted by distance with ties broken
  /// by index, whatever order the search returned them in.
  void gatherNeighbours(const pcl::Indices& ids,
                        std::size_t self,
                        const Eigen::Vector3d& centre,
                        const std::vector<Eigen::Vector3d>& normals,
                        Scratch& scratch,
                        std::vector<detail::Neighbour>& out) const;
  /// \brief The neighbours of `q` within `radius` into `out` (gathered), of
  /// which a region of at most `max_points` reads the leading ones; returns
  /// how many leading entries are exactly the nearest (SIZE_MAX: all).
  std::size_t searchRegion(const PointInT& q,
                           double radius,
                           std::size_t max_points,
                           std::size_t self,
                           const Eigen::Vector3d& centre,
                           const std::vector<Eigen::Vector3d>& normals,
                           Scratch& scratch,
                           std::vector<detail::Neighbour>& out) const;
  bool computePointCurvature(std::size_t index,
                             const std::vector<Eigen::Vector3d>& normals,
                             CurvatureRecord& record,
                             std::vector<std::uint32_t>& minimum,
                             std::vector<std::uint32_t>& region,
                             std::vector<float>& weights,
                             Scratch& scratch,
                             NeighbourCache* cache,
                             const Eigen::Matrix3d* prior = nullptr,
                             bool final_pass = true) const;

private:
  /// Each point's chosen scale (CurvatureRecord::scale / h) after a pass, as
  /// the median over the point and its minimum neighbourhood (0 where none).
  std::vector<double>
  smoothedScaleFactors(const std::vector<std::vector<std::uint32_t>>& minimum) const;
  /// The normal field of the search surface: unit, or NaN where unusable.
  std::vector<Eigen::Vector3d> unitNormals() const;
  /// Why the input cannot be estimated at all (empty when it can): fewer than
  /// two distinct points, or inconsistently oriented normals (sets
  /// report_.opposed_normals).
  std::string inputRefusal(const std::vector<Eigen::Vector3d>& normals);
  /// The fraction of opposed normals among sampled neighbour pairs.
  double opposedNormalFraction(const std::vector<Eigen::Vector3d>& normals) const;
  /// The significance rule's region step over the model (same surface only:
  /// the minimum neighbourhoods are then records of this cloud).
  void settleUmbilicFlags();
  /// Fills report_ from the model after a successful run.
  void countRecords(std::size_t n_out);
  /// The output points from the model's records, the input's positions and
  /// normals (is_dense false if any record is not estimated).
  void writeOutput(PointCloudOut& output) const;

  RobustCurvatureOptions options_;
  unsigned int threads_{1};
  double used_spacing_{0.0};
  /// The k-NN candidates of the run (options_.candidates unless PCL's k_ was
  /// set; 0 with a radius search): PCL's k_ itself is left as the user set it.
  int used_k_{0};
  /// tree_ when it is a FastKdTree (its bounded search), else null; set with
  /// the tree in initCompute().
  const FastKdTree<PointInT>* fast_tree_{nullptr};
  ProgressCallback progress_;
  CurvatureReport report_;
  CurvatureModel::Ptr model_;
};

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/features/impl/robust_curvature_estimation.hpp>
#endif
