// The input of every example: a cloud read with locus::io::readCloud (.pcd,
// .ply, .xyz, .las, .obj, .off), with oriented PCA normals when the file has
// none. Each failure prints one line and returns false.
#pragma once

#include <locus/features/normal_orientation.h>
#include <locus/io/cloud_io.h>

#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstdio>
#include <string>

namespace locus_example {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

/// Reads `path` into `cloud`; `has_normals` says whether the file had normals.
inline bool
readPoints(const char* path, Cloud::Ptr& cloud, bool* has_normals = nullptr)
{
  locus::io::CloudData data;
  std::string error;
  if (!locus::io::readCloud(path, data, &error)) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return false;
  }
  cloud = data.cloud;
  if (has_normals)
    *has_normals = data.has_normals;
  return true;
}

/// Reads `path` into `cloud`, estimating oriented normals when it has none.
inline bool
readCloud(const char* path, Cloud::Ptr& cloud)
{
  bool has_normals = false;
  if (!readPoints(path, cloud, &has_normals))
    return false;
  if (has_normals)
    return true;
  Cloud::Ptr oriented(new Cloud);
  if (!locus::estimateOrientedNormals(*cloud, *oriented)) {
    std::fprintf(stderr, "error: %s: no normals could be estimated\n", path);
    return false;
  }
  cloud = oriented;
  return true;
}

/// \brief False, with the usage line, unless there are one or two arguments.
/// PCL's own messages are silenced: as the locus tool does, the example says
/// each error once, in its own line (the stages' reports carry the reason).
inline bool
start(int argc, char** argv, const char* usage)
{
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  if (argc >= 2 && argc <= 3)
    return true;
  std::fprintf(stderr, "usage: %s %s\n", argv[0], usage);
  return false;
}

} // namespace locus_example
