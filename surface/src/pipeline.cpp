// Pipeline: the default chain (normals, outliers, denoising, the final estimate
// and the direction field), step by step.
#include <locus/common/threads.h>
#include <locus/features/curvature_model_estimation.h>
#include <locus/surface/pipeline.h>

#include <pcl/common/io.h>

#include <chrono>
#include <cmath>

namespace locus {

namespace {

/// True when some point has a finite, non-zero normal.
bool
hasNormals(const pcl::PointCloud<pcl::PointNormal>& cloud)
{
  for (const auto& p : cloud.points) {
    const float n2 =
        p.normal_x * p.normal_x + p.normal_y * p.normal_y + p.normal_z * p.normal_z;
    if (std::isfinite(n2) && n2 > 1e-12f)
      return true;
  }
  return false;
}

} // namespace

namespace detail {

void
checkOptions(const PipelineOptions& o, OptionCheck& check)
{
  check.atLeast("normal_options.k", o.normal_options.k, 3);
  std::string previous = check.setPrefix("outlier_options.");
  checkOptions(o.outlier_options, check);
  check.setPrefix("denoising_options.");
  checkOptions(o.denoising_options, check);
  check.setPrefix("direction_options.");
  checkOptions(o.direction_options, check);
  check.setPrefix(previous);
}

} // namespace detail

Pipeline::Pipeline(unsigned int nr_threads)
{
  setNumberOfThreads(nr_threads);
}

void
Pipeline::setNumberOfThreads(unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

bool
Pipeline::validate(std::string* message) const
{
  detail::OptionCheck check("Pipeline");
  detail::checkOptions(options_, check);
  return check.result(message);
}

ProgressCallback
Pipeline::part(double begin, double end) const
{
  if (!progress_)
    return {};
  const ProgressCallback outer = progress_;
  return [outer, begin, end](double f) { return outer(begin + (end - begin) * f); };
}

void
Pipeline::begin(const char* step, double from, double to) const
{
  if (step_)
    step_(step, from, to);
}

bool
Pipeline::fail(const std::string& step, const std::string& why, PipelineResult& out)
{
  report_.success = false;
  report_.message = step + ": " + why;
  if (why == "cancelled")
    report_.cancelled = true;
  PCL_ERROR("[locus::Pipeline::run] %s\n", report_.message.c_str());
  out = PipelineResult();
  return false;
}

bool
Pipeline::normals(pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out)
{
  if (hasNormals(*cloud))
    return true;
  begin("normals", 0.0, 0.05);
  const auto start = std::chrono::steady_clock::now();
  OrientedNormalsOptions o = options_.normal_options;
  o.threads = threads_;
  auto oriented = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  if (!estimateOrientedNormals(*cloud, *oriented, o))
    return fail("normals", "cannot estimate normals (too few valid points?)", out);
  cloud = oriented;
  report_.normals_estimated = true;
  report_.normals_seconds = detail::secondsSince(start);
  return true;
}

bool
Pipeline::outliers(pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out)
{
  out.survivors.resize(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    out.survivors[i] = static_cast<pcl::index_t>(i);
  if (!options_.remove_outliers)
    return true;
  begin("outliers", 0.05, 0.35);
  const auto start = std::chrono::steady_clock::now();
  IRLSOutlierRemoval<pcl::PointNormal> sor;
  sor.setNumberOfThreads(threads_);
  // Every later step estimates its own model (the denoiser on the survivors,
  // the field on the denoised points): the filter's survivor model would be
  // two passes of the estimator computed and thrown away. No flag of its
  // models is read either (votesOnly).
  IRLSOutlierOptions o = options_.outlier_options.votesOnly();
  o.compute_survivor_model = false;
  sor.setOptions(o);
  sor.setProgressCallback(part(0.05, 0.35));
  sor.setInputCloud(cloud);
  pcl::PointCloud<pcl::PointNormal> kept;
  sor.filter(kept);
  report_.outliers = sor.getReport();
  if (!sor.getReport().success)
    return fail("outlier removal",
                sor.getReport().cancelled ? "cancelled" : sor.getReport().message,
                out);
  out.survivors = sor.getSurvivorIndices();
  auto survivors = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(*cloud, out.survivors, *survivors);
  report_.outliers_removed = cloud->size() - survivors->size();
  cloud = survivors;
  report_.outliers_seconds = detail::secondsSince(start);
  return true;
}

bool
Pipeline::denoising(pcl::PointCloud<pcl::PointNormal>::Ptr& cloud, PipelineResult& out)
{
  if (!options_.denoise)
    return true;
  begin("denoising", 0.35, 0.8);
  const auto start = std::chrono::steady_clock::now();
  NormalDrivenDenoising<pcl::PointNormal> denoiser(threads_);
  denoiser.setOptions(options_.denoising_options);
  denoiser.setProgressCallback(part(0.35, 0.8));
  denoiser.setInputCloud(cloud);
  auto moved = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  denoiser.filter(*moved);
  report_.denoising = denoiser.getReport();
  if (!denoiser.getReport().success || moved->size() != cloud->size())
    return fail("denoising",
                denoiser.getReport().cancelled ? "cancelled"
                                               : denoiser.getReport().message,
                out);
  cloud = moved;
  report_.denoising_seconds = detail::secondsSince(start);
  return true;
}

bool
Pipeline::field(const pcl::PointCloud<pcl::PointNormal>::Ptr& cloud,
                PipelineResult& out)
{
  begin("field", 0.8, 1.0);
  const auto start = std::chrono::steady_clock::now();
  PrincipalDirectionField<pcl::PointNormal> field(threads_);
  field.setOptions(options_.direction_options);
  field.setProgressCallback(part(0.8, 1.0));
  field.setInputCloud(cloud);
  CurvatureModel model;
  const bool ok = field.compute(model);
  report_.field = field.getReport();
  if (!ok)
    return fail("direction field",
                field.getReport().cancelled ? "cancelled" : field.getReport().message,
                out);
  out.model = field.getModel();
  report_.field_seconds = detail::secondsSince(start);
  return true;
}

bool
Pipeline::run(const pcl::PointCloud<pcl::PointNormal>::ConstPtr& input,
              PipelineResult& out)
{
  const auto start = std::chrono::steady_clock::now();
  report_ = PipelineReport();
  out = PipelineResult();
  auto finish = [&](bool ok) {
    report_.seconds = detail::secondsSince(start);
    return ok;
  };
  std::string why;
  if (!validate(&why))
    return finish(fail("options", why, out));
  if (!input || input->empty())
    return finish(fail("input", "no input cloud, or an empty one", out));
  report_.input_points = input->size();
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>(*input);
  if (!normals(cloud, out) || !outliers(cloud, out) || !denoising(cloud, out) ||
      !field(cloud, out))
    return finish(false);
  out.cloud = cloud;
  report_.output_points = cloud->size();
  report_.success = true;
  if (progress_)
    progress_(1.0);
  return finish(true);
}

} // namespace locus
