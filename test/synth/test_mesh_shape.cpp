// Tests of mesh shapes (mesh_shape.h): a unit cube as 12 triangles has exact
// answers (face normals, six smooth patches, twelve sharp edges, distances);
// the bundled fandisk samples onto its triangles with its sharp edges flagged;
// the sampling is seeded, area-uniform and can vary in density; the ground
// truth round-trips through the sidecar with the mesh's file.
#include <locus/synth/ground_truth_io.h>
#include <locus/synth/mesh_shape.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace {

using locus::synth::MeshShape;
using locus::synth::MeshShapeOptions;
using locus::synth::TriangleMesh;
namespace fs = std::filesystem;

/// The cube [-0.5, 0.5]^3 as 12 outward triangles.
TriangleMesh
cubeMesh()
{
  TriangleMesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? 0.5 : -0.5, i & 2 ? 0.5 : -0.5, i & 4 ? 0.5 : -0.5);
  // Each face as two triangles, counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1},
                           {4, 5, 7, 6},
                           {0, 1, 5, 4},
                           {2, 6, 7, 3},
                           {0, 4, 6, 2},
                           {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({std::uint32_t(q[0]), std::uint32_t(q[1]), std::uint32_t(q[2])});
    m.faces.push_back({std::uint32_t(q[0]), std::uint32_t(q[2]), std::uint32_t(q[3])});
  }
  return m;
}

std::string
fandiskPath()
{
  return std::string(LOCUS_SOURCE_DIR) + "/data/fandisk.off";
}

TEST(MeshShape, CubeHasItsFacesEdgesAndPatches)
{
  MeshShapeOptions o;
  o.band = 0.05;
  const auto cube = locus::synth::makeMeshShape(cubeMesh(), o);
  ASSERT_TRUE(cube);
  EXPECT_NEAR(cube->area(), 6.0, 1e-12);
  EXPECT_EQ(cube->sharpEdges(), 12u) << "the diagonals of the faces are flat";
  EXPECT_EQ(cube->boundaryEdges(), 0u);
  EXPECT_EQ(cube->patches(), 6u);
  locus::synth::Random rng(3);
  for (int i = 0; i < 2000; ++i) {
    const auto s = cube->sample(rng);
    // On a face: one coordinate is +-0.5 and the normal points along it.
    int axis = 0;
    s.position.cwiseAbs().maxCoeff(&axis);
    EXPECT_NEAR(std::abs(s.position[axis]), 0.5, 1e-12);
    EXPECT_NEAR(s.normal[axis], s.position[axis] > 0 ? 1.0 : -1.0, 1e-12);
    EXPECT_TRUE(std::isnan(s.k1) && std::isnan(s.k2));
    // Near an edge when the second largest coordinate is within the band.
    Eigen::Vector3d a = s.position.cwiseAbs();
    a[axis] = 0.0;
    EXPECT_EQ(s.near_edge, 0.5 - a.maxCoeff() < 0.05) << s.position.transpose();
  }
  // Exact closest points: outside a face, beyond a corner, inside.
  EXPECT_NEAR(cube->distance(Eigen::Vector3d(0.1, 0.2, 0.9)), 0.4, 1e-12);
  EXPECT_NEAR(cube->distance(Eigen::Vector3d(1.5, 1.5, 1.5)), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(cube->distance(Eigen::Vector3d(0.3, 0.0, 0.1)), 0.2, 1e-12);
  const auto c = cube->closestPoint(Eigen::Vector3d(0.1, 0.2, -0.9));
  EXPECT_NEAR((c.position - Eigen::Vector3d(0.1, 0.2, -0.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(c.normal.z(), -1.0, 1e-12);
  EXPECT_NEAR(cube->sharpEdgeDistance(Eigen::Vector3d(0.5, 0.5, 0.0)), 0.0, 1e-12);
  EXPECT_NEAR(cube->sharpEdgeDistance(Eigen::Vector3d(0.0, 0.0, 0.5)), 0.5, 1e-12);
  EXPECT_NEAR(cube->sharpEdgeAngle(Eigen::Vector3d(0.5, 0.4, 0.0)), 90.0, 1e-9);
  ASSERT_EQ(cube->faceNormals().size(), 12u);
  EXPECT_NEAR(cube->faceNormals()[0].z(), -1.0, 1e-12); // the face z = -0.5
}

TEST(MeshShape, SamplingIsAreaUniformAndSeeded)
{
  // Stretch the cube to 1 x 1 x 3 (and move it far off): the four long faces
  // hold 12 of the 14 units of area.
  TriangleMesh m = cubeMesh();
  for (auto& v : m.vertices)
    v = Eigen::Vector3d(v.x(), v.y(), 3.0 * v.z()) + Eigen::Vector3d(1e3, -2e3, 5e2);
  const auto box = locus::synth::makeMeshShape(m, MeshShapeOptions());
  ASSERT_TRUE(box);
  locus::synth::Random a(11), b(11);
  int on_long = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto s = box->sample(a);
    EXPECT_EQ((s.position - box->sample(b).position).norm(), 0.0) << "seeded";
    on_long += std::abs(s.normal.z()) < 0.5;
  }
  EXPECT_NEAR(on_long / double(n), 12.0 / 14.0, 0.01);
}

TEST(MeshShape, FandiskSamplesLieOnItsTriangles)
{
  std::string err;
  const auto fandisk =
      locus::synth::readMeshShape(fandiskPath(), MeshShapeOptions(), &err);
  ASSERT_TRUE(fandisk) << err;
  EXPECT_EQ(fandisk->mesh().faces.size(), 12946u);
  EXPECT_GT(fandisk->sharpEdges(), 100u);
  EXPECT_GT(fandisk->patches(), 5u);
  locus::synth::GeneratorOptions g;
  g.points = 5000;
  g.normals = locus::synth::NormalMode::Exact;
  const auto cloud = locus::synth::generateMeshCloud(*fandisk, g);
  ASSERT_EQ(cloud.points.size(), 5000u);
  EXPECT_EQ(cloud.parameters.at("band"), 2.0 * cloud.spacing);
  std::size_t near = 0;
  for (const auto& p : cloud.points) {
    EXPECT_LT(fandisk->distance(p.position), 1e-9);
    EXPECT_NEAR(p.normal.norm(), 1.0, 1e-9);
    const bool within = fandisk->sharpEdgeDistance(p.position) < 2.0 * cloud.spacing;
    EXPECT_EQ(p.truth.near_edge, within);
    near += p.truth.near_edge;
  }
  // The sharp edges' band: a few percent of the area, not nothing or all.
  EXPECT_GT(near, 100u);
  EXPECT_LT(near, 2500u);
}

TEST(MeshShape, DensityVariesFourfoldAcrossTheShape)
{
  const auto cube = locus::synth::makeMeshShape(cubeMesh(), MeshShapeOptions());
  locus::synth::GeneratorOptions g;
  g.points = 20000;
  g.density_variation = 3.0; // 1 to 4 along x
  const auto cloud = locus::synth::generate(*cube, g);
  // On the faces normal to y or z, the points at x > 0.3 against x < -0.3:
  // density 1 + 3 t averages 3.7 over t in [0.8, 1] and 1.3 over [0, 0.2].
  int low = 0, high = 0;
  for (const auto& p : cloud.points)
    if (std::abs(p.truth.normal.x()) < 0.5) {
      low += p.position.x() < -0.3;
      high += p.position.x() > 0.3;
    }
  EXPECT_NEAR(high / double(low), 3.7 / 1.3, 0.25);
}

TEST(MeshShape, GroundTruthRebuildsTheMeshFromItsFile)
{
  std::string err;
  const auto fandisk =
      locus::synth::readMeshShape(fandiskPath(), MeshShapeOptions(), &err);
  ASSERT_TRUE(fandisk) << err;
  locus::synth::GeneratorOptions g;
  g.points = 2000;
  g.noise = 0.5;
  const auto cloud = locus::synth::generateMeshCloud(*fandisk, g);
  const fs::path path = fs::temp_directory_path() / "locus_mesh_shape_gt.pcd";
  ASSERT_TRUE(locus::synth::writeGroundTruth(path.string(), cloud, &err)) << err;
  locus::synth::GroundTruth gt;
  ASSERT_TRUE(locus::synth::readGroundTruth(path.string(), gt, &err)) << err;
  ASSERT_TRUE(gt.shape);
  EXPECT_EQ(gt.shape->name(), "mesh");
  EXPECT_EQ(gt.shape->parameters(), cloud.parameters);
  for (std::size_t i = 0; i < cloud.points.size(); i += 97)
    EXPECT_NEAR(gt.shape->distance(cloud.points[i].position),
                fandisk->distance(cloud.points[i].position),
                1e-12);
}

TEST(MeshShape, BadMeshesAndOptionsAreRefused)
{
  std::string err;
  MeshShapeOptions o;
  o.crease_angle = 0.0;
  EXPECT_FALSE(locus::synth::makeMeshShape(cubeMesh(), o, "", &err));
  EXPECT_NE(err.find("crease_angle"), std::string::npos) << err;
  o = MeshShapeOptions();
  o.band = -1.0;
  EXPECT_FALSE(locus::synth::makeMeshShape(cubeMesh(), o, "", &err));
  TriangleMesh flat = cubeMesh();
  for (auto& f : flat.faces)
    f = {0, 0, 1}; // no area
  EXPECT_FALSE(locus::synth::makeMeshShape(flat, MeshShapeOptions(), "", &err));
  TriangleMesh bad = cubeMesh();
  bad.faces[3] = {0, 1, 99};
  EXPECT_FALSE(locus::synth::makeMeshShape(bad, MeshShapeOptions(), "", &err));
  TriangleMesh nan = cubeMesh();
  nan.vertices[2].x() = std::nan("");
  EXPECT_FALSE(locus::synth::makeMeshShape(nan, MeshShapeOptions(), "", &err));
  // A cloud file without faces, a missing file.
  EXPECT_FALSE(locus::synth::readMeshShape(
      std::string(LOCUS_SOURCE_DIR) + "/data/kitten.xyz", MeshShapeOptions(), &err));
  EXPECT_NE(err.find("no faces"), std::string::npos) << err;
  EXPECT_FALSE(
      locus::synth::readMeshShape("/nonexistent.off", MeshShapeOptions(), &err));
  // Polygons: a quad becomes two triangles; a face with two corners fails.
  TriangleMesh m;
  std::vector<pcl::Vertices> polys(1);
  polys[0].vertices = {0, 1, 2, 3};
  const std::vector<Eigen::Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  ASSERT_TRUE(locus::synth::triangulate(v, polys, m, &err)) << err;
  EXPECT_EQ(m.faces.size(), 2u);
  polys[0].vertices = {0, 1};
  EXPECT_FALSE(locus::synth::triangulate(v, polys, m, &err));
  polys[0].vertices = {0, 1, -1};
  EXPECT_FALSE(locus::synth::triangulate(v, polys, m, &err));
}

} // namespace
