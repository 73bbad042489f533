// Pipeline: the default chain on a raw cloud (outliers removed, points moved,
// a field whose model matches the output), normals estimated when missing,
// each step switchable, bad input and cancellation.
#include <locus/surface/pipeline.h>

#include <gtest/gtest.h>

#include "locus_test_support.h"

using namespace locus_test;

TEST(Pipeline, RunsTheChainOnARawCloud)
{
  const auto s = makeSynth("torus", 6000, 0.5, false, 0.05);
  const auto cloud = toPcl(s);
  locus::Pipeline pipeline(2);
  locus::PipelineResult out;
  ASSERT_TRUE(pipeline.run(cloud, out)) << pipeline.getReport().message;
  const auto& r = pipeline.getReport();
  EXPECT_TRUE(r.success);
  EXPECT_FALSE(r.normals_estimated);
  EXPECT_GT(r.outliers_removed, 200u); // 300 uniform outliers, some on the surface
  ASSERT_TRUE(out.cloud && out.model);
  EXPECT_EQ(out.cloud->size(), out.survivors.size());
  EXPECT_EQ(r.output_points, out.cloud->size());
  EXPECT_TRUE(out.model->matches(*out.cloud));
  EXPECT_EQ(out.model->umbilicRegions().size(), out.model->size()); // labels set
  EXPECT_GT(r.denoising_seconds, 0.0);
  // The survivors are input indices in order, and denoising moved them.
  std::size_t moved = 0;
  for (std::size_t k = 0; k < out.survivors.size(); ++k) {
    if (k > 0) {
      EXPECT_LT(out.survivors[k - 1], out.survivors[k]);
    }
    moved += ((*out.cloud)[k].getVector3fMap() -
              (*cloud)[static_cast<std::size_t>(out.survivors[k])].getVector3fMap())
                 .norm() > 0.f;
  }
  EXPECT_GT(moved, out.survivors.size() / 2);
}

TEST(Pipeline, StepsSwitchOffAndNormalsWhenMissing)
{
  const auto s = makeSynth("sphere", 3000, 0.25, true);
  auto cloud = toPcl(s);
  for (auto& p : cloud->points)
    p.getNormalVector3fMap().setZero();
  locus::Pipeline pipeline(2);
  pipeline.setRemoveOutliers(false);
  pipeline.setDenoise(false);
  locus::PipelineResult out;
  ASSERT_TRUE(pipeline.run(cloud, out)) << pipeline.getReport().message;
  EXPECT_TRUE(pipeline.getReport().normals_estimated);
  ASSERT_EQ(out.cloud->size(), cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    ASSERT_EQ((*out.cloud)[i].getVector3fMap(), (*cloud)[i].getVector3fMap());
    EXPECT_NEAR((*out.cloud)[i].getNormalVector3fMap().norm(), 1.f, 1e-3f);
  }
  EXPECT_EQ(pipeline.getReport().outliers_removed, 0u);
  EXPECT_EQ(pipeline.getReport().denoising_seconds, 0.0);
}

TEST(Pipeline, BadInputAndCancellation)
{
  locus::Pipeline pipeline(1);
  locus::PipelineResult out;
  EXPECT_FALSE(pipeline.run(nullptr, out));
  EXPECT_FALSE(pipeline.run(std::make_shared<Cloud>(), out));
  EXPECT_NE(pipeline.getReport().message.find("input"), std::string::npos);
  EXPECT_FALSE(out.cloud);
  // A bad nested option is named.
  locus::PipelineOptions o;
  o.direction_options.smoothing = 1.0;
  pipeline.setOptions(o);
  const auto cloud = toPcl(makeSynth("sphere", 1000, 0.0, true));
  EXPECT_FALSE(pipeline.run(cloud, out));
  EXPECT_TRUE(namesOption(pipeline.getReport().message, "direction_options.smoothing"))
      << pipeline.getReport().message;
  // Cancelled from the progress callback: false, cancelled, nothing out.
  pipeline.setOptions(locus::PipelineOptions());
  pipeline.setProgressCallback([](double f) { return f < 0.5; });
  EXPECT_FALSE(pipeline.run(cloud, out));
  EXPECT_TRUE(pipeline.getReport().cancelled);
  EXPECT_FALSE(out.cloud);
}
