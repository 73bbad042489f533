// Meshes (.ply .obj .vtk); polylines are in polyline_io.cpp.
#include <locus/io/cloud_io.h>

#include "io_detail.h"

#include <pcl/console/print.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_io.h>
#include <pcl/io/vtk_lib_io.h>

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
  mesh = pcl::PolygonMesh();
  const Format format = formatFromPath(path);
  if (format != Format::Ply && format != Format::Obj && format != Format::Vtk)
    return fail(error, path + ": meshes are read from .ply, .obj or .vtk");
  if (!std::ifstream(path).good())
    return fail(error, path + ": cannot open the file");
  int r = -1;
  if (format == Format::Ply)
    r = pcl::io::loadPLYFile(path, mesh);
  else if (format == Format::Obj)
    r = pcl::io::loadOBJFile(path, mesh);
  else
    r = pcl::io::loadPolygonFileVTK(path, mesh) > 0 ? 0 : -1;
  if (r < 0 || mesh.polygons.empty()) {
    mesh = pcl::PolygonMesh();
    return fail(error, path + ": no polygon mesh in the file");
  }
  const std::size_t n = std::size_t(mesh.cloud.width) * mesh.cloud.height;
  for (const auto& poly : mesh.polygons)
    for (const auto v : poly.vertices)
      if (v < 0 || static_cast<std::size_t>(v) >= n) {
        mesh = pcl::PolygonMesh();
        return fail(error, path + ": a face refers to a vertex that does not exist");
      }
  return true;
}

} // namespace io
} // namespace locus
