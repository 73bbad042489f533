// Ground-truth files and the evaluation of estimates against them.
#include <locus/synth/ground_truth_io.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace locus::synth;

namespace {

struct Fixture
{
  fs::path dir;
  std::string gt_path;
  SynthCloud cloud;
  GroundTruth gt;
};

Fixture
makeFixture(const std::string& name, double outliers)
{
  Fixture f;
  f.dir = fs::temp_directory_path() / ("locus_gtio_" + name);
  fs::remove_all(f.dir);
  fs::create_directories(f.dir);
  f.gt_path = (f.dir / "gt.pcd").string();
  auto shape = makeShape("torus", {});
  GeneratorOptions o;
  o.points = 3000;
  o.noise = 0.25;
  o.outlier_fraction = outliers;
  o.normals = NormalMode::Exact;
  f.cloud = generate(*shape, o);
  std::string err;
  EXPECT_TRUE(writeGroundTruth(f.gt_path, f.cloud, &err)) << err;
  EXPECT_TRUE(readGroundTruth(f.gt_path, f.gt, &err)) << err;
  return f;
}

/// An estimate with k1 k2 d1 from the truth, d1 turned by `angle_deg` about
/// the normal and curvatures scaled by `scale`; keeps rows where keep[i].
locus::io::CloudData
makeEstimate(const GroundTruth& gt,
             double angle_deg,
             double scale,
             const std::vector<bool>& keep = {},
             bool with_index = false)
{
  locus::io::CloudData d;
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < gt.positions.size(); ++i)
    if (keep.empty() || keep[i])
      rows.push_back(i);
  locus::io::BlobBuilder b(rows.size());
  const int fk1 = b.addField("k1", pcl::PCLPointField::FLOAT32);
  const int fk2 = b.addField("k2", pcl::PCLPointField::FLOAT32);
  const int fx = b.addField("d1_x", pcl::PCLPointField::FLOAT32);
  const int fy = b.addField("d1_y", pcl::PCLPointField::FLOAT32);
  const int fz = b.addField("d1_z", pcl::PCLPointField::FLOAT32);
  const int fi = with_index ? b.addField("index", pcl::PCLPointField::UINT32) : -1;
  const double a = angle_deg * M_PI / 180.0;
  for (std::size_t j = 0; j < rows.size(); ++j) {
    const auto& t = gt.truth[rows[j]];
    pcl::PointNormal p;
    p.getVector3fMap() = gt.positions[rows[j]].cast<float>();
    d.cloud->push_back(p);
    if (!std::isfinite(t.k1))
      continue;
    const Eigen::Vector3d d1 = std::cos(a) * t.d1 + std::sin(a) * t.d2;
    b.set(j, fk1, scale * t.k1);
    b.set(j, fk2, scale * t.k2);
    b.set(j, fx, d1.x());
    b.set(j, fy, d1.y());
    b.set(j, fz, d1.z());
    if (fi >= 0)
      b.set(j, fi, static_cast<double>(rows[j]));
  }
  d.extra = b.release();
  return d;
}

} // namespace

TEST(GroundTruthIo, RoundTripAndSidecar)
{
  auto f = makeFixture("roundtrip", 0.05);
  ASSERT_EQ(f.gt.positions.size(), f.cloud.points.size());
  ASSERT_TRUE(f.gt.shape);
  EXPECT_EQ(f.gt.shape->name(), "torus");
  EXPECT_NEAR(f.gt.spacing, f.cloud.spacing, 1e-12);
  EXPECT_NEAR(f.gt.noise_sigma, f.cloud.noise_sigma, 1e-12);
  std::size_t outliers = 0;
  for (std::size_t i = 0; i < f.gt.positions.size(); ++i) {
    EXPECT_EQ(f.gt.outlier[i], f.cloud.points[i].outlier);
    outliers += f.gt.outlier[i];
    if (!f.gt.outlier[i]) {
      EXPECT_NEAR(f.gt.truth[i].k1, f.cloud.points[i].truth.k1, 1e-5);
    }
  }
  EXPECT_EQ(outliers, 150u);
  // Without the sidecar the file is not a ground truth.
  fs::remove(f.gt_path + ".json");
  GroundTruth gt;
  std::string err;
  EXPECT_FALSE(readGroundTruth(f.gt_path, gt, &err));
  EXPECT_NE(err.find("sidecar"), std::string::npos) << err;
}

TEST(GroundTruthIo, PerfectEstimateScoresZero)
{
  auto f = makeFixture("perfect", 0.0);
  Evaluation ev;
  std::string err;
  const auto est = makeEstimate(f.gt, 0.0, 1.0);
  ASSERT_TRUE(evaluate(f.gt, est, nullptr, ev, &err)) << err;
  ASSERT_TRUE(ev.has_curvature);
  EXPECT_NEAR(ev.curvature.rel_rms, 0.0, 1e-6);
  EXPECT_NEAR(ev.curvature.d1_error_deg, 0.0, 0.05);
  EXPECT_DOUBLE_EQ(ev.curvature.valid_fraction, 1.0);
  EXPECT_FALSE(ev.has_outliers);
  EXPECT_EQ(ev.matching, "order");
}

TEST(GroundTruthIo, PerturbedEstimateScoresItsPerturbation)
{
  auto f = makeFixture("perturbed", 0.0);
  Evaluation ev;
  std::string err;
  ASSERT_TRUE(evaluate(f.gt, makeEstimate(f.gt, 10.0, 1.0), nullptr, ev, &err)) << err;
  EXPECT_NEAR(ev.curvature.d1_error_deg, 10.0, 0.05);
  ASSERT_TRUE(evaluate(f.gt, makeEstimate(f.gt, 0.0, 1.2), nullptr, ev, &err)) << err;
  EXPECT_NEAR(ev.curvature.rel_rms, 0.2, 1e-5);
}

TEST(GroundTruthIo, RemovedIndicesAndIndexFieldScoreOutliers)
{
  auto f = makeFixture("outliers", 0.05);
  const std::size_t n = f.gt.positions.size();
  // Remove exactly the outliers, plus one inlier.
  std::vector<bool> keep(n, true);
  std::vector<std::uint32_t> removed;
  std::size_t extra_inlier = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (f.gt.outlier[i] || (extra_inlier == n && !f.gt.outlier[i])) {
      if (!f.gt.outlier[i])
        extra_inlier = i;
      keep[i] = false;
      removed.push_back(static_cast<std::uint32_t>(i));
    }
  }
  const std::string idx_path = (f.dir / "removed.txt").string();
  {
    std::ofstream out(idx_path);
    out << "# removed\n";
    for (auto i : removed)
      out << i << "\n";
  }
  std::vector<std::uint32_t> read_back;
  std::string err;
  ASSERT_TRUE(readIndexFile(idx_path, read_back, &err)) << err;
  EXPECT_EQ(read_back, removed);
  for (bool with_index : {false, true}) {
    const auto est = makeEstimate(f.gt, 0.0, 1.0, keep, with_index);
    Evaluation ev;
    ASSERT_TRUE(evaluate(f.gt, est, with_index ? nullptr : &read_back, ev, &err))
        << err;
    EXPECT_EQ(ev.matching, with_index ? "index field" : "removed indices");
    ASSERT_TRUE(ev.has_outliers);
    EXPECT_EQ(ev.outliers.false_positives, 1u);
    EXPECT_EQ(ev.outliers.false_negatives, 0u);
    EXPECT_NEAR(ev.outliers.recall, 1.0, 1e-12);
    EXPECT_LT(ev.outliers.precision, 1.0);
    EXPECT_GT(ev.outliers.ignored, 0u); // some uniform outliers land near the torus
    EXPECT_NEAR(ev.curvature.rel_rms, 0.0, 1e-6);
  }
  // Mismatched sizes are an error, not a silent misalignment.
  const auto est = makeEstimate(f.gt, 0.0, 1.0, keep, false);
  Evaluation ev;
  EXPECT_FALSE(evaluate(f.gt, est, nullptr, ev, &err));
  EXPECT_NE(err.find("--removed-indices"), std::string::npos) << err;
  std::vector<std::uint32_t> bad = {static_cast<std::uint32_t>(n + 5)};
  EXPECT_FALSE(evaluate(f.gt, est, &bad, ev, &err));
  std::ofstream(f.dir / "bad.txt") << "1\nx\n";
  EXPECT_FALSE(readIndexFile((f.dir / "bad.txt").string(), read_back, &err));
  EXPECT_NE(err.find("bad.txt:2"), std::string::npos) << err;
}

TEST(GroundTruthIo, PositionsReduction)
{
  auto f = makeFixture("positions", 0.0);
  // Moving every point onto its clean sample removes all the noise.
  locus::io::CloudData est;
  for (std::size_t i = 0; i < f.gt.positions.size(); ++i) {
    pcl::PointNormal p;
    p.getVector3fMap() = f.gt.truth[i].position.cast<float>();
    est.cloud->push_back(p);
  }
  Evaluation ev;
  std::string err;
  ASSERT_TRUE(evaluate(f.gt, est, nullptr, ev, &err)) << err;
  ASSERT_TRUE(ev.has_positions);
  EXPECT_NEAR(ev.rms_before, f.cloud.noise_sigma, 0.1 * f.cloud.noise_sigma);
  EXPECT_LT(ev.rms_after, 1e-6);
  EXPECT_GT(ev.reduction, 0.99);
}
