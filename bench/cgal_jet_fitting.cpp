/// \file cgal_jet_fitting.cpp
/// \brief The CGAL jet-fitting peer (see cgal_jet_fitting.h).
#include "cgal_jet_fitting.h"

#include <CGAL/Monge_via_jet_fitting.h>
#include <CGAL/Simple_cartesian.h>

#include <pcl/kdtree/kdtree_flann.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <vector>

namespace locus_bench {

namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using MongeFit = CGAL::Monge_via_jet_fitting<Kernel>;
} // namespace

MethodOutput
runCgalJetFitting(const BenchCloud& c, int degree, int k, int threads)
{
  MethodOutput out;
  const std::size_t n = c.cloud->size();
  locus::synth::CurvatureEstimate invalid;
  invalid.k1 = invalid.k2 = kNaN;
  invalid.d1 = Eigen::Vector3d::Constant(kNaN);
  out.estimate.assign(n, invalid);
  const std::size_t needed = static_cast<std::size_t>((degree + 1) * (degree + 2) / 2);

  const auto start = std::chrono::steady_clock::now();
  pcl::KdTreeFLANN<pcl::PointNormal> tree;
  tree.setInputCloud(c.cloud);
#pragma omp parallel num_threads(threads)
  {
    MongeFit fit;
    pcl::Indices nn;
    std::vector<float> d2;
    std::vector<Kernel::Point_3> pts;
#pragma omp for schedule(dynamic, 256)
    for (long i = 0; i < static_cast<long>(n); ++i) {
      const pcl::PointNormal& p = (*c.cloud)[static_cast<std::size_t>(i)];
      if (tree.nearestKSearch(p, k, nn, d2) < static_cast<int>(needed))
        continue;
      pts.clear();
      pts.emplace_back(p.x, p.y, p.z); // the fitting origin
      for (const auto j : nn) {
        if (j == static_cast<pcl::index_t>(i))
          continue;
        const pcl::PointNormal& q = (*c.cloud)[static_cast<std::size_t>(j)];
        pts.emplace_back(q.x, q.y, q.z);
      }
      if (pts.size() < needed)
        continue;
      try {
        MongeFit::Monge_form form = fit(pts.begin(), pts.end(), degree, 2);
        form.comply_wrt_given_normal(
            Kernel::Vector_3(-p.normal_x, -p.normal_y, -p.normal_z));
        const Kernel::Vector_3 d1 = form.maximal_principal_direction();
        locus::synth::CurvatureEstimate e;
        e.k1 = form.principal_curvatures(0);
        e.k2 = form.principal_curvatures(1);
        e.d1 = Eigen::Vector3d(d1.x(), d1.y(), d1.z());
        out.estimate[static_cast<std::size_t>(i)] = e;
      } catch (const std::exception&) {
        // degenerate neighbourhood: no estimate
      }
    }
  }
  out.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.threads = threads;
  return out;
}

} // namespace locus_bench
