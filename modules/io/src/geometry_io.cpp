// Meshes (.ply .obj .vtk); polylines are in polyline_io.cpp.
#include <locus/io/cloud_io.h>

#include "io_detail.h"

#include <pcl/console/print.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_io.h>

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

} // namespace io
} // namespace locus
