/// \file cgal_smoothing.cpp
/// \brief The CGAL smoothing peers (see cgal_smoothing.h).
#include "cgal_smoothing.h"

#include <CGAL/Simple_cartesian.h>
#include <CGAL/bilateral_smooth_point_set.h>
#include <CGAL/jet_smooth_point_set.h>
#include <CGAL/property_map.h>
#include <CGAL/tags.h>
#include <CGAL/version_macros.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/info.h>
#endif

#include <cmath>
#include <exception>
#include <utility>

namespace locus_bench {

namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using PointWithNormal = std::pair<Point, Vector>;
#ifdef CGAL_LINKED_WITH_TBB
using Concurrency = CGAL::Parallel_tag;
#else
using Concurrency = CGAL::Sequential_tag;
#endif
} // namespace

bool
cgalJetSmooth(std::vector<Eigen::Vector3d>& points, int k, int degree_fitting)
{
  if (k < 2 || points.size() < static_cast<std::size_t>(k))
    return false;
  std::vector<Point> pts;
  pts.reserve(points.size());
  for (const auto& p : points)
    pts.emplace_back(p.x(), p.y(), p.z());
  try {
    CGAL::jet_smooth_point_set<Concurrency>(
        pts,
        static_cast<unsigned int>(k),
        CGAL::parameters::degree_fitting(static_cast<unsigned int>(degree_fitting))
            .degree_monge(2u));
  } catch (const std::exception&) {
    return false;
  }
  for (std::size_t i = 0; i < pts.size(); ++i)
    points[i] = Eigen::Vector3d(pts[i].x(), pts[i].y(), pts[i].z());
  return true;
}

bool
cgalBilateralSmooth(std::vector<Eigen::Vector3d>& points,
                    std::vector<Eigen::Vector3d>& normals,
                    int k,
                    double sharpness_angle_deg,
                    int iterations)
{
  if (k < 2 || points.size() != normals.size() ||
      points.size() < static_cast<std::size_t>(k))
    return false;
  std::vector<PointWithNormal> pwn;
  pwn.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d n = normals[i].normalized();
    pwn.emplace_back(Point(points[i].x(), points[i].y(), points[i].z()),
                     Vector(n.x(), n.y(), n.z()));
  }
  bool ok = true;
  try {
    for (int it = 0; it < iterations && ok; ++it) {
      const double moved = CGAL::bilateral_smooth_point_set<Concurrency>(
          pwn,
          static_cast<unsigned int>(k),
          CGAL::parameters::point_map(
              CGAL::First_of_pair_property_map<PointWithNormal>())
              .normal_map(CGAL::Second_of_pair_property_map<PointWithNormal>())
              .sharpness_angle(sharpness_angle_deg));
      ok = std::isfinite(moved);
    }
  } catch (const std::exception&) {
    ok = false;
  }
  for (std::size_t i = 0; i < pwn.size(); ++i) {
    const Point& p = pwn[i].first;
    const Vector& n = pwn[i].second;
    points[i] = Eigen::Vector3d(p.x(), p.y(), p.z());
    normals[i] = Eigen::Vector3d(n.x(), n.y(), n.z());
  }
  return ok;
}

std::string
cgalDescription()
{
  const std::string version = "CGAL " CGAL_VERSION_STR ", ";
#ifdef CGAL_LINKED_WITH_TBB
  return version + "CGAL::Parallel_tag (TBB, " +
         std::to_string(tbb::info::default_concurrency()) + " threads)";
#else
  return version + "CGAL::Sequential_tag (one thread)";
#endif
}

} // namespace locus_bench
