#include <locus/common/point_types.h>
#include <locus/io/cloud_io.h>

#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

namespace fs = std::filesystem;
using locus::io::CloudData;

namespace {

class IoTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    dir_ = fs::temp_directory_path() /
           ("locus_test_io_" +
            std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void writeText(const std::string& name, const std::string& text) const
  {
    std::ofstream(path(name)) << text;
  }
  fs::path dir_;
};

pcl::PointCloud<pcl::PointXYZRGBNormal>
makeCloud(std::size_t n)
{
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
  for (std::size_t i = 0; i < n; ++i) {
    pcl::PointXYZRGBNormal p;
    p.x = u(rng);
    p.y = u(rng);
    p.z = u(rng);
    Eigen::Vector3f nrm(u(rng), u(rng), u(rng) + 2.f);
    nrm.normalize();
    p.normal_x = nrm.x();
    p.normal_y = nrm.y();
    p.normal_z = nrm.z();
    p.r = static_cast<std::uint8_t>(i % 256);
    p.g = static_cast<std::uint8_t>((3 * i) % 256);
    p.b = 7;
    p.curvature = 0.f;
    cloud.push_back(p);
  }
  cloud.sensor_origin_ = Eigen::Vector4f(1.5f, -2.f, 3.f, 0.f);
  cloud.sensor_orientation_ = Eigen::Quaternionf(0.5f, 0.5f, -0.5f, 0.5f);
  return cloud;
}

void
expectSameGeometry(const pcl::PointCloud<pcl::PointXYZRGBNormal>& a,
                   const CloudData& b,
                   float tol)
{
  ASSERT_EQ(a.size(), b.cloud->size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].x, (*b.cloud)[i].x, tol);
    EXPECT_NEAR(a[i].z, (*b.cloud)[i].z, tol);
    if (b.has_normals) {
      EXPECT_NEAR(a[i].normal_y, (*b.cloud)[i].normal_y, tol);
    }
  }
}

std::vector<double>
field(const CloudData& d, const std::string& name)
{
  std::vector<double> v;
  EXPECT_TRUE(locus::io::readField(d.extra, name, v)) << name;
  return v;
}

} // namespace

TEST_F(IoTest, FormatByExtension)
{
  using locus::io::Format;
  EXPECT_EQ(locus::io::formatFromPath("a/b.PCD"), Format::Pcd);
  EXPECT_EQ(locus::io::formatFromPath("x.ply"), Format::Ply);
  EXPECT_EQ(locus::io::formatFromPath("x.pts"), Format::Xyz);
  EXPECT_EQ(locus::io::formatFromPath("x.txt"), Format::Xyz);
  EXPECT_EQ(locus::io::formatFromPath("x.Obj"), Format::Obj);
  EXPECT_EQ(locus::io::formatFromPath("x.off"), Format::Off);
  EXPECT_EQ(locus::io::formatFromPath("x.vtk"), Format::Vtk);
  EXPECT_EQ(locus::io::formatFromPath("x.DXF"), Format::Dxf);
  EXPECT_STREQ(locus::io::formatName(Format::Dxf), "dxf");
  EXPECT_EQ(locus::io::formatFromPath("x.e57"), Format::Unknown);
  EXPECT_EQ(locus::io::formatFromPath("noext"), Format::Unknown);
}

TEST_F(IoTest, PcdRoundTripKeepsRgbAndViewpoint)
{
  const auto cloud = makeCloud(500);
  for (bool binary : {true, false}) {
    const std::string p = path(binary ? "b.pcd" : "a.pcd");
    std::string err;
    ASSERT_TRUE(locus::io::writeCloud(p, cloud, nullptr, &err, binary)) << err;
    CloudData d;
    ASSERT_TRUE(locus::io::readCloud(p, d, &err)) << err;
    EXPECT_TRUE(d.has_normals);
    expectSameGeometry(cloud, d, binary ? 0.f : 1e-6f);
    EXPECT_TRUE(d.cloud->sensor_origin_.isApprox(cloud.sensor_origin_));
    EXPECT_TRUE(d.cloud->sensor_orientation_.coeffs().isApprox(
        cloud.sensor_orientation_.coeffs()));
    // rgb travels in the extra fields and back out.
    const auto names = locus::io::fieldNames(d.extra);
    EXPECT_NE(std::find(names.begin(), names.end(), "rgb"), names.end());
    pcl::PointCloud<pcl::PointNormal> plain = *d.cloud;
    const std::string p2 = path("again.pcd");
    ASSERT_TRUE(locus::io::writeCloud(p2, plain, &d.extra, &err)) << err;
    pcl::PointCloud<pcl::PointXYZRGBNormal> back;
    ASSERT_EQ(pcl::io::loadPCDFile(p2, back), 0);
    ASSERT_EQ(back.size(), cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      EXPECT_EQ(back[i].r, cloud[i].r);
      EXPECT_EQ(back[i].g, cloud[i].g);
      EXPECT_EQ(back[i].b, cloud[i].b);
    }
    EXPECT_TRUE(back.sensor_origin_.isApprox(cloud.sensor_origin_));
  }
}

TEST_F(IoTest, PcdBinaryCompressedAndOrganizedWithNaN)
{
  pcl::PointCloud<pcl::PointXYZ> org(4, 3);
  for (std::size_t i = 0; i < org.size(); ++i)
    org[i] = pcl::PointXYZ(float(i), 0.5f * float(i), 1.f);
  org[5].x = std::numeric_limits<float>::quiet_NaN();
  org.is_dense = false;
  const std::string p = path("org.pcd");
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(p, org), 0);
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(p, d, &err)) << err;
  EXPECT_EQ(d.cloud->width, 4u);
  EXPECT_EQ(d.cloud->height, 3u);
  EXPECT_FALSE(d.cloud->is_dense);
  EXPECT_FALSE(d.has_normals);
  EXPECT_TRUE(std::isnan((*d.cloud)[5].x));
  EXPECT_TRUE(std::isnan((*d.cloud)[0].normal_x)); // no normals: NaN
  EXPECT_FLOAT_EQ((*d.cloud)[7].y, 3.5f);
}

TEST_F(IoTest, LocusFieldsRoundTrip)
{
  pcl::PointCloud<locus::PointCurvature> c;
  for (int i = 0; i < 20; ++i) {
    locus::PointCurvature p;
    p.x = float(i);
    p.k1 = 1.f + float(i);
    p.k2 = -float(i);
    p.d1_x = 1.f;
    p.d2_y = 1.f;
    p.confidence = 0.25f;
    p.flags = locus::FLAG_BOUNDARY | (i % 2 ? locus::FLAG_UMBILIC : 0u);
    c.push_back(p);
  }
  std::string err;
  for (const std::string name : {"c.pcd", "c.ply"}) {
    ASSERT_TRUE(locus::io::writeCloud(path(name), c, nullptr, &err)) << err;
    CloudData d;
    ASSERT_TRUE(locus::io::readCloud(path(name), d, &err)) << err;
    ASSERT_EQ(d.cloud->size(), 20u);
    EXPECT_TRUE(d.has_normals);
    const auto k1 = field(d, "k1");
    const auto flags = field(d, "flags");
    ASSERT_EQ(k1.size(), 20u);
    EXPECT_DOUBLE_EQ(k1[3], 4.0);
    EXPECT_DOUBLE_EQ(flags[3], 3.0);
    EXPECT_DOUBLE_EQ(flags[4], 1.0);
  }
}

TEST_F(IoTest, PlyNormalsAreNxNyNz)
{
  const auto cloud = makeCloud(100);
  std::string err;
  for (bool binary : {true, false}) {
    const std::string p = path(binary ? "b.ply" : "a.ply");
    ASSERT_TRUE(locus::io::writeCloud(p, cloud, nullptr, &err, binary)) << err;
    std::ifstream in(p, std::ios::binary);
    std::string header, line;
    while (std::getline(in, line) && line != "end_header")
      header += line + "\n";
    EXPECT_NE(header.find("property float nx"), std::string::npos) << header;
    EXPECT_EQ(header.find("normal_x"), std::string::npos) << header;
    CloudData d;
    ASSERT_TRUE(locus::io::readCloud(p, d, &err)) << err;
    EXPECT_TRUE(d.has_normals);
    expectSameGeometry(cloud, d, 1e-5f);
  }
}

TEST_F(IoTest, PlyMeshVertices)
{
  writeText(
      "tri.ply",
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 2\nproperty list uchar int "
      "vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n");
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(path("tri.ply"), d, &err)) << err;
  EXPECT_EQ(d.cloud->size(), 4u);
  EXPECT_FALSE(d.has_normals);
  EXPECT_EQ(d.faces.size(), 2u);
}

TEST_F(IoTest, XyzVariants)
{
  writeText("a.xyz", "# comment\n0 0 0\n1,2,3\n\n4\t5 6 # trailing\n");
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(path("a.xyz"), d, &err)) << err;
  EXPECT_EQ(d.cloud->size(), 3u);
  EXPECT_FALSE(d.has_normals);
  EXPECT_FLOAT_EQ((*d.cloud)[1].y, 2.f);
  EXPECT_FLOAT_EQ((*d.cloud)[2].z, 6.f);

  writeText("n.txt", "0 0 0 0 0 1\n1 0 0 0 1 0\n");
  ASSERT_TRUE(locus::io::readCloud(path("n.txt"), d, &err)) << err;
  EXPECT_TRUE(d.has_normals);
  EXPECT_FLOAT_EQ((*d.cloud)[1].normal_y, 1.f);

  writeText("s.pts", "2\n0 0 0 10 1 2 3\n1 1 1 20 4 5 6\n");
  ASSERT_TRUE(locus::io::readCloud(path("s.pts"), d, &err)) << err;
  EXPECT_EQ(d.cloud->size(), 2u);
  EXPECT_DOUBLE_EQ(field(d, "intensity")[1], 20.0);

  // Write and read back.
  const auto cloud = makeCloud(50);
  ASSERT_TRUE(locus::io::writeCloud(path("w.xyz"), cloud, nullptr, &err)) << err;
  ASSERT_TRUE(locus::io::readCloud(path("w.xyz"), d, &err)) << err;
  EXPECT_TRUE(d.has_normals);
  expectSameGeometry(cloud, d, 1e-6f);
}

TEST_F(IoTest, ObjAndOff)
{
  writeText("m.obj",
            "# obj\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\nf 1//1 2//1 3//1\n");
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(path("m.obj"), d, &err)) << err;
  EXPECT_EQ(d.cloud->size(), 3u);
  EXPECT_TRUE(d.has_normals);
  EXPECT_FLOAT_EQ((*d.cloud)[2].normal_z, 1.f);
  EXPECT_EQ(d.faces.size(), 1u);

  writeText("m.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n");
  ASSERT_TRUE(locus::io::readCloud(path("m.off"), d, &err)) << err;
  EXPECT_EQ(d.cloud->size(), 4u);
  EXPECT_FALSE(d.has_normals);
  EXPECT_EQ(d.faces.size(), 2u);

  writeText("n.off", "NOFF 2 0 0\n0 0 0 0 0 1\n1 0 0 0 0 -1\n");
  ASSERT_TRUE(locus::io::readCloud(path("n.off"), d, &err)) << err;
  EXPECT_TRUE(d.has_normals);
  EXPECT_FLOAT_EQ((*d.cloud)[1].normal_z, -1.f);
}

TEST_F(IoTest, BadFilesGiveOneLineErrorsNamingFileAndLine)
{
  struct Case
  {
    std::string name, text, expect;
  };
  const std::vector<Case> cases = {
      {"empty.xyz", "", "empty file"},
      {"nan.xyz", "0 0 0\n1 nan 2\n", "nan.xyz:2"},
      {"inf.xyz", "0 0 0\n1 2 inf\n", "inf.xyz:2"},
      {"text.xyz", "0 0 0\n1 a 2\n", "'a' is not a finite number"},
      {"cols.xyz", "0 0 0\n1 2\n", "cols.xyz:2: expected 3 columns"},
      {"five.xyz", "0 0 0 1 1\n", "found 5"},
      {"comments.xyz", "# nothing\n\n", "no points"},
      {"trunc.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n", "truncated"},
      {"hdr.off", "NOT\n1 0 0\n0 0 0\n", "not an OFF file"},
      {"face.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "out of range"},
      {"bad.obj", "v 0 0 0\nv 1 x 0\n", "bad.obj:2"},
      {"idx.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "bad vertex index"},
      {"hdr.pcd", "this is not a pcd\n", "not a valid PCD header"},
      {"short.pcd",
       "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
       "3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n0 0 0\n1 1 1\n",
       "truncated"},
      {"wh.pcd",
       "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
       "3\nHEIGHT 2\nPOINTS 3\nDATA ascii\n0 0 0\n1 1 1\n",
       "WIDTH x HEIGHT"},
      {"hdr.ply", "ply\nformat nonsense\n", "unknown PLY format"},
      {"magic.ply", "plx\nformat ascii 1.0\n", "not a PLY file"},
      {"noend.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
       "no end_header"},
      {"trunc.ply",
       "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float "
       "y\nproperty float z\nend_header\n0 0 0\n1 1 1\n",
       "truncated"},
  };
  for (const auto& c : cases) {
    writeText(c.name, c.text);
    CloudData d;
    std::string err;
    EXPECT_FALSE(locus::io::readCloud(path(c.name), d, &err)) << c.name;
    EXPECT_NE(err.find(c.expect), std::string::npos) << c.name << ": " << err;
    EXPECT_NE(err.find(c.name), std::string::npos) << c.name << ": " << err;
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  }
  CloudData d;
  std::string err;
  EXPECT_FALSE(locus::io::readCloud(path("missing.pcd"), d, &err));
  EXPECT_NE(err.find("no such file"), std::string::npos) << err;
  writeText("x.e57", "0 0 0\n");
  EXPECT_FALSE(locus::io::readCloud(path("x.e57"), d, &err));
  EXPECT_NE(err.find("unknown input extension"), std::string::npos) << err;
  EXPECT_FALSE(locus::io::readCloud(dir_.string(), d, &err));
}

TEST_F(IoTest, TruncatedBinaryPcd)
{
  const auto cloud = makeCloud(1000);
  std::string err;
  for (const std::string kind : {"binary", "compressed"}) {
    const std::string p = path(kind + ".pcd");
    if (kind == "binary")
      ASSERT_EQ(pcl::io::savePCDFileBinary(p, cloud), 0);
    else
      ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(p, cloud), 0);
    const auto size = fs::file_size(p);
    fs::resize_file(p, size / 2);
    CloudData d;
    EXPECT_FALSE(locus::io::readCloud(p, d, &err)) << kind;
    EXPECT_NE(err.find(kind + ".pcd"), std::string::npos) << err;
  }
  const std::string ply = path("binary.ply");
  ASSERT_TRUE(locus::io::writeCloud(ply, cloud, nullptr, &err, true)) << err;
  fs::resize_file(ply, fs::file_size(ply) - 7);
  CloudData d;
  EXPECT_FALSE(locus::io::readCloud(ply, d, &err));
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
}

TEST_F(IoTest, FailedWriteLeavesNothing)
{
  const auto cloud = makeCloud(10);
  std::string err;
  EXPECT_FALSE(locus::io::writeCloud(path("nodir/x.pcd"), cloud, nullptr, &err));
  EXPECT_NE(err.find("does not exist"), std::string::npos) << err;
  EXPECT_FALSE(locus::io::writeCloud(path("x.las"), cloud, nullptr, &err));
  EXPECT_NE(err.find("unknown output extension"), std::string::npos) << err;
  pcl::PointCloud<pcl::PointXYZRGBNormal> empty;
  EXPECT_FALSE(locus::io::writeCloud(path("e.pcd"), empty, nullptr, &err));
  // Only what was asked for exists: no temporary files are left behind.
  ASSERT_TRUE(locus::io::writeCloud(path("ok.pcd"), cloud, nullptr, &err));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u);
}

TEST_F(IoTest, ExtraFieldsMustMatchRowCount)
{
  const auto cloud = makeCloud(10);
  locus::io::BlobBuilder b(5);
  b.addField("intensity", pcl::PCLPointField::FLOAT32);
  const auto extra = b.release();
  std::string err;
  EXPECT_FALSE(locus::io::writeCloud(path("x.pcd"), cloud, &extra, &err));
  EXPECT_NE(err.find("rows"), std::string::npos);
}

TEST_F(IoTest, BlobBuilderAndFieldSelection)
{
  locus::io::BlobBuilder b(3);
  const int fx = b.addField("x", pcl::PCLPointField::FLOAT32);
  const int fi = b.addField("index", pcl::PCLPointField::UINT32);
  const int fo = b.addField("gt_outlier", pcl::PCLPointField::UINT8);
  for (int i = 0; i < 3; ++i) {
    b.set(i, fx, 0.5 * i);
    b.set(i, fi, 10 + i);
    b.set(i, fo, i == 1);
  }
  const auto blob = b.release();
  std::vector<double> v;
  ASSERT_TRUE(locus::io::readField(blob, "index", v));
  EXPECT_EQ(v, (std::vector<double>{10, 11, 12}));
  ASSERT_TRUE(locus::io::readField(blob, "gt_outlier", v));
  EXPECT_EQ(v, (std::vector<double>{0, 1, 0}));
  EXPECT_FALSE(locus::io::readField(blob, "nope", v));
  pcl::PCLPointCloud2 sel;
  locus::io::selectFields(blob, {"gt_outlier", "x"}, sel);
  EXPECT_EQ(locus::io::fieldNames(sel), (std::vector<std::string>{"gt_outlier", "x"}));
  ASSERT_TRUE(locus::io::readField(sel, "x", v));
  EXPECT_EQ(v, (std::vector<double>{0, 0.5, 1.0}));
  pcl::PCLPointCloud2 dropped;
  locus::io::dropFields(blob, {"x"}, dropped);
  EXPECT_EQ(locus::io::fieldNames(dropped),
            (std::vector<std::string>{"index", "gt_outlier"}));
}

TEST_F(IoTest, MeshesByExtension)
{
  pcl::PolygonMesh mesh;
  pcl::PointCloud<pcl::PointXYZ> v;
  v.push_back({0, 0, 0});
  v.push_back({1, 0, 0});
  v.push_back({1, 1, 0});
  v.push_back({0, 1, 0});
  pcl::toPCLPointCloud2(v, mesh.cloud);
  pcl::Vertices quad;
  quad.vertices = {0, 1, 2, 3};
  mesh.polygons.push_back(quad);
  std::string err;
  for (const std::string name : {"m.ply", "m.obj", "m.vtk"}) {
    ASSERT_TRUE(locus::io::writeMesh(path(name), mesh, &err)) << name << err;
    EXPECT_GT(fs::file_size(path(name)), 0u);
  }
  CloudData d;
  ASSERT_TRUE(locus::io::readCloud(path("m.ply"), d, &err)) << err;
  EXPECT_EQ(d.cloud->size(), 4u);
  ASSERT_EQ(d.faces.size(), 1u);
  EXPECT_EQ(d.faces[0].vertices.size(), 4u);
  ASSERT_TRUE(locus::io::readCloud(path("m.obj"), d, &err)) << err;
  EXPECT_EQ(d.faces.size(), 1u);
  EXPECT_FALSE(locus::io::writeMesh(path("m.pcd"), mesh, &err));
}

TEST_F(IoTest, BundledData)
{
  const std::string data = std::string(LOCUS_SOURCE_DIR) + "/data/";
  struct Expect
  {
    std::string file;
    std::size_t points;
    bool normals;
  };
  for (const auto& e : std::vector<Expect>{{"kitten.xyz", 5210, true},
                                           {"fandisk.off", 6475, false},
                                           {"stanford-bunny.obj", 35947, false},
                                           {"table_scene_lms400.pcd", 460400, false}}) {
    CloudData d;
    std::string err;
    ASSERT_TRUE(locus::io::readCloud(data + e.file, d, &err)) << err;
    EXPECT_EQ(d.cloud->size(), e.points) << e.file;
    EXPECT_EQ(d.has_normals, e.normals) << e.file;
  }
}

TEST_F(IoTest, MergeFieldsKeepsBaseOnClashesAndChecksRows)
{
  locus::io::BlobBuilder a(2), b(2), c(3);
  const int ax = a.addField("x", pcl::PCLPointField::FLOAT32);
  const int bx = b.addField("x", pcl::PCLPointField::FLOAT32);
  const int bi = b.addField("intensity", pcl::PCLPointField::FLOAT32);
  c.addField("intensity", pcl::PCLPointField::FLOAT32);
  for (int i = 0; i < 2; ++i) {
    a.set(i, ax, 1.0 + i);
    b.set(i, bx, -5.0);
    b.set(i, bi, 10.0 * i);
  }
  const auto base = a.release(), extra = b.release(), wrong = c.release();
  pcl::PCLPointCloud2 out;
  std::string err;
  ASSERT_TRUE(locus::io::mergeFields(base, extra, out, &err)) << err;
  // base's fields first, then the carried ones (pcl_viewer numbers them so).
  EXPECT_EQ(locus::io::fieldNames(out), (std::vector<std::string>{"x", "intensity"}));
  std::vector<double> v;
  ASSERT_TRUE(locus::io::readField(out, "x", v));
  EXPECT_EQ(v, (std::vector<double>{1.0, 2.0}));
  ASSERT_TRUE(locus::io::readField(out, "intensity", v));
  EXPECT_EQ(v, (std::vector<double>{0.0, 10.0}));
  EXPECT_FALSE(locus::io::mergeFields(base, wrong, out, &err));
  EXPECT_NE(err.find("rows"), std::string::npos) << err;
}
