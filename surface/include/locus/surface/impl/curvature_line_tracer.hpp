/// \file curvature_line_tracer.hpp
/// \brief Template definitions of CurvatureLineTracer.
#pragma once

#include <locus/common/threads.h>

#include <locus/surface/curvature_line_tracer.h>

#include <pcl/common/io.h>

#include <chrono>
#include <string>

namespace locus {

template <typename PointT>
void
CurvatureLineTracer<PointT>::setNumberOfThreads(unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::forget()
{
  engine_.reset();
  lines_.clear();
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::setInputCloud(const PointCloudConstPtr& cloud)
{
  pcl::PCLSurfaceBase<PointT>::setInputCloud(cloud);
  forget();
  report_ = CurvatureLineTracerReport();
}

template <typename PointT>
bool
CurvatureLineTracer<PointT>::setCurvatureModel(const CurvatureModel::ConstPtr& model)
{
  if (!modelFitsCloud(model, input_, std::string("CurvatureLineTracer")))
    return false;
  input_model_ = model;
  forget();
  return true;
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::resetCurvatureModel()
{
  input_model_.reset();
  forget();
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::setOptions(const CurvatureLineTracerOptions& options)
{
  options_ = options;
  forget();
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::setDirectionOptions(const DirectionFieldOptions& options)
{
  options_.direction_options = options;
  forget();
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::setCellOptions(const SurfaceCellsOptions& options)
{
  options_.cell_options = options;
  forget();
}

template <typename PointT>
bool
CurvatureLineTracer<PointT>::validate(std::string* message) const
{
  detail::OptionCheck check(getClassName());
  detail::checkOptions(options_, check);
  detail::checkCloudAndModel(check, input_, input_model_, true);
  return check.result(message);
}

template <typename PointT>
bool
CurvatureLineTracer<PointT>::prepare()
{
  if (engine_.ready())
    return true;
  lines_.clear();
  report_ = CurvatureLineTracerReport();
  const auto start = std::chrono::steady_clock::now();
  report_.success = validate(&report_.message);
  if (report_.success) {
    auto working = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    pcl::copyPointCloud(*input_, *working); // xyz and normals
    report_.points = working->size();
    report_.success =
        engine_.prepare(working, input_model_, options_, threads_, progress_, report_);
    if (!report_.success)
      PCL_ERROR("[locus::CurvatureLineTracer::prepare] %s\n", report_.message.c_str());
  }
  report_.seconds = detail::secondsSince(start);
  return report_.success;
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::count(const CurvatureLine& line)
{
  ++report_.lines;
  ++report_.lines_per_family[line.family & 1];
  report_.samples += line.samples.size();
  report_.total_length += line.length();
  report_.steps += line.stats.steps;
  report_.retries += line.stats.retries;
  report_.lop_iterations += line.stats.lop_iterations;
  if (line.closed) {
    ++report_.closed_lines;
    ++report_.stops[static_cast<std::size_t>(LineStop::Closed)];
  } else {
    ++report_.stops[static_cast<std::size_t>(line.stop_start)];
    ++report_.stops[static_cast<std::size_t>(line.stop_end)];
  }
}

template <typename PointT>
CurvatureLine
CurvatureLineTracer<PointT>::traceLine(std::uint32_t seed, int family)
{
  CurvatureLine line;
  line.seed = seed;
  line.family = family;
  line.stop_start = line.stop_end = LineStop::InvalidSeed;
  if (!prepare())
    return line;
  if (seed >= input_->size() || (family != 0 && family != 1)) {
    PCL_ERROR("[locus::CurvatureLineTracer::traceLine] seed %u of %zu points, family "
              "%d (0 or 1): no line\n",
              seed,
              input_->size(),
              family);
    return line;
  }
  const auto start = std::chrono::steady_clock::now();
  line = engine_.trace(seed, family, options_);
  report_.trace_seconds += detail::secondsSince(start);
  count(line);
  lines_.push_back(line);
  return line;
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::clearLines()
{
  engine_.clearLines();
  lines_.clear();
  report_.lines = report_.closed_lines = report_.samples = 0;
  report_.lines_per_family[0] = report_.lines_per_family[1] = 0;
  report_.steps = report_.retries = report_.lop_iterations = 0;
  report_.total_length = report_.trace_seconds = 0.0;
  report_.stops.fill(0);
  report_.seeds_tried = report_.seeds_used = 0;
  report_.coverage[0] = report_.coverage[1] = 0.0;
}

template <typename PointT>
bool
CurvatureLineTracer<PointT>::traceNetwork(CurvatureLines& out)
{
  out = CurvatureLines();
  if (!prepare())
    return false;
  clearLines();
  const auto start = std::chrono::steady_clock::now();
  std::vector<CurvatureLine> lines;
  if (!engine_.traceNetwork(options_, progress_, lines, report_)) {
    report_.success = false;
    report_.cancelled = true;
    report_.message = "cancelled";
    PCL_WARN("[locus::CurvatureLineTracer::traceNetwork] cancelled\n");
    clearLines();
    return false;
  }
  for (const CurvatureLine& line : lines)
    count(line);
  lines_ = std::move(lines);
  report_.trace_seconds += detail::secondsSince(start);
  out.lines = lines_;
  out.cells = std::make_shared<const SurfaceCells>(engine_.cells());
  out.model = engine_.model();
  out.coverage[0] = report_.coverage[0];
  out.coverage[1] = report_.coverage[1];
  return true;
}

template <typename PointT>
void
CurvatureLineTracer<PointT>::reconstruct(pcl::PolygonMesh& output)
{
  output = pcl::PolygonMesh();
  if (!prepare())
    return;
  clearLines();
  if (seeds_.empty()) {
    CurvatureLines network;
    if (traceNetwork(network))
      linesToPolygonMesh(lines_, output);
    return;
  }
  for (std::size_t k = 0; k < seeds_.size(); ++k) {
    const LineSeed& seed = seeds_[k];
    for (int family = 0; family < 2; ++family)
      if (seed.family < 0 || seed.family == family)
        traceLine(seed.point, family);
    if (progress_ && !progress_(static_cast<double>(k + 1) / seeds_.size())) {
      report_.success = false;
      report_.cancelled = true;
      report_.message = "cancelled";
      PCL_WARN("[locus::CurvatureLineTracer::reconstruct] cancelled\n");
      return;
    }
  }
  linesToPolygonMesh(lines_, output);
}

} // namespace locus

#define PCL_INSTANTIATE_CurvatureLineTracer(T) \
  template class LOCUS_EXPORTS locus::CurvatureLineTracer<T>;
