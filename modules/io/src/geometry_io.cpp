// Polylines (legacy VTK) and meshes (.ply .obj .vtk).
#include <locus/io/cloud_io.h>

#include "io_detail.h"

#include <pcl/console/print.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_io.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace locus {
namespace io {

namespace {

using detail::checkWritableTarget;
using detail::commit;
using detail::fail;
using detail::temporaryPath;

} // namespace

bool
writePolylines(const std::string& path,
               const std::vector<Polyline>& lines,
               std::string* error)
{
  if (formatFromPath(path) != Format::Vtk)
    return fail(error, path + ": polylines are written as .vtk");
  if (!checkWritableTarget(path, error))
    return false;
  std::size_t n_points = 0, n_lines = 0;
  for (const auto& l : lines)
    if (l.points.size() >= 2) {
      n_points += l.points.size();
      ++n_lines;
    }
  const std::string tmp = temporaryPath(path);
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f)
    return fail(error, path + ": cannot open for writing");
  std::fprintf(f, "# vtk DataFile Version 4.2\nLOCUS lines of curvature\nASCII\n");
  std::fprintf(f, "DATASET POLYDATA\nPOINTS %zu float\n", n_points);
  for (const auto& l : lines)
    if (l.points.size() >= 2)
      for (const auto& p : l.points)
        std::fprintf(f, "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
  std::size_t size = 0;
  for (const auto& l : lines)
    if (l.points.size() >= 2)
      size += l.points.size() + 1;
  std::fprintf(f, "LINES %zu %zu\n", n_lines, size);
  std::size_t base = 0;
  for (const auto& l : lines) {
    if (l.points.size() < 2)
      continue;
    std::fprintf(f, "%zu", l.points.size());
    for (std::size_t i = 0; i < l.points.size(); ++i)
      std::fprintf(f, " %zu", base + i);
    std::fprintf(f, "\n");
    base += l.points.size();
  }
  std::fprintf(f, "POINT_DATA %zu\n", n_points);
  std::fprintf(f, "SCALARS family int 1\nLOOKUP_TABLE default\n");
  for (const auto& l : lines)
    if (l.points.size() >= 2)
      for (std::size_t i = 0; i < l.points.size(); ++i)
        std::fprintf(f, "%d\n", l.family);
  std::fprintf(f, "SCALARS curvature float 1\nLOOKUP_TABLE default\n");
  for (const auto& l : lines)
    if (l.points.size() >= 2)
      for (std::size_t i = 0; i < l.points.size(); ++i) {
        const float c = i < l.curvature.size()
                            ? l.curvature[i]
                            : std::numeric_limits<float>::quiet_NaN();
        if (std::isfinite(c))
          std::fprintf(f, "%.9g\n", c);
        else
          std::fprintf(f, "nan\n");
      }
  std::fprintf(f, "SCALARS line_id int 1\nLOOKUP_TABLE default\n");
  int position = 0;
  for (const auto& l : lines) {
    if (l.points.size() < 2)
      continue;
    const int id = l.id >= 0 ? l.id : position;
    for (std::size_t i = 0; i < l.points.size(); ++i)
      std::fprintf(f, "%d\n", id);
    ++position;
  }
  const bool ok = !std::ferror(f);
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    commit(tmp, path, false, error);
    return fail(error, path + ": write error");
  }
  return commit(tmp, path, true, error);
}

bool
readPolylines(const std::string& path, std::vector<Polyline>& lines, std::string* error)
{
  lines.clear();
  std::ifstream in(path);
  if (!in)
    return fail(error, path + ": cannot open");
  std::string word;
  std::vector<Eigen::Vector3f> points;
  std::vector<std::vector<std::size_t>> cells;
  std::vector<int> family, ids;
  std::vector<float> curvature;
  std::string header;
  std::getline(in, header);
  if (header.rfind("# vtk DataFile", 0) != 0)
    return fail(error, path + ": not a legacy VTK file");
  while (in >> word) {
    if (word == "POINTS") {
      std::size_t n;
      std::string type;
      if (!(in >> n >> type))
        return fail(error, path + ": bad POINTS");
      points.resize(n);
      for (auto& p : points)
        if (!(in >> p.x() >> p.y() >> p.z()))
          return fail(error, path + ": truncated POINTS");
    } else if (word == "LINES") {
      std::size_t n, size;
      if (!(in >> n >> size))
        return fail(error, path + ": bad LINES");
      cells.resize(n);
      for (auto& c : cells) {
        std::size_t k;
        if (!(in >> k))
          return fail(error, path + ": truncated LINES");
        c.resize(k);
        for (auto& i : c)
          if (!(in >> i) || i >= points.size())
            return fail(error, path + ": bad LINES index");
      }
    } else if (word == "POLYGONS") {
      return fail(error, path + ": holds POLYGONS, not LINES");
    } else if (word == "SCALARS") {
      std::string name, type, lut, lut_name;
      int comps = 1;
      in >> name >> type;
      std::string next;
      in >> next;
      if (next == "LOOKUP_TABLE")
        in >> lut_name;
      else {
        comps = std::stoi(next);
        in >> lut >> lut_name;
      }
      (void)comps;
      for (std::size_t i = 0; i < points.size(); ++i) {
        std::string token;
        if (!(in >> token))
          return fail(error, path + ": truncated " + name);
        if (name == "family")
          family.push_back(std::stoi(token));
        else if (name == "line_id")
          ids.push_back(std::stoi(token));
        else if (name == "curvature")
          curvature.push_back(token == "nan" ? std::numeric_limits<float>::quiet_NaN()
                                             : std::stof(token));
      }
    }
  }
  for (const auto& c : cells) {
    Polyline l;
    for (auto i : c) {
      l.points.push_back(points[i]);
      if (i < curvature.size())
        l.curvature.push_back(curvature[i]);
    }
    if (!c.empty()) {
      if (c[0] < family.size())
        l.family = family[c[0]];
      if (c[0] < ids.size())
        l.id = ids[c[0]];
    }
    lines.push_back(std::move(l));
  }
  return true;
}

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
