// Meshes (.ply .obj .vtk); polylines are in polyline_io.cpp.
#include <locus/io/cloud_io.h>

#include "io_detail.h"
#include "readers.h"

#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_io.h>

#include <fstream>
#include <string>

namespace locus {
namespace io {

namespace {

using detail::checkWritableTarget;
using detail::commit;
using detail::fail;
using detail::temporaryPath;

} // namespace

bool
writeMesh(const std::string& path, const pcl::PolygonMesh& mesh, std::string* error)
{
  const Format format = formatFromPath(path);
  if (format != Format::Ply && format != Format::Obj && format != Format::Vtk)
    return fail(error, path + ": meshes are written as .ply, .obj or .vtk");
  if (!checkWritableTarget(path, error))
    return false;
  const std::string tmp = temporaryPath(path);
  int r = -1;
  if (format == Format::Ply)
    r = pcl::io::savePLYFileBinary(tmp, mesh);
  else if (format == Format::Obj)
    r = pcl::io::saveOBJFile(tmp, mesh);
  else
    r = pcl::io::saveVTKFile(tmp, mesh);
  if (r < 0) {
    commit(tmp, path, false, error);
    return fail(error, path + ": write failed");
  }
  return commit(tmp, path, true, error);
}

bool
readMesh(const std::string& path, pcl::PolygonMesh& mesh, std::string* error)
{
  // LOCUS's own readers (PCL's OBJ loader and VTK's legacy reader crash on
  // some malformed files): the positions as stored (no shift), the faces.
  mesh = pcl::PolygonMesh();
  const Format format = formatFromPath(path);
  if (format != Format::Ply && format != Format::Obj && format != Format::Off &&
      format != Format::Vtk)
    return fail(error, path + ": meshes are read from .ply, .obj, .off or .vtk");
  pcl::PointCloud<pcl::PointXYZ> xyz;
  std::vector<pcl::Vertices> faces;
  if (format == Format::Vtk) {
    std::vector<Eigen::Vector3f> points;
    if (!detail::readVtkMesh(path, points, faces, error))
      return false;
    for (const auto& p : points)
      xyz.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  } else {
    CloudData data;
    ReadOptions options;
    options.shift_mode = ShiftMode::None;
    if (!readCloud(path, data, options, error))
      return false;
    pcl::copyPointCloud(*data.cloud, xyz);
    faces = std::move(data.faces);
  }
  if (faces.empty())
    return fail(error, path + ": no polygon mesh in the file (no faces)");
  for (const auto& poly : faces)
    for (const auto v : poly.vertices)
      if (v < 0 || static_cast<std::size_t>(v) >= xyz.size())
        return fail(error, path + ": a face refers to a vertex that does not exist");
  pcl::toPCLPointCloud2(xyz, mesh.cloud);
  mesh.polygons = std::move(faces);
  return true;
}

} // namespace io
} // namespace locus
