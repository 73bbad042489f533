// locus::FastKdTree against pcl::search::KdTree: the same neighbours, in the
// same order, with the same distances, for every kind of query the stages
// make (k-NN below and above FLANN's heap threshold, radius with and without
// a bound, sorted and unsorted), on clouds with ties, duplicates, non-finite
// points and an index subset.
#include <locus/common/fast_kd_tree.h>

#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

/// Random points, a lattice (many exactly tied distances), duplicates and a
/// few non-finite points.
Cloud::Ptr
awkwardCloud()
{
  Cloud::Ptr c(new Cloud);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (int i = 0; i < 1500; ++i) {
    pcl::PointNormal p;
    p.x = u(rng), p.y = u(rng), p.z = 0.1f * u(rng);
    c->push_back(p);
  }
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) {
      pcl::PointNormal p;
      p.x = 0.05f * static_cast<float>(i), p.y = 0.05f * static_cast<float>(j),
      p.z = 0.f;
      c->push_back(p);
      if ((i + j) % 5 == 0)
        c->push_back(p); // a duplicate
    }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 7; i < c->size(); i += 97)
    (*c)[i].y = i % 2 ? nan : std::numeric_limits<float>::infinity();
  c->is_dense = false;
  return c;
}

template <typename PointT>
void
expectSameKnn(const pcl::search::Search<PointT>& a,
              const pcl::search::Search<PointT>& b,
              const pcl::PointCloud<PointT>& queries,
              int k)
{
  pcl::Indices ia, ib;
  std::vector<float> da, db;
  for (const auto& q : queries) {
    if (!std::isfinite(q.y))
      continue;
    ASSERT_EQ(a.nearestKSearch(q, k, ia, da), b.nearestKSearch(q, k, ib, db));
    ASSERT_EQ(ia, ib) << "k = " << k;
    ASSERT_EQ(da, db);
  }
}

template <typename PointT>
void
expectSameRadius(const pcl::search::Search<PointT>& a,
                 const pcl::search::Search<PointT>& b,
                 const pcl::PointCloud<PointT>& queries,
                 double r,
                 unsigned int max_nn)
{
  pcl::Indices ia, ib;
  std::vector<float> da, db;
  for (const auto& q : queries) {
    if (!std::isfinite(q.y))
      continue;
    ASSERT_EQ(a.radiusSearch(q, r, ia, da, max_nn),
              b.radiusSearch(q, r, ib, db, max_nn));
    ASSERT_EQ(ia, ib) << "r = " << r << ", max_nn = " << max_nn;
    ASSERT_EQ(da, db);
  }
}

} // namespace

TEST(FastKdTree, GivesPclKdTreesNeighboursExactly)
{
  const Cloud::Ptr cloud = awkwardCloud();
  for (bool sorted : {false, true}) {
    pcl::search::KdTree<pcl::PointNormal> pcl_tree(sorted);
    locus::FastKdTree<pcl::PointNormal> fast(sorted);
    pcl_tree.setInputCloud(cloud);
    fast.setInputCloud(cloud);
    for (int k : {1, 2, 9, 25, 250, 251, 400, 100000})
      expectSameKnn(fast, pcl_tree, *cloud, k);
    for (double r : {0.0, 0.05, 0.0500001, 0.12, 0.5})
      for (unsigned int max_nn : {0u, 1u, 7u, 40u, 100000u})
        expectSameRadius(fast, pcl_tree, *cloud, r, max_nn);
  }
}

// nearestWithin against the bounded radius search: the same count and the
// same cut (largest distance kept), and the same points strictly nearer than
// the cut (which of those tied at it are kept may differ), on the awkward
// cloud (lattice ties, duplicates), with bounds that force several cuts of
// its buffer, none, and none needed; on an index subset too.
TEST(FastKdTree, NearestWithinKeepsTheNearestUpToTiesAtTheCut)
{
  const Cloud::Ptr cloud = awkwardCloud();
  pcl::IndicesPtr subset(new pcl::Indices);
  for (std::size_t i = 0; i < cloud->size(); i += 2)
    subset->push_back(static_cast<pcl::index_t>(i));
  for (const pcl::IndicesConstPtr& indices :
       std::vector<pcl::IndicesConstPtr>{pcl::IndicesConstPtr(), subset}) {
    locus::FastKdTree<pcl::PointNormal> fast(false);
    fast.setInputCloud(cloud, indices);
    pcl::Indices ia, ib;
    std::vector<float> da, db;
    const auto nearer =
        [](const pcl::Indices& i, const std::vector<float>& d, float cut) {
          std::vector<pcl::index_t> out;
          for (std::size_t k = 0; k < i.size(); ++k)
            if (d[k] < cut)
              out.push_back(i[k]);
          std::sort(out.begin(), out.end());
          return out;
        };
    for (double r : {0.0, 0.05, 0.12, 0.5, 3.0})
      for (unsigned int max_nn : {0u, 1u, 7u, 40u, 300u, 5000u}) {
        for (std::size_t q = 0; q < cloud->size(); q += 5) {
          const auto& p = (*cloud)[q];
          if (!std::isfinite(p.y))
            continue;
          const int na = fast.nearestWithin(p, r, max_nn, ia, da);
          const int nb = fast.radiusSearch(p, r, ib, db, max_nn);
          ASSERT_EQ(na, nb) << "r = " << r << ", max_nn = " << max_nn;
          ASSERT_EQ(ia.size(), da.size());
          if (na == 0)
            continue;
          const float cut_a = *std::max_element(da.begin(), da.end());
          const float cut_b = *std::max_element(db.begin(), db.end());
          ASSERT_EQ(cut_a, cut_b);
          ASSERT_EQ(nearer(ia, da, cut_a), nearer(ib, db, cut_b));
          if (max_nn == 0 || static_cast<std::size_t>(nb) < max_nn) {
            // Every point within the radius: the same set.
            std::vector<pcl::index_t> sa(ia.begin(), ia.end()),
                sb(ib.begin(), ib.end());
            std::sort(sa.begin(), sa.end());
            std::sort(sb.begin(), sb.end());
            ASSERT_EQ(sa, sb);
          }
        }
      }
  }
}

TEST(FastKdTree, AnIndexSubsetMapsBackToCloudIndices)
{
  const Cloud::Ptr cloud = awkwardCloud();
  pcl::IndicesPtr subset(new pcl::Indices);
  for (std::size_t i = 0; i < cloud->size(); i += 3)
    subset->push_back(static_cast<pcl::index_t>(i));
  pcl::search::KdTree<pcl::PointNormal> pcl_tree(false);
  locus::FastKdTree<pcl::PointNormal> fast(false);
  pcl_tree.setInputCloud(cloud, subset);
  fast.setInputCloud(cloud, subset);
  expectSameKnn(fast, pcl_tree, *cloud, 16);
  expectSameRadius(fast, pcl_tree, *cloud, 0.1, 0);
  expectSameRadius(fast, pcl_tree, *cloud, 0.1, 10);
  // The index overloads of pcl::search::Search reach the same queries: by
  // cloud and index, and by position in the subset.
  pcl::Indices ia, ib;
  std::vector<float> da, db;
  EXPECT_EQ(fast.nearestKSearch(*cloud, 3, 5, ia, da),
            pcl_tree.nearestKSearch(*cloud, 3, 5, ib, db));
  EXPECT_EQ(ia, ib);
  EXPECT_EQ(da, db);
  for (pcl::index_t r : {0, 1, 17}) {
    EXPECT_EQ(fast.nearestKSearch(r, 6, ia, da), pcl_tree.nearestKSearch(r, 6, ib, db));
    EXPECT_EQ(ia, ib);
    EXPECT_EQ(da, db);
    EXPECT_EQ(fast.radiusSearch(r, 0.08, ia, da, 0),
              pcl_tree.radiusSearch(r, 0.08, ib, db, 0));
    EXPECT_EQ(ia, ib);
    EXPECT_EQ(da, db);
  }
}

TEST(FastKdTree, PointXyzCloudsAndDegenerateKMatchPcl)
{
  const Cloud::Ptr normals = awkwardCloud();
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const auto& p : *normals)
    cloud->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  pcl::search::KdTree<pcl::PointXYZ> pcl_tree; // both sorted by default
  locus::FastKdTree<pcl::PointXYZ> fast;
  EXPECT_TRUE(fast.getSortedResults());
  pcl_tree.setInputCloud(cloud);
  fast.setInputCloud(cloud);
  for (int k : {0, 1, 8})
    expectSameKnn(fast, pcl_tree, *cloud, k);
  expectSameRadius(fast, pcl_tree, *cloud, 0.07, 5);
  pcl::Indices ia;
  std::vector<float> da;
  // An empty cloud with indices finds nothing (and reads nothing).
  pcl::IndicesPtr some(new pcl::Indices{0, 1, 2});
  fast.setInputCloud(std::make_shared<pcl::PointCloud<pcl::PointXYZ>>(), some);
  EXPECT_EQ(fast.nearestKSearch((*cloud)[0], 3, ia, da), 0);
}

TEST(FastKdTree, EmptyAndAllInvalidCloudsFindNothing)
{
  locus::FastKdTree<pcl::PointNormal> fast;
  pcl::Indices idx{1, 2};
  std::vector<float> d2{1.f};
  pcl::PointNormal q;
  q.x = q.y = q.z = 0.f;
  EXPECT_EQ(fast.nearestKSearch(q, 4, idx, d2), 0); // no cloud yet
  EXPECT_TRUE(idx.empty());
  Cloud::Ptr empty(new Cloud);
  fast.setInputCloud(empty);
  EXPECT_EQ(fast.radiusSearch(q, 1.0, idx, d2), 0);
  Cloud::Ptr bad(new Cloud);
  bad->push_back(q);
  (*bad)[0].z = std::numeric_limits<float>::quiet_NaN();
  fast.setInputCloud(bad);
  EXPECT_EQ(fast.nearestKSearch(q, 1, idx, d2), 0);
  EXPECT_EQ(fast.radiusSearch(q, 1.0, idx, d2, 3), 0);
  EXPECT_TRUE(d2.empty());
}
