/// \file pipeline.h
/// \brief Pipeline: the default chain on a raw scan, from points to the field
/// the lines follow (normals if missing, robust curvature, outlier removal,
/// denoising, re-estimation, the direction field).
/// \ingroup surface
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/features/normal_orientation.h>
#include <locus/features/principal_direction_field.h>
#include <locus/features/robust_curvature_options.h>
#include <locus/filters/irls_outlier_removal.h>
#include <locus/filters/normal_driven_denoising.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/types.h>

#include <cstddef>
#include <functional>
#include <string>

namespace locus {

/// \brief Options of Pipeline: a switch per optional step and each step's own
/// options (their defaults are the stages').
struct PipelineOptions
{
  /// Remove outliers (IRLSOutlierRemoval) before denoising.
  bool remove_outliers{true};
  /// Denoise (NormalDrivenDenoising) before the final estimate.
  bool denoise{true};
  /// PCA normals, oriented, when the input has none (OrientedNormalsOptions;
  /// its `threads` is the pipeline's).
  OrientedNormalsOptions normal_options{};
  /// Outlier removal (it estimates the curvature it votes with). Its
  /// `compute_survivor_model` is ignored: the pipeline never re-estimates the
  /// survivors there, as the next step estimates its own model. So is its
  /// `curvature_options.umbilic_max_factor`: the votes read no umbilic flag,
  /// so its estimates skip the umbilic test across scales (same outliers).
  IRLSOutlierOptions outlier_options{};
  /// Denoising (it estimates its own model, one pass by default).
  NormalDenoisingOptions denoising_options{};
  /// The field the lines follow (its `curvature_options` make the final
  /// estimate on the cleaned, denoised cloud).
  DirectionFieldOptions direction_options{};
};

namespace detail {
/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const PipelineOptions& options, OptionCheck& check);
} // namespace detail

/// \brief What the last Pipeline::run() did, step by step.
struct PipelineReport : StageStatus
{
  std::size_t input_points{0};
  bool normals_estimated{false}; ///< the input had no normals
  std::size_t outliers_removed{0};
  std::size_t output_points{0};
  double normals_seconds{0.0};
  double outliers_seconds{0.0};
  double denoising_seconds{0.0};
  double field_seconds{0.0}; ///< the final estimate and the direction field
  IRLSOutlierReport outliers;
  DenoisingReport denoising;
  DirectionFieldReport field;
};

/// \brief What Pipeline::run() returns.
struct PipelineResult
{
  /// The cleaned, denoised cloud with its normals (the survivors, in input
  /// order).
  pcl::PointCloud<pcl::PointNormal>::Ptr cloud;
  /// For each point of `cloud`, its index in the input.
  pcl::Indices survivors;
  /// The direction field's model of `cloud` (umbilic labels set): what
  /// CurvatureLineTracer follows as it is.
  CurvatureModel::ConstPtr model;
};

/// \brief The default chain of LOCUS on a raw scan (Kalogerakis et al. 2009,
/// sections 3-5.1): oriented PCA normals when the input has none; outlier
/// removal (IRLSOutlierRemoval, with the robust curvature it votes with);
/// denoising (NormalDrivenDenoising); the robust curvature again on the
/// cleaned cloud and the direction field (PrincipalDirectionField).
///
/// \details Each step runs with its own options (PipelineOptions) and can be
/// switched off; the lines and the mesh stages take the result. Progress in
/// [0, 1] over the whole chain (a callback that returns false cancels it).
/// Threads: every step's OpenMP work; the result is the same for any thread
/// count, as each step's is. Bad input (empty cloud, no valid point, bad
/// options, a step that fails): PCL_ERROR, run() returns false and
/// getReport().message names the step and why; `out` is then left empty.
///
/// \code
/// locus::Pipeline pipeline;
/// locus::PipelineResult result;
/// if (pipeline.run(scan, result)) {
///   locus::CurvatureLineTracer<pcl::PointNormal> tracer;
///   tracer.setInputCloud(result.cloud);
///   tracer.setCurvatureModel(result.model);
///   locus::CurvatureLines lines;
///   tracer.traceNetwork(lines);
/// }
/// \endcode
class LOCUS_EXPORTS Pipeline
{
public:
  /// \param[in] nr_threads threads (0 = all cores)
  explicit Pipeline(unsigned int nr_threads = 0);

  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }
  void setOptions(const PipelineOptions& options) { options_ = options; }
  const PipelineOptions& getOptions() const { return options_; }
  void setRemoveOutliers(bool on) { options_.remove_outliers = on; }
  void setDenoise(bool on) { options_.denoise = on; }
  /// Progress in [0, 1] over the chain; return false to cancel.
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }
  /// \brief Called as each step that runs begins: its name ("normals",
  /// "outliers", "denoising", "field") and its span [begin, end] of the
  /// chain's progress (a tool shows "step 2/4" and the step's own percentage).
  using StepCallback =
      std::function<void(const std::string& step, double begin, double end)>;
  void setStepCallback(StepCallback callback) { step_ = std::move(callback); }

  /// Checks every option; PCL_ERROR names the bad one.
  bool validate(std::string* message = nullptr) const;

  /// \brief Runs the chain on `input` (xyz and normals; normals that are all
  /// zero or non-finite count as none). \return getReport().success
  bool run(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& input,
           PipelineResult& out);

  const PipelineReport& getReport() const { return report_; }

private:
  /// A progress callback for the step spanning [begin, end] of the chain.
  ProgressCallback part(double begin, double end) const;
  bool fail(const std::string& step, const std::string& why, PipelineResult& out);
  /// The steps (each false on failure or cancellation, with the report set).
  bool normals(pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out);
  bool outliers(pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out);
  bool denoising(pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out);
  bool field(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out);

  PipelineOptions options_;
  unsigned int threads_{1};
  /// Says that `step` begins (the step callback).
  void begin(const char* step, double from, double to) const;

  ProgressCallback progress_;
  StepCallback step_;
  PipelineReport report_;
};

} // namespace locus
