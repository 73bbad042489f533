// Determinism (issue 27, docs/reliability.md): every stage, the surface
// stages included, gives the same bits for 1, 2 and 5 threads (more than
// this machine's cores) and on a repeated run, on a noisy torus with
// outliers: every output compared byte for byte.
#include <locus/features/curvature_model_estimation.h>
#include <locus/features/normal_orientation.h>
#include <locus/features/principal_direction_field.h>
#include <locus/filters/irls_outlier_removal.h>
#include <locus/filters/normal_driven_denoising.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/curvature_quad_mesher.h>
#include <locus/surface/pipeline.h>
#include <locus/surface/surface_cells.h>

#include <pcl/PolygonMesh.h>

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "locus_test_support.h"

using namespace locus_test;

namespace {

/// Appends the bytes of `n` values of `data` to a fingerprint.
template <typename T>
void
append(std::string& out, const T* data, std::size_t n)
{
  out.append(reinterpret_cast<const char*>(data), n * sizeof(T));
}

void
appendCloud(std::string& out, const Cloud& c)
{
  append(out, c.points.data(), c.size());
}

void
appendModel(std::string& out, const locus::CurvatureModel& m)
{
  for (std::size_t i = 0; i < m.size(); ++i) {
    const locus::CurvatureRecord& r = m[i];
    const float v[] = {r.k1,
                       r.k2,
                       r.d1.x(),
                       r.d1.y(),
                       r.d1.z(),
                       r.d2.x(),
                       r.d2.y(),
                       r.d2.z(),
                       r.corrected_normal.x(),
                       r.corrected_normal.y(),
                       r.corrected_normal.z(),
                       r.confidence,
                       r.sigma,
                       r.h};
    append(out, v, sizeof(v) / sizeof(v[0]));
    append(out, &r.flags, 1);
  }
  append(out, m.umbilicRegions().data(), m.umbilicRegions().size());
}

void
appendLines(std::string& out, const locus::CurvatureLines& lines)
{
  for (const auto& line : lines.lines) {
    append(out, &line.family, 1);
    for (const auto& s : line.samples) {
      append(out, s.position.data(), 3);
      append(out, s.direction.data(), 3);
      append(out, &s.k_along, 1);
    }
  }
}

/// One stage's whole output as bytes, at a thread count.
using Stage = std::function<std::string(const Cloud::Ptr&, unsigned)>;

std::vector<std::pair<std::string, Stage>>
stages()
{
  return {
      {"normals",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::OrientedNormalsOptions o;
         o.threads = t;
         Cloud out;
         EXPECT_TRUE(locus::estimateOrientedNormals(*in, out, o));
         std::string s;
         appendCloud(s, out);
         return s;
       }},
      {"curvature",
       [](const Cloud::Ptr& in, unsigned t) {
         CurvatureEstimator est(t);
         const auto out = estimate(in, est);
         EXPECT_TRUE(est.getReport().success);
         std::string s;
         append(s, out.points.data(), out.size());
         return s;
       }},
      {"curvature_per_point_scale",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::RobustCurvatureOptions o;
         o.select_scale = true;
         const auto r = locus::estimateCurvatureModel(in, o, t);
         EXPECT_TRUE(r.model) << r.message;
         std::string s;
         if (r.model)
           appendModel(s, *r.model);
         return s;
       }},
      {"outliers",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::IRLSOutlierRemoval<pcl::PointNormal> f(true);
         f.setNumberOfThreads(t);
         f.setInputCloud(in);
         pcl::Indices kept;
         f.filter(kept);
         EXPECT_TRUE(f.getReport().success);
         std::string s;
         append(s, kept.data(), kept.size());
         append(s, f.getRemovedIndices()->data(), f.getRemovedIndices()->size());
         return s;
       }},
      {"denoising",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::NormalDrivenDenoising<pcl::PointNormal> d(t);
         d.setInputCloud(in);
         Cloud out;
         d.filter(out);
         EXPECT_TRUE(d.getReport().success);
         std::string s;
         appendCloud(s, out);
         return s;
       }},
      {"field_smoothed",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::PrincipalDirectionField<pcl::PointNormal> f(t); // smoothing on
         f.setInputCloud(in);
         locus::CurvatureModel m;
         EXPECT_TRUE(f.compute(m));
         std::string s;
         appendModel(s, m);
         for (const auto& sing : f.getSingularities())
           append(s, &sing.index, 1);
         return s;
       }},
      {"cells",
       [](const Cloud::Ptr& in, unsigned t) {
         const auto model = modelOf(in, t);
         locus::SurfaceCells cells(t);
         EXPECT_TRUE(cells.compute(*in, *model));
         std::string s;
         for (std::size_t i = 0; i < cells.size(); ++i) {
           const auto n = cells.neighbours(i);
           append(s, n.begin(), n.size());
           append(s, cells.site(i).data(), 3);
         }
         return s;
       }},
      {"tracer",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::CurvatureLineTracer<pcl::PointNormal> tracer;
         tracer.setNumberOfThreads(t);
         tracer.setInputCloud(in);
         locus::CurvatureLines lines;
         EXPECT_TRUE(tracer.traceNetwork(lines));
         std::string s;
         appendLines(s, lines);
         return s;
       }},
      {"mesher",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::CurvatureQuadMesher<pcl::PointNormal> mesher(t);
         mesher.setInputCloud(in);
         pcl::PolygonMesh mesh;
         mesher.reconstruct(mesh);
         EXPECT_TRUE(mesher.getReport().success);
         std::string s;
         append(s, mesh.cloud.data.data(), mesh.cloud.data.size());
         for (const auto& f : mesh.polygons)
           append(s, f.vertices.data(), f.vertices.size());
         return s;
       }},
      {"pipeline",
       [](const Cloud::Ptr& in, unsigned t) {
         locus::Pipeline p(t);
         locus::PipelineResult out;
         EXPECT_TRUE(p.run(in, out)) << p.getReport().message;
         std::string s;
         if (out.cloud) {
           appendCloud(s, *out.cloud);
           append(s, out.survivors.data(), out.survivors.size());
           appendModel(s, *out.model);
         }
         return s;
       }},
  };
}

} // namespace

class Determinism : public ::testing::TestWithParam<std::string>
{
};

TEST_P(Determinism, SameBitsForOneTwoAndFiveThreadsAndOnARepeat)
{
  // A noisy torus with 3% outliers: every branch of every stage runs.
  const auto cloud = toPcl(makeSynth("torus", 4000, 0.5, false, 0.03));
  for (const auto& [name, run] : stages()) {
    if (name != GetParam())
      continue;
    const std::string one = run(cloud, 1);
    ASSERT_FALSE(one.empty());
    EXPECT_TRUE(one == run(cloud, 1)) << name << ": a repeated run differs";
    EXPECT_TRUE(one == run(cloud, 2)) << name << ": 2 threads differ from 1";
    EXPECT_TRUE(one == run(cloud, 5)) << name << ": 5 threads differ from 1";
  }
}

INSTANTIATE_TEST_SUITE_P(Stages,
                         Determinism,
                         ::testing::ValuesIn([] {
                           std::vector<std::string> names;
                           for (const auto& s : stages())
                             names.push_back(s.first);
                           return names;
                         }()),
                         [](const auto& info) { return info.param; });
