/// \file curvature_quad_mesher.hpp
/// \brief Template definitions of CurvatureQuadMesher.
#pragma once

#include <locus/common/spacing.h>
#include <locus/common/threads.h>

#include <locus/surface/curvature_quad_mesher.h>

#include <pcl/common/io.h>
#include <pcl/type_traits.h>

#include <chrono>
#include <cstring>
#include <string>

namespace locus {

template <typename PointT>
void
CurvatureQuadMesher<PointT>::setNumberOfThreads(unsigned int nr_threads)
{
  threads_ = resolveThreads(nr_threads);
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::setInputCloud(const PointCloudConstPtr& cloud)
{
  pcl::SurfaceReconstruction<PointT>::setInputCloud(cloud);
  traced_.reset();
  report_ = CurvatureQuadMesherReport();
}

template <typename PointT>
bool
CurvatureQuadMesher<PointT>::setCurvatureModel(const CurvatureModel::ConstPtr& model)
{
  if (!modelFitsCloud(model, input_, getClassName()))
    return false;
  input_model_ = model;
  traced_.reset();
  return true;
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::resetCurvatureModel()
{
  input_model_.reset();
  traced_.reset();
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::setLines(std::shared_ptr<const CurvatureLines> lines)
{
  lines_ = std::move(lines);
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::setOptions(const CurvatureQuadMesherOptions& options)
{
  options_ = options;
  traced_.reset();
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::setLineOptions(const CurvatureLineTracerOptions& options)
{
  options_.line_options = options;
  traced_.reset();
}

template <typename PointT>
bool
CurvatureQuadMesher<PointT>::validate(std::string* message) const
{
  detail::OptionCheck check(getClassName());
  detail::checkOptions(options_, check);
  detail::checkCloudAndModel(check, input_, input_model_, true);
  if (check.ok() && lines_) {
    if (!lines_->cells || lines_->cells->size() != input_->size())
      check.fail("the lines given have no registry, or one of another cloud");
    else if (lines_->model && !lines_->model->matches(*input_))
      check.fail("the lines given were not traced on the input cloud");
  }
  if (this->use_indices_)
    PCL_WARN("[locus::%s::validate] setIndices() is not used: the whole input "
             "cloud is meshed\n",
             getClassName().c_str());
  return check.result(message);
}

template <typename PointT>
bool
CurvatureQuadMesher<PointT>::traceLines()
{
  if (traced_) {
    report_.line_report = traced_report_;
    return true;
  }
  auto working = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::copyPointCloud(*input_, *working); // xyz and normals
  CurvatureLineTracer<pcl::PointNormal> tracer(threads_);
  tracer.setInputCloud(working);
  tracer.setOptions(options_.line_options);
  tracer.setProgressCallback(progress_);
  if (input_model_ && !tracer.setCurvatureModel(input_model_))
    return false;
  auto lines = std::make_shared<CurvatureLines>();
  const bool ok = tracer.traceNetwork(*lines);
  traced_report_ = tracer.getReport();
  report_.line_report = traced_report_;
  if (!ok) {
    report_.cancelled = traced_report_.cancelled;
    report_.message = "tracing the lines: " + traced_report_.message;
    return false;
  }
  traced_ = lines;
  return true;
}

template <typename PointT>
bool
CurvatureQuadMesher<PointT>::run(detail::QuadMeshOutput& mesh)
{
  const auto start = std::chrono::steady_clock::now();
  report_ = CurvatureQuadMesherReport();
  half_edges_ = QuadMeshHalfEdges();
  meshed_.reset();
  report_.success = validate(&report_.message);
  if (report_.success) {
    report_.points = input_->size();
    if (!lines_) {
      report_.lines_traced = true;
      const auto t0 = std::chrono::steady_clock::now();
      report_.success = traceLines();
      report_.lines_seconds = detail::secondsSince(t0);
    }
  }
  if (report_.success) {
    meshed_ = lines_ ? lines_ : traced_;
    detail::QuadMeshInput in;
    in.lines = &meshed_->lines;
    in.cells = meshed_->cells.get();
    in.spacing = meshed_->model ? meshed_->model->spacing() : 0.0;
    if (!(in.spacing > 0.0)) {
      pcl::PointCloud<pcl::PointNormal> xyz;
      pcl::copyPointCloud(*input_, xyz);
      in.spacing = meanSpacing(xyz);
    }
    if constexpr (pcl::traits::has_field<PointT, pcl::fields::rgb>::value) {
      in.rgb.resize(input_->size());
      for (std::size_t i = 0; i < input_->size(); ++i) {
        float f = 0.f;
        pcl::getFieldValue<PointT, float>(
            (*input_)[i], pcl::traits::offset<PointT, pcl::fields::rgb>::value, f);
        std::memcpy(&in.rgb[i], &f, sizeof(f));
      }
    }
    if constexpr (pcl::traits::has_field<PointT, pcl::fields::intensity>::value) {
      in.intensity.resize(input_->size());
      for (std::size_t i = 0; i < input_->size(); ++i)
        in.intensity[i] = (*input_)[i].intensity;
    }
    report_.success = detail::meshLines(in, options_, mesh, half_edges_, report_);
  }
  if (!report_.success && !report_.message.empty())
    PCL_ERROR("[locus::CurvatureQuadMesher::reconstruct] %s\n",
              report_.message.c_str());
  report_.seconds = detail::secondsSince(start);
  return report_.success;
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::reconstruct(pcl::PolygonMesh& output)
{
  // PCL's reconstruct() reads the input's header before checking that there
  // is an input, and returns before performReconstruction() when initCompute()
  // fails: both cases end here with an empty output and a report.
  report_ = CurvatureQuadMesherReport();
  report_.message = "no input cloud";
  half_edges_ = QuadMeshHalfEdges();
  meshed_.reset();
  if (!input_) {
    PCL_ERROR("[locus::CurvatureQuadMesher::reconstruct] no input cloud\n");
    output = pcl::PolygonMesh();
    return;
  }
  pcl::SurfaceReconstruction<PointT>::reconstruct(output);
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::reconstruct(pcl::PointCloud<PointT>& points,
                                         std::vector<pcl::Vertices>& polygons)
{
  report_ = CurvatureQuadMesherReport();
  report_.message = "no input cloud";
  half_edges_ = QuadMeshHalfEdges();
  meshed_.reset();
  if (!input_) {
    PCL_ERROR("[locus::CurvatureQuadMesher::reconstruct] no input cloud\n");
    points.clear();
    polygons.clear();
    return;
  }
  pcl::SurfaceReconstruction<PointT>::reconstruct(points, polygons);
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::performReconstruction(pcl::PolygonMesh& output)
{
  detail::QuadMeshOutput mesh;
  if (!run(mesh))
    mesh = detail::QuadMeshOutput();
  const auto header = output.header;
  detail::toPolygonMesh(mesh, output);
  output.header = header;
  if (input_)
    output.cloud.header = input_->header;
}

template <typename PointT>
void
CurvatureQuadMesher<PointT>::performReconstruction(pcl::PointCloud<PointT>& points,
                                                   std::vector<pcl::Vertices>& polygons)
{
  detail::QuadMeshOutput mesh;
  const auto header = points.header;
  points.clear();
  polygons.clear();
  if (!run(mesh))
    mesh = detail::QuadMeshOutput();
  points.resize(mesh.positions.size());
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    PointT& p = points[i];
    p.x = mesh.positions[i].x();
    p.y = mesh.positions[i].y();
    p.z = mesh.positions[i].z();
    if constexpr (pcl::traits::has_normal<PointT>::value) {
      p.normal_x = mesh.normals[i].x();
      p.normal_y = mesh.normals[i].y();
      p.normal_z = mesh.normals[i].z();
    }
    if constexpr (pcl::traits::has_field<PointT, pcl::fields::rgb>::value) {
      if (!mesh.rgb.empty()) {
        float f = 0.f;
        std::memcpy(&f, &mesh.rgb[i], sizeof(f));
        pcl::setFieldValue<PointT, float>(
            p, pcl::traits::offset<PointT, pcl::fields::rgb>::value, f);
      }
    }
    if constexpr (pcl::traits::has_field<PointT, pcl::fields::intensity>::value) {
      if (!mesh.intensity.empty())
        p.intensity = mesh.intensity[i];
    }
  }
  points.width = static_cast<std::uint32_t>(points.size());
  points.height = 1;
  points.is_dense = true;
  points.header = header;
  polygons.reserve(mesh.faces.size());
  for (const auto& face : mesh.faces) {
    pcl::Vertices v;
    v.vertices.assign(face.begin(), face.end());
    polygons.push_back(std::move(v));
  }
}

} // namespace locus

#define PCL_INSTANTIATE_CurvatureQuadMesher(T) \
  template class LOCUS_EXPORTS locus::CurvatureQuadMesher<T>;
