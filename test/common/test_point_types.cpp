#include <locus/common/point_types.h>
#include <locus/common/spacing.h>

#include <pcl/common/io.h>
#include <pcl/conversions.h>

#include <gtest/gtest.h>

#include <cmath>

TEST(PointTypes, FieldNamesFollowTheContract)
{
  pcl::PCLPointCloud2 blob;
  pcl::PointCloud<locus::PointCurvature> cloud(1, 1);
  pcl::toPCLPointCloud2(cloud, blob);
  std::vector<std::string> names;
  for (const auto& f : blob.fields)
    names.push_back(f.name);
  const std::vector<std::string> expected = {"x",
                                             "y",
                                             "z",
                                             "normal_x",
                                             "normal_y",
                                             "normal_z",
                                             "k1",
                                             "k2",
                                             "d1_x",
                                             "d1_y",
                                             "d1_z",
                                             "d2_x",
                                             "d2_y",
                                             "d2_z",
                                             "confidence",
                                             "flags",
                                             "aniso_sigma",
                                             "scale"};
  EXPECT_EQ(names, expected);
  EXPECT_EQ(blob.fields[blob.fields.size() - 3].datatype, pcl::PCLPointField::UINT32);
  EXPECT_EQ(blob.fields.back().datatype, pcl::PCLPointField::FLOAT32);
}

TEST(PointTypes, FlagBits)
{
  EXPECT_EQ(locus::FLAG_BOUNDARY, 1u);
  EXPECT_EQ(locus::FLAG_UMBILIC, 2u);
  EXPECT_EQ(locus::FLAG_OUTLIER, 4u);
  EXPECT_EQ(locus::FLAG_NOT_ESTIMATED, 8u);
  EXPECT_EQ(locus::FLAG_FLAT, 16u);
}

TEST(PointTypes, DirectionMaps)
{
  locus::PointCurvature p;
  p.getD1Vector3fMap() = Eigen::Vector3f(1, 2, 3);
  p.getD2Vector3fMap() = Eigen::Vector3f(4, 5, 6);
  EXPECT_EQ(p.d1_y, 2.f);
  EXPECT_EQ(p.d2_z, 6.f);
  EXPECT_EQ(p.flags, 0u);
}

TEST(Spacing, RegularGrid)
{
  pcl::PointCloud<pcl::PointXYZ> grid;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      grid.push_back(pcl::PointXYZ(0.1f * i, 0.1f * j, 0.f));
  EXPECT_NEAR(locus::meanSpacing(grid), 0.1, 1e-5);
  // Duplicates do not pull the spacing to zero; NaN points are skipped.
  auto with_dups = grid;
  with_dups += grid;
  with_dups.push_back(pcl::PointXYZ(NAN, 0.f, 0.f));
  EXPECT_NEAR(locus::meanSpacing(with_dups), 0.1, 1e-5);
  EXPECT_EQ(locus::countFinite(with_dups), 1800u);
  const auto box = locus::finiteBounds(with_dups);
  EXPECT_NEAR(box.max().x(), 2.9f, 1e-5);
  // Subsampled queries agree on a regular grid.
  EXPECT_NEAR(locus::meanSpacing(grid, 100), 0.1, 1e-5);
  // The queries' thread count does not change the value, to the last bit.
  for (unsigned int threads : {1u, 2u, 3u})
    EXPECT_EQ(locus::meanSpacing(with_dups, 0, threads),
              locus::meanSpacing(with_dups, 0, 1))
        << threads;
  EXPECT_EQ(locus::robustSpacing(with_dups, 6.0, 3),
            locus::robustSpacing(with_dups, 6.0, 1));
}

// Isolated outliers inflate the mean spacing, not the robust one: a 30 x 30
// grid of step 0.1 with 45 points on a lattice of step 1 above it.
TEST(Spacing, RobustSpacingIgnoresIsolatedPoints)
{
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      cloud.push_back(pcl::PointXYZ(0.1f * i, 0.1f * j, 0.f));
  EXPECT_NEAR(locus::robustSpacing(cloud), 0.1, 1e-5);
  for (int k = 0; k < 45; ++k)
    cloud.push_back(
        pcl::PointXYZ(1.f * (k % 3), 1.f * (k / 3 % 3), 1.f + 1.f * (k / 9)));
  EXPECT_GT(locus::meanSpacing(cloud), 0.11);
  EXPECT_NEAR(locus::robustSpacing(cloud), 0.1, 1e-5);
  // A tight cut keeps only the grid as well; every point when cut is huge.
  EXPECT_NEAR(locus::robustSpacing(cloud, 1.5), 0.1, 1e-5);
  EXPECT_DOUBLE_EQ(locus::robustSpacing(cloud, 1e9), locus::meanSpacing(cloud));
}

TEST(Spacing, TooFewPoints)
{
  pcl::PointCloud<pcl::PointXYZ> one;
  one.push_back(pcl::PointXYZ(0, 0, 0));
  EXPECT_TRUE(std::isnan(locus::meanSpacing(one)));
  pcl::PointCloud<pcl::PointXYZ> empty;
  EXPECT_TRUE(std::isnan(locus::meanSpacing(empty)));
  EXPECT_TRUE(std::isnan(locus::robustSpacing(one)));
  EXPECT_TRUE(std::isnan(locus::robustSpacing(empty)));
  EXPECT_TRUE(locus::finiteBounds(empty).isEmpty());
}
