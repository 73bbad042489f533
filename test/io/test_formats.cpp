// Files from other tools: MeshLab PLY (camera element, vertex flags and
// quality, faces) in ASCII and both binary orders, coordinates far from the
// origin (the global shift, double reading, round trips), LAS 1.2-1.4.
#include "../support/test_files.h"

#include <locus/io/cloud_io.h>

#include <pcl/PCLPointField.h>
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace fs = std::filesystem;
using locus::io::CloudData;
using locus::io::ReadOptions;
using locus::io::ShiftMode;

namespace {

class FormatsTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    dir_ = fs::temp_directory_path() /
           ("locus_test_formats_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::vector<double>
field(const CloudData& d, const std::string& name)
{
  std::vector<double> v;
  EXPECT_TRUE(locus::io::readField(d.extra, name, v)) << name;
  return v;
}

const pcl::PCLPointField*
fieldInfo(const pcl::PCLPointCloud2& blob, const std::string& name)
{
  for (const auto& f : blob.fields)
    if (f.name == name)
      return &f;
  return nullptr;
}

/// Reads and expects failure with one line containing `what`.
void
expectOneLineError(const std::string& file, const std::string& what)
{
  CloudData d;
  std::string err;
  EXPECT_FALSE(locus::io::readCloud(file, d, &err)) << file;
  EXPECT_NE(err.find(what), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  EXPECT_EQ(err.rfind(file, 0), 0u) << "names the file: " << err;
}

const Eigen::Vector3d kFar(6e6, 4e6, 100.0);

} // namespace

TEST_F(FormatsTest, ExtensionsOfLas)
{
  EXPECT_EQ(locus::io::formatFromPath("t.las"), locus::io::Format::Las);
  EXPECT_EQ(locus::io::formatFromPath("t.LAZ"), locus::io::Format::Laz);
  locus_test::writeBytes(path("t.laz"), "LASF compressed");
  expectOneLineError(path("t.laz"),
                     "compressed LAS is not supported; decompress with laszip");
}

// The same MeshLab scan in ASCII, little- and big-endian binary reads the same:
// camera skipped (its k1 k2 are not curvatures), flags and quality carried
// under their own names and types, faces read, the camera's view point kept.
TEST_F(FormatsTest, MeshLabPlyInEveryEncoding)
{
  const auto scan = locus_test::makeMeshLabScan(12, 1.0, Eigen::Vector3d::Zero());
  for (const std::string format :
       {"ascii", "binary_little_endian", "binary_big_endian"}) {
    const std::string file = path("scan_" + format + ".ply");
    locus_test::writeBytes(file, locus_test::meshLabPly(scan, format));
    CloudData d;
    std::string err;
    ASSERT_TRUE(locus::io::readCloud(file, d, &err)) << format << ": " << err;
    ASSERT_EQ(d.cloud->size(), scan.xyz.size()) << format;
    EXPECT_FALSE(d.has_normals);
    EXPECT_EQ(d.faces.size(), scan.faces.size());
    EXPECT_EQ(d.faces[5].vertices[1], scan.faces[5][1]);
    EXPECT_TRUE(d.shift.isZero());
    EXPECT_EQ(locus::io::fieldNames(d.extra),
              (std::vector<std::string>{"flags", "quality"}))
        << format;
    EXPECT_EQ(fieldInfo(d.extra, "flags")->datatype, pcl::PCLPointField::INT32);
    EXPECT_FALSE(locus::io::hasLocusFlags(d.extra));
    const auto flags = field(d, "flags"), quality = field(d, "quality");
    for (std::size_t i = 0; i < scan.xyz.size(); ++i) {
      EXPECT_EQ(flags[i], scan.flags[i]);
      EXPECT_FLOAT_EQ(static_cast<float>(quality[i]), scan.quality[i]);
      EXPECT_FLOAT_EQ((*d.cloud)[i].z, static_cast<float>(scan.xyz[i].z()));
    }
    EXPECT_FLOAT_EQ(d.cloud->sensor_origin_.y(), 2.f) << format;
  }
}

// Element sizes that do not add up: one line, nothing read.
TEST_F(FormatsTest, PlyWhoseSizesDoNotAddUp)
{
  const auto scan = locus_test::makeMeshLabScan(6, 1.0, Eigen::Vector3d::Zero());
  const std::string good = locus_test::meshLabPly(scan, "binary_little_endian");
  locus_test::writeBytes(path("short.ply"), good.substr(0, good.size() - 5));
  expectOneLineError(path("short.ply"), "truncated: element 'face'");
  locus_test::writeBytes(path("long.ply"), good + "garbage");
  expectOneLineError(path("long.ply"), "do not add up");
  std::string lying = good;
  lying.replace(lying.find("element vertex 36"), 17, "element vertex 99");
  locus_test::writeBytes(path("lying.ply"), lying);
  expectOneLineError(path("lying.ply"), "truncated");
  std::string ascii = locus_test::meshLabPly(scan, "ascii");
  locus_test::writeBytes(path("ascii_short.ply"), ascii.substr(0, ascii.size() - 9));
  expectOneLineError(path("ascii_short.ply"), "truncated");
  std::string huge = ascii;
  huge.replace(huge.find("element vertex 36"), 17, "element vertex 999999999999999");
  locus_test::writeBytes(path("huge.ply"), huge); // refused before any allocation
  expectOneLineError(path("huge.ply"), "need at least");
  std::string overflow = ascii;
  const std::size_t row = overflow.find('\n', overflow.find("end_header")) + 1;
  const std::size_t flag =
      overflow.find(
          ' ',
          overflow.find(' ', overflow.find(' ', overflow.find('\n', row) + 1) + 1) +
              1) +
      1;
  overflow.replace(flag, 2, "1e30"); // the first vertex's int flags (32)
  locus_test::writeBytes(path("overflow.ply"), overflow);
  expectOneLineError(path("overflow.ply"), "'1e30' is not a number");
  ascii.replace(ascii.rfind("0 3 "), 4, "0 3 77 ");
  locus_test::writeBytes(path("bad_index.ply"), ascii);
  expectOneLineError(path("bad_index.ply"), "index out of range");
}

// A far cloud in double PLY: read shifted (round), written back with double
// coordinates in the original frame to well under a millimetre.
TEST_F(FormatsTest, FarPlyRoundTripHoldsTheCoordinates)
{
  const auto scan = locus_test::makeMeshLabScan(12, 1.0, kFar);
  locus_test::writeBytes(path("far.ply"),
                         locus_test::meshLabPly(scan, "binary_big_endian", true));
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(path("far.ply"), d, &err)) << err;
  EXPECT_EQ(d.shift, Eigen::Vector3d(6e6, 4e6, 100.0));
  EXPECT_LT(d.cloud->getMatrixXfMap(3, 8, 0).cwiseAbs().maxCoeff(), 1.1f);
  ASSERT_TRUE(
      locus::io::writeCloud(path("out.ply"), *d.cloud, &d.extra, &err, true, d.shift))
      << err;
  ASSERT_TRUE(
      locus::io::writeCloud(path("out.xyz"), *d.cloud, &d.extra, &err, true, d.shift))
      << err;
  for (const std::string out : {"out.ply", "out.xyz"}) {
    ReadOptions none;
    none.shift_mode = ShiftMode::None;
    CloudData back;
    ASSERT_TRUE(locus::io::readCloud(path(out), back, none, &err)) << err;
    // Read again in double through the shift: compare in the original frame.
    CloudData again;
    ASSERT_TRUE(locus::io::readCloud(path(out), again, &err)) << err;
    EXPECT_EQ(again.shift, d.shift);
    double worst = 0.0;
    for (std::size_t i = 0; i < scan.xyz.size(); ++i) {
      const Eigen::Vector3d p =
          (*again.cloud)[i].getVector3fMap().cast<double>() + again.shift;
      worst = std::max(worst, (p - scan.xyz[i]).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-6) << out;
    std::printf("[ measured ] %s round trip: max coordinate error %.3g m\n",
                out.c_str(),
                worst);
  }
  EXPECT_NE(field(d, "flags").size(), 0u);
}

TEST_F(FormatsTest, ShiftModesOnText)
{
  {
    std::ofstream out(path("far.xyz"));
    out.precision(17);
    out << "6000000.125 4000000.5 100.25 0 0 1\n6000001.125 4000000.75 101 0 0 1\n";
  }
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(path("far.xyz"), d, &err)) << err;
  EXPECT_EQ(d.shift, Eigen::Vector3d(6e6, 4e6, 100.0)); // centre rounded to 100
  EXPECT_FLOAT_EQ((*d.cloud)[0].x, 0.125f);             // exact in local float
  EXPECT_FLOAT_EQ((*d.cloud)[1].y, 0.75f);
  ReadOptions given;
  given.shift_mode = ShiftMode::Given;
  given.shift = Eigen::Vector3d(6000001, 4000000, 100);
  ASSERT_TRUE(locus::io::readCloud(path("far.xyz"), d, given, &err)) << err;
  EXPECT_FLOAT_EQ((*d.cloud)[0].x, -0.875f);
  EXPECT_FLOAT_EQ((*d.cloud)[0].z, 0.25f);
  EXPECT_EQ(d.shift, given.shift);
  ReadOptions none;
  none.shift_mode = ShiftMode::None;
  ASSERT_TRUE(locus::io::readCloud(path("far.xyz"), d, none, &err)) << err;
  EXPECT_TRUE(d.shift.isZero());
  EXPECT_EQ((*d.cloud)[0].x, 6e6f); // float: 0.125 lost, as asked
  given.shift.x() = std::nan("");
  EXPECT_FALSE(locus::io::readCloud(path("far.xyz"), d, given, &err));

  // The rule itself: near the origin nothing, a stated shift is kept.
  Eigen::AlignedBox3d near(Eigen::Vector3d(-5e4, 0, 0), Eigen::Vector3d(9e4, 1, 1));
  EXPECT_TRUE(
      locus::io::chooseShift(near, ReadOptions(), Eigen::Vector3d::Zero()).isZero());
  Eigen::AlignedBox3d far(Eigen::Vector3d(512000.2, 5411000.7, 200),
                          Eigen::Vector3d(512999.8, 5411999.9, 300));
  EXPECT_EQ(locus::io::chooseShift(far, ReadOptions(), Eigen::Vector3d::Zero()),
            Eigen::Vector3d(512500, 5411500, 300)); // centre 512500, 5411500.3, 250
  EXPECT_EQ(locus::io::chooseShift(far, ReadOptions(), Eigen::Vector3d(1, 2, 3)),
            Eigen::Vector3d(1, 2, 3));
}

// Double PCD fields are read in double; a shifted PCD is written in float local
// coordinates with the shift in its sidecar, which reading restores.
TEST_F(FormatsTest, PcdDoubleFieldsAndTheSidecar)
{
  locus::io::BlobBuilder b(3);
  const int f[3] = {b.addField("x", pcl::PCLPointField::FLOAT64),
                    b.addField("y", pcl::PCLPointField::FLOAT64),
                    b.addField("z", pcl::PCLPointField::FLOAT64)};
  const int fi = b.addField("intensity", pcl::PCLPointField::FLOAT32);
  for (std::size_t i = 0; i < 3; ++i) {
    const Eigen::Vector3d p = kFar + Eigen::Vector3d(0.001 * double(i), 0.5, 0.25);
    for (int k = 0; k < 3; ++k)
      b.set(i, f[k], p[k]);
    b.set(i, fi, double(i));
  }
  std::string err;
  ASSERT_TRUE(locus::io::writeBlob(path("d.pcd"), b.release(), &err)) << err;
  EXPECT_FALSE(fs::exists(path("d.pcd.json")));
  CloudData d;
  ASSERT_TRUE(locus::io::readCloud(path("d.pcd"), d, &err)) << err;
  EXPECT_EQ(d.shift, Eigen::Vector3d(6e6, 4e6, 100));
  EXPECT_FLOAT_EQ((*d.cloud)[2].x, 0.002f); // a millimetre step survives
  ASSERT_TRUE(
      locus::io::writeCloud(path("local.pcd"), *d.cloud, &d.extra, &err, true, d.shift))
      << err;
  const auto side = nlohmann::json::parse(std::ifstream(path("local.pcd.json")));
  EXPECT_EQ(side["global_shift"][1].get<double>(), 4e6);
  const std::string pcd = [&] {
    std::ifstream in(path("local.pcd"));
    return std::string((std::istreambuf_iterator<char>(in)), {});
  }();
  EXPECT_NE(pcd.find("SIZE 4 4 4"), std::string::npos) << "float x y z";
  CloudData back;
  ASSERT_TRUE(locus::io::readCloud(path("local.pcd"), back, &err)) << err;
  EXPECT_EQ(back.shift, d.shift);
  EXPECT_FLOAT_EQ((*back.cloud)[2].x, 0.002f);
  ReadOptions none;
  none.shift_mode = ShiftMode::None;
  ASSERT_TRUE(locus::io::readCloud(path("local.pcd"), back, none, &err)) << err;
  EXPECT_EQ((*back.cloud)[0].y, 4000000.5f); // the sidecar counts in the frame
  // Rewritten without a shift: the sidecar's key goes (the file with it).
  ASSERT_TRUE(locus::io::writeCloud(path("local.pcd"), *d.cloud, &d.extra, &err))
      << err;
  EXPECT_FALSE(fs::exists(path("local.pcd.json")));
  // A sidecar with a bad shift is an error, not a silent frame change.
  std::ofstream(path("d.pcd.json")) << R"({"global_shift": [1, "a", 3]})";
  expectOneLineError(path("d.pcd"), "global_shift");
}

// A foreign field named like LOCUS's (MeshLab's int flags) is carried as
// input_<name>; one of LOCUS's own type is an earlier run's and is replaced.
TEST_F(FormatsTest, ForeignFieldsKeptUnderInputName)
{
  locus::io::BlobBuilder base(2), foreign(2), own(2);
  const int fb = base.addField("flags", pcl::PCLPointField::UINT32);
  const int ff = foreign.addField("flags", pcl::PCLPointField::INT32);
  const int fq = foreign.addField("quality", pcl::PCLPointField::FLOAT32);
  const int fo = own.addField("flags", pcl::PCLPointField::UINT32);
  for (std::size_t i = 0; i < 2; ++i) {
    base.set(i, fb, 1.0 + double(i));
    foreign.set(i, ff, -7.0);
    foreign.set(i, fq, 0.5);
    own.set(i, fo, 8.0);
  }
  const auto b = base.release(), f = foreign.release(), o = own.release();
  pcl::PCLPointCloud2 merged;
  ASSERT_TRUE(locus::io::mergeFields(b, f, merged));
  auto names = locus::io::fieldNames(merged);
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"flags", "input_flags", "quality"}));
  std::vector<double> v;
  ASSERT_TRUE(locus::io::readField(merged, "input_flags", v));
  EXPECT_EQ(v[1], -7.0);
  ASSERT_TRUE(locus::io::readField(merged, "flags", v));
  EXPECT_EQ(v[1], 2.0);
  EXPECT_TRUE(locus::io::hasLocusFlags(merged));
  ASSERT_TRUE(locus::io::mergeFields(b, o, merged));
  EXPECT_EQ(locus::io::fieldNames(merged), (std::vector<std::string>{"flags"}));
  ASSERT_TRUE(locus::io::readField(merged, "flags", v));
  EXPECT_EQ(v[0], 1.0);
}

// LAS formats 0, 1, 3, 6 and 7: coordinates (scale, offset, then the shift) and
// the carried fields.
TEST_F(FormatsTest, LasFormatsReadCoordinatesAndFields)
{
  const auto pts = locus_test::makeLasPoints(60);
  struct Case
  {
    int minor, format;
    bool gps, rgb;
  };
  for (const Case c : {Case{2, 0, false, false},
                       Case{2, 1, true, false},
                       Case{3, 3, true, true},
                       Case{4, 6, true, false},
                       Case{4, 7, true, true},
                       Case{4, 1, true, false}}) {
    const std::string file =
        path("f" + std::to_string(c.format) + "_" + std::to_string(c.minor) + ".las");
    locus_test::writeBytes(file, locus_test::makeLas(pts, c.minor, c.format, -1, 3));
    CloudData d;
    std::string err;
    ASSERT_TRUE(locus::io::readCloud(file, d, &err)) << file << ": " << err;
    ASSERT_EQ(d.cloud->size(), pts.size());
    EXPECT_EQ(d.format, locus::io::Format::Las);
    EXPECT_EQ(d.shift, Eigen::Vector3d(512300, 5412300, 200)) << file;
    const auto intensity = field(d, "intensity"), ret = field(d, "return_number"),
               nret = field(d, "number_of_returns"), cls = field(d, "classification");
    std::vector<double> gps, red, blue;
    EXPECT_EQ(locus::io::readField(d.extra, "gps_time", gps), c.gps) << file;
    EXPECT_EQ(locus::io::readField(d.extra, "red", red), c.rgb) << file;
    EXPECT_EQ(locus::io::readField(d.extra, "blue", blue), c.rgb) << file;
    double worst = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d p = (*d.cloud)[i].getVector3fMap().cast<double>() + d.shift;
      worst =
          std::max(worst, (p - Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z)).norm());
      EXPECT_EQ(intensity[i], pts[i].intensity);
      EXPECT_EQ(ret[i], pts[i].return_number);
      EXPECT_EQ(nret[i], pts[i].number_of_returns);
      EXPECT_EQ(cls[i], pts[i].classification) << "withheld bit not in the class";
      if (c.gps) {
        EXPECT_EQ(gps[i], pts[i].gps_time);
      }
      if (c.rgb) {
        EXPECT_EQ(red[i], pts[i].rgb[0]);
        EXPECT_EQ(blue[i], pts[i].rgb[2]);
      }
    }
    EXPECT_LT(worst, 1e-4) << file; // the file's 1 mm grid holds these exactly
    if (c.gps) {
      EXPECT_EQ(fieldInfo(d.extra, "gps_time")->datatype, pcl::PCLPointField::FLOAT64);
    }
  }
}

TEST_F(FormatsTest, LasBadHeadersGetOneLine)
{
  const auto pts = locus_test::makeLasPoints(20);
  const std::string good = locus_test::makeLas(pts, 4, 6);
  auto variant =
      [&](const std::string& name, std::size_t offset, const std::string& bytes) {
        std::string s = good;
        s.replace(offset, bytes.size(), bytes);
        locus_test::writeBytes(path(name), s);
        return path(name);
      };
  locus_test::writeBytes(path("lying.las"), locus_test::makeLas(pts, 4, 6, 25));
  expectOneLineError(path("lying.las"),
                     "says 25 points of 30 bytes, the file holds 20");
  locus_test::writeBytes(path("lying12.las"), locus_test::makeLas(pts, 2, 1, 1000000));
  expectOneLineError(path("lying12.las"), "the file holds 20");
  expectOneLineError(variant("sig.las", 0, "LASX"), "not a LAS file");
  expectOneLineError(variant("version.las", 24, std::string("\x02\x00", 2)),
                     "LAS version 2.0 is not supported");
  expectOneLineError(variant("format.las", 104, "\x0b"), "point format 11");
  expectOneLineError(variant("laszip.las", 104, "\x86"), "decompress with laszip");
  expectOneLineError(variant("short.las", 105, std::string("\x10\x00", 2)),
                     "too short for point format 6");
  expectOneLineError(variant("offset.las", 96, std::string("\xff\xff\x00\x00", 4)),
                     "bad offset to point data");
  locus_test::writeBytes(path("f6_in_12.las"), locus_test::makeLas(pts, 2, 6));
  expectOneLineError(path("f6_in_12.las"), "needs LAS 1.4");
  locus_test::writeBytes(path("none.las"), locus_test::makeLas({}, 4, 6));
  expectOneLineError(path("none.las"), "no points");
  locus_test::writeBytes(path("stub.las"), good.substr(0, 100));
  expectOneLineError(path("stub.las"), "not a LAS file");
}

// LAS fields through every output: ASCII PLY (LOCUS's writer), binary PLY and
// PCD keep each field's type and value, and the coordinates their frame.
TEST_F(FormatsTest, LasFieldsSurviveEveryOutput)
{
  const auto pts = locus_test::makeLasPoints(40);
  locus_test::writeBytes(path("t.las"), locus_test::makeLas(pts, 4, 8));
  CloudData d;
  std::string err;
  ASSERT_TRUE(locus::io::readCloud(path("t.las"), d, &err)) << err;
  for (const std::string out : {"a.ply", "b.ply", "c.pcd", "d.pcd"}) {
    const bool binary = out[0] == 'b' || out[0] == 'c';
    ASSERT_TRUE(
        locus::io::writeCloud(path(out), *d.cloud, &d.extra, &err, binary, d.shift))
        << out << ": " << err;
    CloudData back;
    ASSERT_TRUE(locus::io::readCloud(path(out), back, &err)) << out << ": " << err;
    EXPECT_EQ(back.shift, d.shift) << out;
    for (const auto& f : d.extra.fields) {
      const pcl::PCLPointField* g = fieldInfo(back.extra, f.name);
      ASSERT_NE(g, nullptr) << out << " " << f.name;
      EXPECT_EQ(g->datatype, f.datatype) << out << " " << f.name;
      EXPECT_EQ(field(back, f.name), field(d, f.name)) << out << " " << f.name;
    }
    double worst = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i)
      worst = std::max(worst,
                       ((*back.cloud)[i].getVector3fMap().cast<double>() + back.shift -
                        Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z))
                           .norm());
    EXPECT_LT(worst, 1e-5) << out;
  }
  // The PLY outputs are in the original frame, in double.
  CloudData raw;
  ReadOptions none;
  none.shift_mode = ShiftMode::None;
  ASSERT_TRUE(locus::io::readCloud(path("a.ply"), raw, none, &err)) << err;
  EXPECT_NEAR((*raw.cloud)[0].x, 512345.678f, 0.07f);
  std::ifstream in(path("a.ply"));
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(text.find("property double x"), std::string::npos);
  EXPECT_NE(text.find("property ushort intensity"), std::string::npos);
  EXPECT_NE(text.find("property double gps_time"), std::string::npos);
  // 45.678 in local float, 512345.678001 back in double: full precision.
  EXPECT_NE(text.find(" 512345.678001"), std::string::npos) << text.substr(0, 900);
}

// Counts that lie beyond what the file can hold or an integer can carry
// (fuzz findings of issue 27): refused with one line, before any allocation.
TEST_F(FormatsTest, HeaderCountsThatOverflowAreRefused)
{
  std::ofstream(path("huge.off")) << "OFF\n40000000000000 1 0\n0 0 0\n";
  expectOneLineError(path("huge.off"), "vertex count is not a whole number");
  std::ofstream(path("half.off")) << "OFF\n3.5 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  expectOneLineError(path("half.off"), "vertex count is not a whole number");
  std::ofstream(path("face.off")) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1e30 0 1 2\n";
  expectOneLineError(path("face.off"), "bad face");
  const std::string head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  std::ofstream(path("count.pcd")) << head << "COUNT 1 1 9223372036854775807\nWIDTH 1\n"
                                   << "HEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0\n";
  expectOneLineError(path("count.pcd"), "bad SIZE or COUNT");
  std::ofstream(path("wide.pcd")) << head << "COUNT 1 1 1\nWIDTH 4294967296\nHEIGHT "
                                  << "4294967296\nPOINTS 0\nDATA ascii\n";
  expectOneLineError(path("wide.pcd"), "WIDTH or HEIGHT out of range");
}

// readMesh uses LOCUS's own readers: a round trip through every mesh format,
// and malformed files (which crashed PCL's OBJ and VTK's legacy readers) get
// one line.
TEST_F(FormatsTest, MeshesRoundTripAndMalformedMeshesGetOneLine)
{
  pcl::PolygonMesh mesh;
  pcl::PointCloud<pcl::PointXYZ> xyz;
  for (int i = 0; i < 4; ++i)
    xyz.push_back(pcl::PointXYZ(float(i % 2), float(i / 2), 0.25f * float(i)));
  pcl::toPCLPointCloud2(xyz, mesh.cloud);
  mesh.polygons.resize(2);
  mesh.polygons[0].vertices = {0, 1, 3};
  mesh.polygons[1].vertices = {0, 3, 2};
  std::string err;
  for (const char* ext : {".ply", ".obj", ".vtk"}) {
    const std::string p = path(std::string("m") + ext);
    ASSERT_TRUE(locus::io::writeMesh(p, mesh, &err)) << err;
    pcl::PolygonMesh back;
    ASSERT_TRUE(locus::io::readMesh(p, back, &err)) << p << ": " << err;
    ASSERT_EQ(back.polygons.size(), 2u) << p;
    EXPECT_EQ(back.polygons[1].vertices, mesh.polygons[1].vertices) << p;
    pcl::PointCloud<pcl::PointXYZ> v;
    pcl::fromPCLPointCloud2(back.cloud, v);
    ASSERT_EQ(v.size(), 4u) << p;
    EXPECT_FLOAT_EQ(v[3].z, 0.75f) << p;
  }
  std::ofstream(path("m.off")) << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  pcl::PolygonMesh off;
  ASSERT_TRUE(locus::io::readMesh(path("m.off"), off, &err)) << err;
  EXPECT_EQ(off.polygons.size(), 1u);
  const auto refused =
      [&](const std::string& name, const std::string& text, const std::string& what) {
        std::ofstream(path(name)) << text;
        pcl::PolygonMesh m;
        std::string e;
        EXPECT_FALSE(locus::io::readMesh(path(name), m, &e)) << name;
        EXPECT_NE(e.find(what), std::string::npos) << name << ": " << e;
        EXPECT_EQ(e.find('\n'), std::string::npos) << e;
        EXPECT_TRUE(m.polygons.empty());
      };
  refused("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 nan(\n", "bad.obj");
  refused("cut.vtk",
          "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
          "0 0 0 1 0 0\n",
          "cut.vtk");
  refused("range.vtk",
          "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 "
          "float\n0 0 0 1 0 0 0 1 0\nPOLYGONS 1 4\n3 0 1 7\n",
          "out of range");
  refused("lines.vtk",
          "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 2 "
          "float\n0 0 0 1 0 0\nLINES 1 3\n2 0 1\n",
          "not only POLYGONS");
  refused("nofaces.ply",
          "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
          "property float y\nproperty float z\nend_header\n0 0 0\n",
          "no faces");
}
