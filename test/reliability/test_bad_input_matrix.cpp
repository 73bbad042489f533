// The bad-input matrix over every class (issue 27, docs/reliability.md): each
// case of bad or awkward input through each stage, with a defined outcome.
// A stage either refuses (success false, a one-line message, no output that
// looks valid) or returns a result that keeps its contract (sizes, input
// order, NaN and flags where nothing was estimated, finite where something
// was); where the right answer is known (a plane, a sphere far from the
// origin or a millionth of a unit wide, duplicates, a hundredfold density
// change, NaN holes) the curvature is checked against it.
#include <locus/common/spacing.h>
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
#include <pcl/common/io.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "locus_test_support.h"

using namespace locus_test;

namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr float kInff = std::numeric_limits<float>::infinity();

// ---- The cases -------------------------------------------------------------

/// What a case must give at the stages that estimate something.
enum class Expect
{
  Refused,  ///< every stage refuses
  Either,   ///< a refusal or a result that keeps the contract
  Succeeds, ///< the curvature stages succeed (and the check below holds)
};

struct Case
{
  std::string name;
  std::function<Cloud::Ptr()> make;
  Expect expect;
  /// For Succeeds: the true |k1| and |k2| of the surface (a plane: 0), and
  /// its spacing, for the median curvature check; negative: no check.
  double true_k{-1.0};
};

Cloud::Ptr
sphere(std::size_t n,
       double radius = 1.0,
       Eigen::Vector3d centre = Eigen::Vector3d::Zero())
{
  auto cloud = toPcl(makeSynth("sphere", n, 0.0, true));
  for (auto& p : cloud->points)
    p.getVector3fMap() =
        (radius * p.getVector3fMap().cast<double>() + centre).cast<float>();
  return cloud;
}

Cloud::Ptr
plane(int side, double step)
{
  auto cloud = std::make_shared<Cloud>();
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j) {
      pcl::PointNormal p;
      p.getVector3fMap() =
          Eigen::Vector3f(float(step * (i + 0.3 * (j % 2))), float(step * j), 0.f);
      p.getNormalVector3fMap() = Eigen::Vector3f::UnitZ();
      p.curvature = 0.f;
      cloud->push_back(p);
    }
  return cloud;
}

std::vector<Case>
cases()
{
  std::vector<Case> c;
  c.push_back({"empty", [] { return std::make_shared<Cloud>(); }, Expect::Refused});
  c.push_back({"one_point",
               [] {
                 auto s = sphere(400);
                 s->resize(1);
                 return s;
               },
               Expect::Either});
  c.push_back({"all_identical",
               [] {
                 auto s = sphere(400);
                 for (auto& p : s->points)
                   p = (*s)[0];
                 return s;
               },
               Expect::Either});
  c.push_back({"duplicates",
               [] {
                 auto s = sphere(2000);
                 const Cloud copy = *s;
                 *s += copy;
                 return s;
               },
               Expect::Succeeds,
               1.0});
  c.push_back({"collinear",
               [] {
                 auto s = std::make_shared<Cloud>();
                 for (int i = 0; i < 300; ++i) {
                   pcl::PointNormal p;
                   p.getVector3fMap() = Eigen::Vector3f(0.01f * i, 0.f, 0.f);
                   p.getNormalVector3fMap() = Eigen::Vector3f::UnitZ();
                   s->push_back(p);
                 }
                 return s;
               },
               Expect::Either});
  c.push_back({"coplanar", [] { return plane(40, 0.05); }, Expect::Succeeds, 0.0});
  c.push_back({"nan_and_inf_coordinates",
               [] {
                 auto s = sphere(2000);
                 for (std::size_t i = 0; i < s->size(); i += 20)
                   (*s)[i].getVector3fMap()[i % 3] = (i % 40 == 0) ? kNaNf : kInff;
                 s->is_dense = false;
                 return s;
               },
               Expect::Succeeds,
               1.0});
  c.push_back({"zero_and_non_unit_normals",
               [] {
                 auto s = sphere(2000);
                 for (std::size_t i = 0; i < s->size(); i += 10)
                   (*s)[i].getNormalVector3fMap() *= (i % 20 == 0) ? 0.f : 3.f;
                 return s;
               },
               Expect::Succeeds,
               1.0});
  // Normals flipped at random: refused by every stage that differentiates
  // them, with a message that says to orient them (the test checks it).
  c.push_back({"inconsistent_normals",
               [] {
                 auto s = sphere(2000);
                 std::mt19937 rng(5);
                 for (auto& p : s->points)
                   if (rng() % 2)
                     p.getNormalVector3fMap() *= -1.f;
                 return s;
               },
               Expect::Either});
  // Far from the origin: a sphere of radius 1000 at 1e6 (float keeps 1/16).
  c.push_back({"far_from_origin",
               [] { return sphere(2000, 1000.0, Eigen::Vector3d(1e6, -1e6, 1e6)); },
               Expect::Succeeds,
               1e-3});
  c.push_back({"tiny_scale", [] { return sphere(2000, 1e-6); }, Expect::Succeeds, 1e6});
  c.push_back({"density_varies_100x",
               [] {
                 // The upper cap 100 times denser than the rest of the sphere.
                 auto s = sphere(1500);
                 const auto dense = sphere(30000);
                 auto out = std::make_shared<Cloud>();
                 for (const auto& p : s->points)
                   if (p.z < 0.8f)
                     out->push_back(p);
                 for (std::size_t i = 0; i < dense->size(); ++i)
                   if ((*dense)[i].z >= 0.8f && i % 2 == 0)
                     out->push_back((*dense)[i]);
                 return out;
               },
               Expect::Succeeds,
               1.0});
  c.push_back({"organized_with_nan_holes",
               [] {
                 auto s = plane(40, 0.05);
                 for (int i = 0; i < 40; ++i)
                   for (int j = 0; j < 40; ++j)
                     if ((i - 20) * (i - 20) + (j - 12) * (j - 12) < 16 ||
                         (i * 7 + j) % 23 == 0)
                       (*s)[std::size_t(i * 40 + j)].getVector3fMap().setConstant(
                           kNaNf);
                 s->width = 40;
                 s->height = 40;
                 s->is_dense = false;
                 return s;
               },
               Expect::Succeeds,
               0.0});
  return c;
}

// ---- The stages --------------------------------------------------------------

/// What one stage did with one case.
struct Outcome
{
  bool ok{false};
  std::string message;   ///< the stage's own message when it refused
  std::string violation; ///< a broken contract (the test fails on it)
};

bool
finite(const pcl::PointNormal& p)
{
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
}

bool
validNormal(const pcl::PointNormal& p)
{
  const float n = p.getNormalVector3fMap().norm();
  return std::isfinite(n) && n > 0.f;
}

/// The refusal's contract: a one-line message.
void
checkRefusal(Outcome& o)
{
  if (!o.ok && (o.message.empty() || o.message.find('\n') != std::string::npos))
    o.violation += "refused without a one-line message [" + o.message + "]; ";
}

Outcome
runNormals(const Cloud::Ptr& in)
{
  Outcome o;
  Cloud out;
  o.ok = locus::estimateOrientedNormals(*in, out, locus::OrientedNormalsOptions{});
  o.message = o.ok ? "" : "estimateOrientedNormals refused";
  if (!o.ok)
    return o;
  if (out.size() != in->size())
    o.violation += "size changed; ";
  bool dense = true;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto n = out[i].getNormalVector3fMap();
    const bool has = n.allFinite();
    dense = dense && has;
    if (has && std::abs(n.norm() - 1.f) > 1e-3f)
      o.violation += "non-unit normal; ";
    if (!finite((*in)[i]) && has)
      o.violation += "normal at a non-finite point; ";
    if (out[i].getVector3fMap() != (*in)[i].getVector3fMap() && finite((*in)[i]))
      o.violation += "moved a point; ";
  }
  if (out.is_dense && !dense)
    o.violation += "is_dense with NaN normals; ";
  return o;
}

Outcome
runCurvature(const Cloud::Ptr& in, pcl::PointCloud<locus::PointCurvature>& out)
{
  Outcome o;
  CurvatureEstimator est(2);
  est.setInputCloud(in);
  est.setInputNormals(in);
  est.compute(out);
  o.ok = est.getReport().success;
  o.message = est.getReport().message;
  checkRefusal(o);
  if (!o.ok) {
    // Refused: nothing, or every record NaN and flagged (PCL's convention).
    for (const auto& r : out.points)
      if (!(r.flags & locus::FLAG_NOT_ESTIMATED) || std::isfinite(r.k1))
        return o.violation += "refused but left an estimate; ", o;
    if (!out.empty() && out.is_dense)
      o.violation += "refused but is_dense; ";
    return o;
  }
  if (out.size() != in->size() || out.width != in->width || out.height != in->height)
    o.violation += "size or layout changed; ";
  bool dense = true;
  for (std::size_t i = 0; i < out.size() && i < in->size(); ++i) {
    const auto& r = out[i];
    const bool estimated = !(r.flags & locus::FLAG_NOT_ESTIMATED);
    const bool values = std::isfinite(r.k1) && std::isfinite(r.k2);
    dense = dense && estimated;
    if (estimated != values)
      o.violation += "flags and values disagree; ";
    if (estimated && !(finite((*in)[i]) && validNormal((*in)[i])))
      o.violation += "estimated at an invalid input point; ";
  }
  if (out.is_dense && !dense)
    o.violation += "is_dense with points not estimated; ";
  return o;
}

Outcome
runOutliers(const Cloud::Ptr& in)
{
  Outcome o;
  locus::IRLSOutlierRemoval<pcl::PointNormal> filter(true);
  filter.setInputCloud(in);
  pcl::Indices kept;
  filter.filter(kept);
  o.ok = filter.getReport().success;
  o.message = filter.getReport().message;
  checkRefusal(o);
  if (!o.ok)
    return o;
  const auto removed = filter.getRemovedIndices();
  std::vector<int> seen(in->size(), 0);
  for (const auto i : kept)
    ++seen[std::size_t(i)];
  for (const auto i : *removed)
    ++seen[std::size_t(i)];
  if (std::any_of(seen.begin(), seen.end(), [](int s) { return s != 1; }))
    o.violation += "kept and removed do not partition the input; ";
  if (!std::is_sorted(kept.begin(), kept.end()))
    o.violation += "kept not in input order; ";
  for (const auto i : kept)
    if (!finite((*in)[std::size_t(i)]))
      o.violation += "kept a non-finite point; ";
  return o;
}

Outcome
runDenoising(const Cloud::Ptr& in)
{
  Outcome o;
  locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
  denoise.setInputCloud(in);
  Cloud out;
  denoise.filter(out);
  o.ok = denoise.getReport().success;
  o.message = denoise.getReport().message;
  checkRefusal(o);
  if (!o.ok)
    return o;
  if (out.size() != in->size())
    return o.violation += "size changed; ", o;
  Eigen::AlignedBox3f box;
  for (const auto& p : in->points)
    if (finite(p))
      box.extend(p.getVector3fMap());
  const float reach = 0.5f * box.diagonal().norm() + 1e-30f;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!finite((*in)[i])) {
      if (finite(out[i]))
        o.violation += "a non-finite point became finite; ";
      continue;
    }
    if (!finite(out[i]))
      o.violation += "a finite point became non-finite; ";
    else if ((out[i].getVector3fMap() - (*in)[i].getVector3fMap()).norm() > reach)
      o.violation += "a point moved beyond the cloud's size; ";
  }
  return o;
}

/// The curvature model every later stage takes (null when it is refused).
locus::CurvatureModel::ConstPtr
modelFor(const Cloud::Ptr& in)
{
  return locus::estimateCurvatureModel(in, locus::RobustCurvatureOptions(), 2).model;
}

Outcome
runField(const Cloud::Ptr& in)
{
  Outcome o;
  locus::PrincipalDirectionField<pcl::PointNormal> field(2);
  field.setInputCloud(in);
  locus::CurvatureModel model;
  o.ok = field.compute(model);
  o.message = field.getReport().message;
  checkRefusal(o);
  if (!o.ok)
    return o;
  if (model.size() != in->size())
    o.violation += "model size; ";
  for (std::size_t i = 0; i < model.size(); ++i) {
    const auto& r = model[i];
    if (r.flags & locus::FLAG_NOT_ESTIMATED)
      continue;
    if (!r.d1.allFinite() || !r.d2.allFinite() || std::abs(r.d1.norm() - 1.f) > 1e-3f ||
        std::abs(r.d1.dot(r.d2)) > 1e-3f)
      o.violation += "a direction is not a unit frame; ";
  }
  return o;
}

Outcome
runCells(const Cloud::Ptr& in)
{
  Outcome o;
  const auto estimate =
      locus::estimateCurvatureModel(in, locus::RobustCurvatureOptions(), 2);
  if (!estimate.model)
    return o.message = estimate.message, o;
  const auto model = estimate.model;
  locus::SurfaceCells cells(2);
  o.ok = cells.compute(*in, *model);
  o.message = cells.getReport().message;
  checkRefusal(o);
  if (!o.ok)
    return o;
  if (cells.size() != in->size())
    o.violation += "cell count; ";
  for (std::uint32_t c = 0; c < cells.size(); ++c)
    for (const auto n : cells.neighbours(c))
      if (n >= cells.size() || n == c)
        o.violation += "a neighbour out of range; ";
  return o;
}

Outcome
runTracer(const Cloud::Ptr& in)
{
  Outcome o;
  locus::CurvatureLineTracer<pcl::PointNormal> tracer;
  tracer.setNumberOfThreads(2);
  tracer.setInputCloud(in);
  locus::CurvatureLines lines;
  o.ok = tracer.traceNetwork(lines);
  o.message = tracer.getReport().message;
  checkRefusal(o);
  if (!o.ok)
    return o;
  for (const auto& line : lines.lines) {
    if (line.family != 0 && line.family != 1)
      o.violation += "a family other than 0 or 1; ";
    for (const auto& s : line.samples)
      if (!s.position.allFinite())
        o.violation += "a non-finite sample; ";
  }
  return o;
}

Outcome
runMesher(const Cloud::Ptr& in)
{
  Outcome o;
  locus::CurvatureQuadMesher<pcl::PointNormal> mesher(2);
  mesher.setInputCloud(in);
  pcl::PolygonMesh mesh;
  mesher.reconstruct(mesh);
  o.ok = mesher.getReport().success;
  o.message = mesher.getReport().message;
  checkRefusal(o);
  if (!o.ok) {
    if (!mesh.polygons.empty())
      o.violation += "refused but left faces; ";
    return o;
  }
  const std::size_t n = std::size_t(mesh.cloud.width) * mesh.cloud.height;
  for (const auto& f : mesh.polygons) {
    if (f.vertices.size() < 3)
      o.violation += "a face of fewer than 3 vertices; ";
    for (const auto v : f.vertices)
      if (std::size_t(v) >= n)
        o.violation += "a face refers to a missing vertex; ";
  }
  return o;
}

Outcome
runPipeline(const Cloud::Ptr& in)
{
  Outcome o;
  locus::Pipeline pipeline(2);
  locus::PipelineResult out;
  o.ok = pipeline.run(in, out);
  o.message = pipeline.getReport().message;
  checkRefusal(o);
  if (!o.ok) {
    if (out.cloud)
      o.violation += "refused but left a cloud; ";
    return o;
  }
  if (!out.cloud || !out.model || out.cloud->size() != out.survivors.size() ||
      !out.model->matches(*out.cloud))
    o.violation += "result inconsistent; ";
  for (const auto& p : out.cloud->points)
    if (!finite(p))
      o.violation += "a non-finite survivor; ";
  return o;
}

/// The median relative curvature error over the estimated points (|k1| and
/// |k2| against `true_k`, in units of true_k, or of 1/h on a plane).
double
medianCurvatureError(const Cloud& in,
                     const pcl::PointCloud<locus::PointCurvature>& out,
                     double true_k)
{
  std::vector<double> e;
  const double unit = true_k > 0.0 ? true_k : 1.0 / locus::meanSpacing(in);
  for (const auto& r : out.points)
    if (!(r.flags & locus::FLAG_NOT_ESTIMATED) && !(r.flags & locus::FLAG_BOUNDARY)) {
      e.push_back(std::abs(std::abs(r.k1) - true_k) / unit);
      e.push_back(std::abs(std::abs(r.k2) - true_k) / unit);
    }
  if (e.empty())
    return std::numeric_limits<double>::infinity();
  std::nth_element(e.begin(), e.begin() + long(e.size() / 2), e.end());
  return e[e.size() / 2];
}

struct Stage
{
  std::string name;
  std::function<Outcome(const Cloud::Ptr&)> run;
  bool estimates;   ///< must succeed on the cases marked Succeeds
  bool empty_ok;    ///< an empty cloud gives an empty result (PCL's filters)
  bool own_normals; ///< estimates its own normals (ignores the input's)
};

std::vector<Stage>
stages()
{
  return {
      {"normals", runNormals, true, false, true},
      {"curvature",
       [](const Cloud::Ptr& in) {
         pcl::PointCloud<locus::PointCurvature> out;
         return runCurvature(in, out);
       },
       true,
       false,
       false},
      {"outliers", runOutliers, true, true, false},
      {"denoising", runDenoising, true, false, false},
      {"field", runField, true, false, false},
      {"cells", runCells, true, false, false},
      {"tracer", runTracer, false, false, false},
      {"mesher", runMesher, false, false, false},
      {"pipeline", runPipeline, false, false, false},
  };
}

} // namespace

class BadInputMatrix : public ::testing::TestWithParam<std::string>
{
};

TEST_P(BadInputMatrix, EveryStageHasADefinedOutcome)
{
  Case c;
  for (const auto& k : cases())
    if (k.name == GetParam())
      c = k;
  ASSERT_FALSE(c.name.empty());
  const auto cloud = c.make();
  const Cloud before = *cloud;
  for (const auto& stage : stages()) {
    SCOPED_TRACE(c.name + " x " + stage.name);
    const Outcome o = stage.run(cloud);
    if (std::getenv("LOCUS_MATRIX_TABLE")) // the table of docs/reliability.md
      std::printf("| %s | %s | %s |\n",
                  c.name.c_str(),
                  stage.name.c_str(),
                  o.ok ? "result" : ("refused: " + o.message).c_str());
    EXPECT_TRUE(o.violation.empty()) << o.violation;
    if (c.expect == Expect::Refused && !stage.empty_ok) {
      EXPECT_FALSE(o.ok);
    }
    if (c.expect == Expect::Succeeds && stage.estimates) {
      EXPECT_TRUE(o.ok) << o.message;
    }
    if (c.name == "inconsistent_normals" && !stage.own_normals) {
      EXPECT_FALSE(o.ok && stage.name != "denoising") << "accepted flipped normals";
      if (!o.ok) {
        EXPECT_NE(o.message.find("consistently oriented"), std::string::npos)
            << o.message;
      }
    }
    // The input is never touched.
    ASSERT_EQ(cloud->size(), before.size());
    if (!before.empty()) { // memcmp takes no null pointer, even for 0 bytes
      EXPECT_EQ(0,
                std::memcmp(cloud->points.data(),
                            before.points.data(),
                            before.size() * sizeof(pcl::PointNormal)));
    }
  }
  if (c.expect == Expect::Succeeds) {
    pcl::PointCloud<locus::PointCurvature> out;
    ASSERT_TRUE(runCurvature(cloud, out).ok);
    const double e = medianCurvatureError(*cloud, out, c.true_k);
    EXPECT_LT(e, c.true_k > 0.0 ? 0.05 : 0.01) << c.name;
  }
}

INSTANTIATE_TEST_SUITE_P(Cases,
                         BadInputMatrix,
                         ::testing::ValuesIn([] {
                           std::vector<std::string> names;
                           for (const auto& c : cases())
                             names.push_back(c.name);
                           return names;
                         }()),
                         [](const auto& info) { return info.param; });

// ---- setIndices: out of range, negative, repeated ------------------------------

TEST(BadInputIndices, OutOfRangeIsRefusedRepeatsAsDocumented)
{
  const auto cloud = sphere(1500);
  const int n = int(cloud->size());
  for (const pcl::Indices& bad :
       {pcl::Indices{0, 1, n}, pcl::Indices{-1, 2, 3}, pcl::Indices{5, n + 1000}}) {
    CurvatureEstimator est(2);
    est.setInputCloud(cloud);
    est.setInputNormals(cloud);
    est.setIndices(std::make_shared<pcl::Indices>(bad));
    pcl::PointCloud<locus::PointCurvature> out;
    est.compute(out);
    EXPECT_FALSE(est.getReport().success);
    EXPECT_NE(est.getReport().message.find("setIndices()"), std::string::npos)
        << est.getReport().message;
    EXPECT_TRUE(out.empty());

    locus::IRLSOutlierRemoval<pcl::PointNormal> filter(true);
    filter.setInputCloud(cloud);
    filter.setIndices(std::make_shared<pcl::Indices>(bad));
    pcl::Indices kept;
    filter.filter(kept);
    EXPECT_FALSE(filter.getReport().success);
    EXPECT_NE(filter.getReport().message.find("outside the cloud"), std::string::npos);
    EXPECT_TRUE(kept.empty());

    locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
    denoise.setInputCloud(cloud);
    denoise.setIndices(std::make_shared<pcl::Indices>(bad));
    Cloud moved;
    denoise.filter(moved);
    EXPECT_FALSE(denoise.getReport().success);
    EXPECT_NE(denoise.getReport().message.find("outside the cloud"), std::string::npos);
  }
  // Repeats: the feature gives one record per index (identical for the same
  // point); the outlier filter refuses them (its result partitions the
  // indices); the denoiser takes the indices as a set.
  const pcl::Indices repeated{7, 7, 100, 3, 100};
  CurvatureEstimator est(2);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.setIndices(std::make_shared<pcl::Indices>(repeated));
  pcl::PointCloud<locus::PointCurvature> out;
  est.compute(out);
  ASSERT_TRUE(est.getReport().success) << est.getReport().message;
  ASSERT_EQ(out.size(), repeated.size());
  EXPECT_EQ(0, std::memcmp(&out[0], &out[1], sizeof(locus::PointCurvature)));
  EXPECT_EQ(0, std::memcmp(&out[2], &out[4], sizeof(locus::PointCurvature)));
  EXPECT_NEAR(out[0].k1, 1.0, 0.05);

  locus::IRLSOutlierRemoval<pcl::PointNormal> filter;
  filter.setInputCloud(cloud);
  filter.setIndices(std::make_shared<pcl::Indices>(repeated));
  pcl::Indices kept;
  filter.filter(kept);
  EXPECT_FALSE(filter.getReport().success);
  EXPECT_NE(filter.getReport().message.find("given twice"), std::string::npos);

  pcl::Indices half, half_twice;
  for (int i = 0; i < n; i += 2) {
    half.push_back(i);
    half_twice.push_back(i);
    half_twice.push_back(i);
  }
  Cloud a, b;
  for (const auto* indices : {&half, &half_twice}) {
    locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
    denoise.setInputCloud(cloud);
    denoise.setIndices(std::make_shared<pcl::Indices>(*indices));
    denoise.filter(indices == &half ? a : b);
    EXPECT_TRUE(denoise.getReport().success) << denoise.getReport().message;
  }
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.points.data(), b.points.data(), a.size() * sizeof(a[0])));
}

// ---- A model of another cloud ------------------------------------------------

TEST(BadInputModel, AModelOfAnotherCloudIsRefusedEverywhere)
{
  const auto cloud = sphere(1500);
  const auto other = sphere(1500, 2.0); // same size, other points
  const auto model = modelFor(other);
  ASSERT_TRUE(model);
  locus::PrincipalDirectionField<pcl::PointNormal> field(2);
  field.setInputCloud(cloud);
  locus::CurvatureModel out;
  EXPECT_FALSE(field.setCurvatureModel(model) && field.compute(out));
  locus::SurfaceCells cells(2);
  EXPECT_FALSE(cells.compute(*cloud, *model));
  EXPECT_FALSE(cells.getReport().message.empty());
  locus::CurvatureLineTracer<pcl::PointNormal> tracer;
  tracer.setInputCloud(cloud);
  locus::CurvatureLines lines;
  EXPECT_FALSE(tracer.setCurvatureModel(model) && tracer.traceNetwork(lines));
  locus::CurvatureQuadMesher<pcl::PointNormal> mesher(2);
  mesher.setInputCloud(cloud);
  pcl::PolygonMesh mesh;
  if (mesher.setCurvatureModel(model)) {
    mesher.reconstruct(mesh);
    EXPECT_FALSE(mesher.getReport().success);
  }
  EXPECT_TRUE(mesh.polygons.empty());
  locus::IRLSOutlierRemoval<pcl::PointNormal> filter;
  filter.setInputCloud(cloud);
  pcl::Indices kept;
  if (filter.setCurvatureModel(model)) {
    filter.filter(kept);
    EXPECT_FALSE(filter.getReport().success);
  }
  locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
  denoise.setInputCloud(cloud);
  Cloud moved;
  if (denoise.setCurvatureModel(model)) {
    denoise.filter(moved);
    EXPECT_FALSE(denoise.getReport().success);
  }
}

// ---- Absurd options ----------------------------------------------------------

TEST(BadInputOptions, AbsurdValuesAreRefusedAndThreadsBeyondCoresAreHarmless)
{
  const auto cloud = sphere(1500);
  // Negative radius, zero iterations: refused with the option named.
  {
    locus::RobustCurvatureOptions o;
    o.region_factor = -3.0;
    CurvatureEstimator est(2);
    est.setOptions(o);
    EXPECT_TRUE(estimate(cloud, est).empty());
    EXPECT_TRUE(namesOption(est.getReport().message, "region_factor"));
    o = locus::RobustCurvatureOptions();
    o.max_iterations = 0;
    est.setOptions(o);
    EXPECT_TRUE(estimate(cloud, est).empty());
    EXPECT_TRUE(namesOption(est.getReport().message, "max_iterations"));
  }
  {
    locus::NormalDenoisingOptions o;
    o.outer_iterations = 0;
    locus::NormalDrivenDenoising<pcl::PointNormal> denoise(2);
    denoise.setOptions(o);
    denoise.setInputCloud(cloud);
    Cloud moved;
    denoise.filter(moved);
    EXPECT_FALSE(denoise.getReport().success);
    EXPECT_TRUE(namesOption(denoise.getReport().message, "outer_iterations"))
        << denoise.getReport().message;
  }
  // 64 threads on this machine: the same bits as one.
  const auto once = [&](unsigned threads) {
    CurvatureEstimator est(threads);
    return estimate(cloud, est);
  };
  const auto a = once(1), b = once(64);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.points.data(), b.points.data(), a.size() * sizeof(a[0])));
}
