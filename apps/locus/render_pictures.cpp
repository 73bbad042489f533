// The pictures of `locus render` and `locus run` (render_pictures.h).
#include "render_pictures.h"

#include "chain.h"

#include <pcl/common/io.h>

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace locus {
namespace app {

bool
isPng(const std::string& path)
{
  if (path.size() < 5)
    return false;
  std::string ext = path.substr(path.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return ext == ".png";
}

void
Picture::setCloud(const io::CloudData& data,
                  render::ColorField field,
                  const std::string& input)
{
  cloud_.reset(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::copyPointCloud(*data.cloud, *cloud_);
  normals_.reset();
  if (data.has_normals) {
    normals_.reset(new pcl::PointCloud<pcl::Normal>);
    pcl::copyPointCloud(*data.cloud, *normals_);
  }
  std::string why;
  if (!render::fieldValues(data.extra, field, values_, &why))
    throw UsageError(input + ": " + why +
                     "; render the curvature.pcd of `locus run` "
                     "or `locus curvature`, or use --color none");
}

void
Picture::setCloud(const pcl::PointCloud<pcl::PointNormal>& cloud,
                  std::vector<double> values)
{
  cloud_.reset(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::copyPointCloud(cloud, *cloud_);
  normals_.reset(new pcl::PointCloud<pcl::Normal>);
  pcl::copyPointCloud(cloud, *normals_);
  values_ = std::move(values);
}

void
Picture::readLines(const std::string& path, const Eigen::Vector3d& shift)
{
  std::string err;
  if (!io::readPolylines(path, scene_lines_, &err))
    throw Error(err);
  if (!shift.isZero())
    for (auto& line : scene_lines_)
      for (auto& p : line.points)
        p = (p.cast<double>() - shift).cast<float>();
}

void
Picture::readMesh(const std::string& path, const Eigen::Vector3d& shift)
{
  pcl::PolygonMesh mesh;
  std::string err;
  if (!io::readMesh(path, mesh, &err))
    throw Error(err);
  unshift(mesh, -shift);
  setMesh(std::move(mesh));
}

void
Picture::setMesh(pcl::PolygonMesh mesh)
{
  mesh_ = std::move(mesh);
  has_mesh_ = true;
}

void
Picture::meshOfInput(const io::CloudData& data)
{
  pcl::PolygonMesh mesh;
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pcl::copyPointCloud(*data.cloud, xyz);
  pcl::toPCLPointCloud2(xyz, mesh.cloud);
  mesh.polygons = data.faces;
  setMesh(std::move(mesh));
  draw_points_ = false;
}

render::RenderReport
Picture::write(const std::string& path, const render::RenderOptions& options)
{
  render::Scene scene;
  scene.cloud = cloud_;
  scene.normals = normals_;
  scene.values = values_;
  scene.draw_points = draw_points_;
  scene.lines = scene_lines_;
  scene.mesh = has_mesh_ ? &mesh_ : nullptr;
  render::RenderReport report;
  if (!render::renderPng(scene, options, path, report))
    throw Error(path + ": " + report.message);
  return report;
}

namespace {

/// Mean curvature per point of the model (NaN where there is none).
std::vector<double>
meanCurvature(const CurvatureModel& model)
{
  std::vector<double> h;
  h.reserve(model.records().size());
  for (const CurvatureRecord& r : model.records())
    h.push_back(0.5 * (static_cast<double>(r.k1) + r.k2));
  return h;
}

} // namespace

void
writeRunPictures(const std::filesystem::path& dir,
                 const pcl::PointCloud<pcl::PointNormal>& cloud,
                 const CurvatureModel& model,
                 const CurvatureLines* lines,
                 const pcl::PolygonMesh* mesh,
                 const Common& common,
                 int up_axis,
                 nlohmann::json& report)
{
  std::string why;
  if (!render::ensureDisplay(&why)) {
    std::fprintf(stderr, "locus: warning: no pictures: %s\n", why.c_str());
    report["pictures"] = {{"written", nlohmann::json::array()}, {"skipped", why}};
    return;
  }
  render::RenderOptions options;
  options.up_axis = up_axis;
  Picture curvature;
  curvature.setCloud(cloud, meanCurvature(model));
  options.color = render::ColorField::Mean;
  const auto range = curvature.write((dir / "curvature.png").string(), options);
  nlohmann::json written = {"curvature.png"};
  options.color = render::ColorField::None;
  if (lines) {
    Picture with_lines;
    with_lines.setCloud(cloud, {});
    with_lines.setLines(polylinesOf(lines->lines, Eigen::Vector3d::Zero()));
    with_lines.write((dir / "lines.png").string(), options);
    written.push_back("lines.png");
  }
  if (mesh) {
    Picture faces; // coloured by the mean curvature of the nearest point
    faces.setCloud(cloud, meanCurvature(model));
    faces.drawPoints(false);
    pcl::PolygonMesh local = *mesh;
    unshift(local, -common.shift); // the mesh is in the input's frame
    faces.setMesh(std::move(local));
    options.color = render::ColorField::Mean;
    faces.write((dir / "mesh.png").string(), options);
    written.push_back("mesh.png");
  }
  report["pictures"] = {{"written", written},
                        {"mean_curvature_range", {range.range_low, range.range_high}},
                        {"size", {options.width, options.height}}};
}

} // namespace app
} // namespace locus
