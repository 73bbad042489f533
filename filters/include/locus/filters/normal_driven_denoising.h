/// \file normal_driven_denoising.h
/// \brief NormalDrivenDenoising: points moved so that the triangles of their
/// neighbourhood fans agree with the robustly corrected normals (paper section
/// 4.2), the global energy minimised with Ceres' L-BFGS.
/// \ingroup filters
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/filters/normal_driven_denoising_options.h>

#include <pcl/filters/filter.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace locus {

namespace detail {
class NormalDenoisingEnergy; // normal_denoising_energy.h
struct LbfgsResult;          // lbfgs.h
} // namespace detail

/// \brief What the last NormalDrivenDenoising::filter() did.
struct DenoisingReport : StageStatus
{
  std::size_t points{0};       ///< points of the input (and of the output)
  std::size_t fixed_points{0}; ///< points held fixed
  std::size_t triangles{0};    ///< fan triangles of the last outer iteration
  /// Centres of the last outer iteration whose crease-aware target is not
  /// their corrected normal.
  std::size_t retargeted{0};
  std::size_t edge_points{0}; ///< edge points (two faces), last outer iteration
  std::size_t zone_points{0}; ///< points in its crease zone
  /// The noise scale `s` used (absolute; estimated on the input unless
  /// `noise_scale` gave one).
  double noise_scale{0.0};
  double spacing{0.0};        ///< the spacing h used
  double initial_energy{0.0}; ///< at the input positions (first outer iteration)
  double final_energy{0.0};   ///< at the output (last outer iteration's fan)
  int iterations{0};          ///< L-BFGS iterations over all outer iterations
  int outer_iterations{0};    ///< outer iterations run
  std::string solver_summary; ///< Ceres' brief reports, one line per outer iteration
};

/// \brief Denoising by the global normal energy of Kalogerakis,
/// Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of curvature from
/// noisy point clouds", CAD 41(4), 2009, section 4.2.
///
/// \details The points move so that the normals of the triangles `(p_i, q_j,
/// q_k)` of each point's fan agree with its target normal (the robustly
/// corrected normal `n_i'` of RobustCurvatureEstimation, or a crease-aware
/// choice):
///
///   `E = sum_i sum_{(j,k) in T(i)} a_ijk phi(|n_i' - s_ijk unit((q_j - p_i) x
///   (q_k - p_i))|)`, `phi(x) = (x^2 + eps^2)^(1/4) - sqrt(eps)`,
///
/// minimised with an analytic gradient and Ceres' GradientProblemSolver
/// (L-BFGS), in `outer_iterations` solves, each after the first on a model
/// re-estimated on the moved points. Deviations from the paper (each an
/// option; docs/algorithm.md, "Denoising", gives every choice and its
/// measurements): the fan over the minimum neighbourhood (`min_angle`,
/// `max_angle`), smoothed square root (`epsilon`), degenerate-area ramp
/// (`degenerate_area`), transported targets (`transport_targets`), three
/// outer iterations, crease-aware targets and fans (`crease_targets`,
/// CreaseTargetOptions), bounded motion (`motion`, `tangent_bound`,
/// `normal_bound`), optional fit weights and normal gate.
///
/// **Contract.**
///  - Input: a cloud with xyz and normals; the model given with
///    setCurvatureModel() must match it (`CurvatureModel::matches()`), else one
///    is estimated with `curvature_options` (one pass by default).
///  - Output: same size and order as the input, every field copied; `x y z`
///    moved and the normal fields set to the target normals of the last outer
///    iteration. Points outside the indices, with non-finite coordinates, a
///    zero or non-finite normal, no estimate, or exact duplicates (all copies
///    but the first) are held fixed and keep their fields.
///  - Failure (bad options, an index of setIndices() outside the input (the
///    indices are a set: repeats are harmless), fewer than 7 distinct valid
///    points, a model of another cloud, a failed estimate, cancellation):
///    PCL_ERROR / PCL_WARN,
///    the output is the input, getReport().success is false and its message
///    says why.
///  - Threads: OpenMP for the energy and the estimator; the result is
///    bit-identical for any thread count.
///  - Order: the filter works on the input in Morton order (a given model is
///    renumbered to it) and maps every result back, so any order of the same
///    points gives the same result at each point, bit for bit.
///
/// \code
/// locus::NormalDrivenDenoising<pcl::PointNormal> denoise;
/// denoise.setInputCloud(cloud);                // xyz + normals
/// denoise.setCurvatureModel(est.getModel());   // optional: stage 1's model
/// denoise.setOuterIterations(1);             // the paper: one solve (default 3)
/// pcl::PointCloud<pcl::PointNormal> smooth;
/// denoise.filter(smooth);                      // same points, moved
/// std::cout << denoise.getReport().solver_summary << "\n";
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

  /// \param[in] nr_threads threads of the energy and of the estimator (0 = all)
  explicit NormalDrivenDenoising(unsigned int nr_threads = 0)
  {
    filter_name_ = "NormalDrivenDenoising";
    setNumberOfThreads(nr_threads);
  }

  /// Threads (0 = all cores). Not an option: results do not depend on it.
  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }

  /// \brief The curvature model of the input cloud for the first outer
  /// iteration. \return false (PCL_ERROR, model not taken) when an input cloud
  /// is set and the model does not match it; checked again at filter time.
  bool setCurvatureModel(const CurvatureModel::ConstPtr& model);
  /// Forgets the model given (the next filter() estimates one).
  void resetCurvatureModel() { input_model_.reset(); }
  /// The model the last outer iteration used (of the positions it started
  /// from), in the input's order; null when the last filter() failed or was
  /// cancelled.
  CurvatureModel::ConstPtr getCurvatureModel() const { return last_model_; }

  /// \brief All options at once (NormalDenoisingOptions documents each field
  /// and its default); checked by validate() in filter().
  void setOptions(const NormalDenoisingOptions& options) { options_ = options; }
  const NormalDenoisingOptions& getOptions() const { return options_; }
  void setEpsilon(double eps) { options_.epsilon = eps; }
  void setDegenerateArea(double area) { options_.degenerate_area = area; }
  void setMinAngle(double degrees) { options_.min_angle = degrees; }
  void setMaxAngle(double degrees) { options_.max_angle = degrees; }
  void setMaxIterations(int n) { options_.max_iterations = n; }
  void setFunctionTolerance(double tol) { options_.function_tolerance = tol; }
  void setGradientTolerance(double tol) { options_.gradient_tolerance = tol; }
  void setParameterTolerance(double tol) { options_.parameter_tolerance = tol; }
  void setLbfgsRank(int rank) { options_.lbfgs_rank = rank; }
  void setOuterIterations(int n) { options_.outer_iterations = n; }
  void setUseFitWeights(bool on) { options_.use_fit_weights = on; }
  void setNormalGate(double degrees) { options_.normal_gate = degrees; }
  void setMotion(DenoisingMotion motion) { options_.motion = motion; }
  void setTangentBound(double h_multiple) { options_.tangent_bound = h_multiple; }
  void setNormalBound(double h_multiple) { options_.normal_bound = h_multiple; }
  void setCreaseTargets(bool on) { options_.crease_targets = on; }
  void setCreaseOptions(const CreaseTargetOptions& options)
  {
    options_.crease_options = options;
  }
  void setNoiseScale(double s) { options_.noise_scale = s; }
  void setTransportTargets(bool on) { options_.transport_targets = on; }
  void setNoiseNeighbours(int k) { options_.noise_neighbours = k; }
  void setSpacing(double h) { options_.spacing = h; }
  void setCurvatureOptions(const RobustCurvatureOptions& options)
  {
    options_.curvature_options = options;
  }
  /// Progress in [0, 1] (outer and L-BFGS iterations); return false to cancel
  /// (the output is then the input).
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// \brief Checks every option and the input (a cloud, a model that matches
  /// it); PCL_ERROR names the bad option; the reason goes to `message` when
  /// given. filter() calls it (from applyFilter).
  bool validate(std::string* message = nullptr) const;
  /// What the last filter() did: counts, energies, solver summary, seconds.
  const DenoisingReport& getReport() const { return report_; }
  /// Per input point: 1 where it was an edge point (two faces) in the last
  /// outer iteration.
  const std::vector<std::uint8_t>& getEdgePointMask() const { return edge_mask_; }

protected:
  void applyFilter(PointCloud& output) override;

private:
  /// The state the outer iterations share.
  struct Working
  {
    /// Working point k is input point order[k]: the input in Morton order (for
    /// the cache and the TLB).
    std::vector<std::uint32_t> order;
    pcl::PointCloud<pcl::PointNormal>::Ptr cloud; ///< what the estimator sees
    std::vector<Eigen::Vector3d> positions, input_normals, targets;
    std::vector<std::uint8_t> valid, in_indices, duplicate, free, centre_ok;
    std::vector<std::uint8_t> seeds; ///< the crease zone's seeds
    double first_noise_scale{0.0};
    std::uint64_t last_fingerprint{0}; ///< of the last round's start, input order
  };
  /// Valid and duplicate points, the working cloud (the input in Morton
  /// order); false (report_.message) below 7 distinct valid points.
  bool prepare(Working& work);
  /// One outer iteration (the estimate when `model` is null first); false
  /// (report_.message) when the estimate fails or the solve is cancelled.
  bool runRound(Working& work, CurvatureModel::ConstPtr& model, int round, int rounds);
  /// Keeps the last round's model (round `round`), renumbered to the input's
  /// order.
  /// The report and edge mask after outer round `round`.
  void recordRound(const Working& work,
                   const detail::NormalDenoisingEnergy& energy,
                   const detail::LbfgsResult& result,
                   int round,
                   std::size_t fixed,
                   double h);
  void lastModel(const Working& work, const CurvatureModel::ConstPtr& model, int round);
  /// The moved points and their target normals into `output`.
  void writeOutput(const Working& work, PointCloud& output) const;

  NormalDenoisingOptions options_;
  unsigned int threads_{1};
  ProgressCallback progress_;
  CurvatureModel::ConstPtr input_model_;
  CurvatureModel::ConstPtr last_model_;
  std::vector<std::uint8_t> edge_mask_;
  DenoisingReport report_;
};

/// \brief The noise scale `s` that NormalDrivenDenoising estimates on its
/// input (DenoisingReport::noise_scale: 1.4826 times the median over centres
/// of the median absolute deviation of the heights of each centre's nearest
/// `noise_neighbours` region points over its corrected normal's plane, at
/// least 0.05 h), taken over at most `max_centres` evenly strided finite
/// points (0 = every one).
/// \details The estimator (`options.curvature_options`, with
/// `options.spacing` when set) runs on the centres only, its search over the
/// whole cloud; with every point as a centre the value is the filter's own
/// (duplicates aside, which the filter skips). This is how a cloud-wide value
/// is computed once for many parts of a cloud (`locus tile`), so that each part
/// does not re-derive it from its own points. Returns NaN (and `message`) when
/// the estimate fails or no centre has one.
/// \code
/// double s = locus::estimateDenoisingNoiseScale(cloud, {}, 20000, 0);
/// locus::NormalDrivenDenoising<pcl::PointNormal> denoiser;
/// denoiser.setNoiseScale(s);   // the same s for every tile
/// \endcode
LOCUS_EXPORTS double
estimateDenoisingNoiseScale(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& cloud,
                            const NormalDenoisingOptions& options,
                            std::size_t max_centres,
                            unsigned int threads,
                            std::string* message = nullptr);

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/filters/impl/normal_driven_denoising.hpp>
#endif
