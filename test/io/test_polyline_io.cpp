// Polylines as .vtk, .obj and .dxf (polyline_io.h): round trips, the files
// read by VTK's own reader and by dxflib, closed lines, and bad targets and
// inputs.
#include <locus/io/polyline_io.h>

#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/io/vtk_lib_io.h>

#include <dl_creationadapter.h>
#include <dl_dxf.h>

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkIdList.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataReader.h>
#include <vtkSmartPointer.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;
using locus::io::Polyline;

namespace {

class PolylineIoTest : public ::testing::Test
{
protected:
  void SetUp() override
  {
    dir_ = fs::temp_directory_path() /
           ("locus_test_polyline_io_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override
  {
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

/// Three lines to draw and one too short to: an open d1 line with both arrays,
/// a closed d2 line with id 42 and no arrays, an open line of family 5 with a
/// large id and only curvatures.
std::vector<Polyline>
sampleLines()
{
  std::vector<Polyline> lines(4);
  lines[0].family = 0;
  lines[0].id = 7;
  lines[0].points = {{0.f, 0.f, 0.f}, {1.f, 0.1f, 0.f}, {2.f, 0.25f, -1e-7f}};
  lines[0].curvature = {0.5f, 0.5f, 0.25f};
  lines[0].confidence = {1.f, 0.75f, 0.125f};
  lines[1].family = 1;
  lines[1].id = 42;
  lines[1].closed = true;
  lines[1].points = {
      {1.f, 0.f, 3.f}, {0.f, 1.f, 3.f}, {-1.f, 0.f, 3.f}, {0.f, -1.f, 3.f}};
  lines[2].points = {{5.f, 5.f, 5.f}}; // too short: left out
  lines[3].family = 5;
  lines[3].id = 4000000000u;
  lines[3].points = {{123456.7f, -0.001f, 9.f}, {123457.7f, -0.002f, 9.5f}};
  lines[3].curvature = {-2.f, 3.5e-3f};
  return lines;
}

/// The lines of sampleLines() that a file holds.
std::vector<Polyline>
drawnLines()
{
  auto lines = sampleLines();
  lines.erase(lines.begin() + 2);
  return lines;
}

std::string
slurp(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
}

void
spit(const std::string& path, const std::string& text)
{
  std::ofstream(path, std::ios::binary) << text;
}

/// Same floats, NaN equal to NaN.
void
expectSameValues(const std::vector<float>& a, const std::vector<float>& b)
{
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::isnan(a[i]))
      EXPECT_TRUE(std::isnan(b[i])) << i;
    else
      EXPECT_EQ(a[i], b[i]) << i;
}

/// Geometry, family and closure equal; ids and arrays too when `all`.
void
expectSameLines(const std::vector<Polyline>& want,
                const std::vector<Polyline>& got,
                bool all)
{
  ASSERT_EQ(want.size(), got.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    SCOPED_TRACE("line " + std::to_string(k));
    EXPECT_EQ(want[k].family, got[k].family);
    EXPECT_EQ(want[k].closed, got[k].closed);
    ASSERT_EQ(want[k].points.size(), got[k].points.size());
    for (std::size_t i = 0; i < want[k].points.size(); ++i)
      EXPECT_EQ(want[k].points[i], got[k].points[i]) << i; // exact: shortest text
    if (!all)
      continue;
    EXPECT_EQ(want[k].id, got[k].id);
    const std::size_t n = want[k].points.size();
    const auto zeros = std::vector<float>(n, 0.f); // an empty array
    expectSameValues(want[k].curvature.empty() ? zeros : want[k].curvature,
                     got[k].curvature);
    expectSameValues(want[k].confidence.empty() ? zeros : want[k].confidence,
                     got[k].confidence);
  }
}

/// Reads a .vtk with vtkPolyDataReader, failing the test on any VTK error.
vtkSmartPointer<vtkPolyData>
readWithVtk(const std::string& path)
{
  bool vtk_error = false;
  auto observer = vtkSmartPointer<vtkCallbackCommand>::New();
  observer->SetClientData(&vtk_error);
  observer->SetCallback([](vtkObject*, unsigned long, void* flag, void*) {
    *static_cast<bool*>(flag) = true;
  });
  auto reader = vtkSmartPointer<vtkPolyDataReader>::New();
  reader->AddObserver(vtkCommand::ErrorEvent, observer);
  reader->AddObserver(vtkCommand::WarningEvent, observer);
  reader->SetFileName(path.c_str());
  EXPECT_TRUE(reader->IsFilePolyData()) << path;
  reader->Update();
  EXPECT_FALSE(vtk_error) << path;
  vtkSmartPointer<vtkPolyData> out = reader->GetOutput();
  return out;
}

/// What dxflib reports of a DXF: layers, and per polyline its layer, flags and
/// vertices.
struct DxfPolyline
{
  std::string layer;
  int flags{0};
  std::vector<Eigen::Vector3d> vertices;
};

class DxfCollector : public DL_CreationAdapter
{
public:
  void addLayer(const DL_LayerData& data) override { layers.push_back(data.name); }
  void addPolyline(const DL_PolylineData& data) override
  {
    polylines.push_back({getAttributes().getLayer(), data.flags, {}});
  }
  void addVertex(const DL_VertexData& data) override
  {
    if (!polylines.empty())
      polylines.back().vertices.emplace_back(data.x, data.y, data.z);
  }
  void addLine(const DL_LineData&) override { ++other_entities; }
  std::vector<std::string> layers;
  std::vector<DxfPolyline> polylines;
  int other_entities{0};
};

/// Reads the file and expects failure with one line naming it.
void
expectReadFails(const std::string& path, const std::string& what = "")
{
  std::vector<Polyline> lines(1);
  std::string err;
  EXPECT_FALSE(locus::io::readPolylines(path, lines, &err)) << path;
  EXPECT_TRUE(lines.empty());
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  if (!what.empty()) {
    EXPECT_NE(err.find(what), std::string::npos) << err;
  }
}

/// Silences PCL_ERROR for a scope (loops over many bad files).
struct QuietPcl
{
  QuietPcl() : level(pcl::console::getVerbosityLevel())
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() { pcl::console::setVerbosityLevel(level); }
  pcl::console::VERBOSITY_LEVEL level;
};

} // namespace

TEST(PolylineIo, LayerNames)
{
  EXPECT_EQ(locus::io::polylineLayerName(0), "d1_lines");
  EXPECT_EQ(locus::io::polylineLayerName(1), "d2_lines");
  EXPECT_EQ(locus::io::polylineLayerName(-3), "family_-3");
  for (int f : {0, 1, 2, -3, 17}) {
    int back = 99;
    EXPECT_TRUE(
        locus::io::polylineFamilyFromName(locus::io::polylineLayerName(f), back));
    EXPECT_EQ(back, f);
  }
  int f = 0;
  EXPECT_FALSE(locus::io::polylineFamilyFromName("0", f));
  EXPECT_FALSE(locus::io::polylineFamilyFromName("family_x", f));
}

TEST_F(PolylineIoTest, VtkRoundTripKeepsPointsFamiliesIdsAndArrays)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.vtk"), sampleLines(), &err)) << err;
  const std::string text = slurp(path("l.vtk"));
  EXPECT_EQ(text.rfind("# vtk DataFile Version 4.2\n", 0), 0u);
  EXPECT_NE(text.find("\nASCII\nDATASET POLYDATA\nPOINTS 9 float\n"),
            std::string::npos);
  // 3 cells: 1 + 3, 1 + 5 (closed: the first index repeated), 1 + 2.
  EXPECT_NE(text.find("\nLINES 3 13\n3 0 1 2\n5 3 4 5 6 3\n2 7 8\n"),
            std::string::npos);
  EXPECT_EQ(text.find("POLYGONS"), std::string::npos);
  // `family` first, the active scalars; the others as FIELD arrays.
  const auto family =
      text.find("\nPOINT_DATA 9\nSCALARS family int 1\nLOOKUP_TABLE default\n");
  const auto curvature = text.find("\nFIELD FieldData 3\ncurvature 1 9 float\n");
  const auto confidence = text.find("\nconfidence 1 9 float\n");
  const auto ids = text.find("\nline_id 1 9 unsigned_int\n");
  ASSERT_NE(family, std::string::npos);
  EXPECT_LT(family, curvature);
  EXPECT_LT(curvature, confidence);
  EXPECT_LT(confidence, ids);
  EXPECT_NE(ids, std::string::npos);

  std::vector<Polyline> back;
  ASSERT_TRUE(locus::io::readPolylines(path("l.vtk"), back, &err)) << err;
  expectSameLines(drawnLines(), back, true);
}

TEST_F(PolylineIoTest, VtkIsReadByVtksOwnReader)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.vtk"), sampleLines(), &err)) << err;
  auto poly = readWithVtk(path("l.vtk"));
  ASSERT_NE(poly, nullptr);
  EXPECT_EQ(poly->GetNumberOfPoints(), 9);
  EXPECT_EQ(poly->GetNumberOfLines(), 3);
  EXPECT_EQ(poly->GetNumberOfPolys(), 0);
  // The closed line's cell ends on its first point.
  auto ids = vtkSmartPointer<vtkIdList>::New();
  poly->GetLines()->InitTraversal();
  std::vector<std::vector<vtkIdType>> cells;
  while (poly->GetLines()->GetNextCell(ids)) {
    cells.emplace_back();
    for (vtkIdType i = 0; i < ids->GetNumberOfIds(); ++i)
      cells.back().push_back(ids->GetId(i));
  }
  ASSERT_EQ(cells.size(), 3u);
  EXPECT_EQ(cells[1], (std::vector<vtkIdType>{3, 4, 5, 6, 3}));
  double p[3];
  poly->GetPoint(8, p);
  EXPECT_FLOAT_EQ(static_cast<float>(p[0]), 123457.7f);
  // The arrays, `family` first.
  vtkPointData* pd = poly->GetPointData();
  ASSERT_EQ(pd->GetNumberOfArrays(), 4);
  EXPECT_STREQ(pd->GetArrayName(0), "family");
  EXPECT_STREQ(pd->GetArrayName(1), "curvature");
  EXPECT_STREQ(pd->GetArrayName(2), "confidence");
  EXPECT_STREQ(pd->GetArrayName(3), "line_id");
  vtkDataArray* family = pd->GetArray("family");
  ASSERT_NE(family, nullptr);
  ASSERT_EQ(family->GetNumberOfTuples(), 9);
  const std::vector<double> want_family{0, 0, 0, 1, 1, 1, 1, 5, 5};
  for (vtkIdType i = 0; i < 9; ++i)
    EXPECT_EQ(family->GetComponent(i, 0), want_family[i]) << i;
  vtkDataArray* line_id = pd->GetArray("line_id");
  ASSERT_NE(line_id, nullptr);
  EXPECT_EQ(line_id->GetComponent(4, 0), 42.0);
  EXPECT_EQ(line_id->GetComponent(8, 0), 4000000000.0);
  vtkDataArray* curvature = pd->GetArray("curvature");
  ASSERT_NE(curvature, nullptr);
  EXPECT_EQ(curvature->GetComponent(2, 0), 0.25);
  EXPECT_EQ(curvature->GetComponent(7, 0), -2.0);
  EXPECT_EQ(static_cast<float>(curvature->GetComponent(8, 0)), 3.5e-3f);
  EXPECT_EQ(curvature->GetComponent(4, 0), 0.0); // none given
  EXPECT_EQ(pd->GetArray("confidence")->GetComponent(1, 0), 0.75);
  // PCL's loader (pcl_viewer's) opens it too.
  pcl::PolygonMesh mesh;
  EXPECT_GT(pcl::io::loadPolygonFileVTK(path("l.vtk"), mesh), 0);
  EXPECT_EQ(mesh.cloud.width * mesh.cloud.height, 9u);
}

TEST_F(PolylineIoTest, EmptyListsWriteValidEmptyFiles)
{
  std::string err;
  for (const char* name : {"e.vtk", "e.obj", "e.dxf"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(locus::io::writePolylines(path(name), {}, &err)) << err;
    EXPECT_GT(fs::file_size(path(name)), 0u);
  }
  std::vector<Polyline> back(2);
  ASSERT_TRUE(locus::io::readPolylines(path("e.vtk"), back, &err)) << err;
  EXPECT_TRUE(back.empty());
  back.resize(2);
  ASSERT_TRUE(locus::io::readPolylines(path("e.obj"), back, &err)) << err;
  EXPECT_TRUE(back.empty());
  auto poly = readWithVtk(path("e.vtk"));
  ASSERT_NE(poly, nullptr);
  EXPECT_EQ(poly->GetNumberOfPoints(), 0);
  EXPECT_EQ(poly->GetNumberOfLines(), 0);
  DL_Dxf dxf;
  DxfCollector dxf_in;
  ASSERT_TRUE(dxf.in(path("e.dxf"), &dxf_in));
  EXPECT_TRUE(dxf_in.polylines.empty());
  EXPECT_EQ(dxf_in.layers, (std::vector<std::string>{"0"}));
}

TEST_F(PolylineIoTest, ObjRoundTripAndItsElements)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.obj"), sampleLines(), &err)) << err;
  // Parsed here on its own: `v` lines, then `l` elements (1-based) under `g`.
  std::istringstream in(slurp(path("l.obj")));
  std::string row;
  std::vector<Eigen::Vector3f> v;
  std::vector<std::pair<std::string, std::vector<int>>> elements;
  std::string group;
  while (std::getline(in, row)) {
    std::istringstream r(row);
    std::string key;
    r >> key;
    if (key == "v") {
      Eigen::Vector3f p;
      r >> p.x() >> p.y() >> p.z();
      v.push_back(p);
    } else if (key == "g") {
      r >> group;
    } else if (key == "l") {
      elements.push_back({group, {}});
      for (int i; r >> i;)
        elements.back().second.push_back(i);
    } else {
      EXPECT_TRUE(key.empty() || key[0] == '#') << row;
    }
  }
  ASSERT_EQ(v.size(), 9u);
  EXPECT_EQ(v[8], Eigen::Vector3f(123457.7f, -0.002f, 9.5f));
  ASSERT_EQ(elements.size(), 3u);
  EXPECT_EQ(elements[0].first, "d1_lines");
  EXPECT_EQ(elements[0].second, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(elements[1].first, "d2_lines");
  EXPECT_EQ(elements[1].second, (std::vector<int>{4, 5, 6, 7, 4}));
  EXPECT_EQ(elements[2].first, "family_5");
  EXPECT_EQ(elements[2].second, (std::vector<int>{8, 9}));

  std::vector<Polyline> back;
  ASSERT_TRUE(locus::io::readPolylines(path("l.obj"), back, &err)) << err;
  expectSameLines(drawnLines(), back, false);
  for (std::size_t k = 0; k < back.size(); ++k) {
    EXPECT_EQ(back[k].id, k); // ids by position
    EXPECT_TRUE(back[k].curvature.empty());
  }
}

TEST_F(PolylineIoTest, ObjFromOtherToolsReadsIndexForms)
{
  spit(path("o.obj"),
       "# lines\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\n"
       "g d2_lines\nl 1/1 2/2 3/3 1/1\nl -1 -2\n");
  std::vector<Polyline> back;
  std::string err;
  ASSERT_TRUE(locus::io::readPolylines(path("o.obj"), back, &err)) << err;
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(back[0].closed);
  EXPECT_EQ(back[0].points.size(), 3u);
  EXPECT_EQ(back[0].family, 1);
  EXPECT_FALSE(back[1].closed);
  EXPECT_EQ(back[1].points[0], Eigen::Vector3f(1, 1, 0));
  EXPECT_EQ(back[1].points[1], Eigen::Vector3f(1, 0, 0));
}

TEST_F(PolylineIoTest, DxfIsReadByDxflib)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.dxf"), sampleLines(), &err)) << err;
  EXPECT_NE(slurp(path("l.dxf")).find("AC1009"), std::string::npos);
  DL_Dxf dxf;
  DxfCollector in;
  ASSERT_TRUE(dxf.in(path("l.dxf"), &in));
  EXPECT_EQ(in.layers,
            (std::vector<std::string>{"0", "d1_lines", "d2_lines", "family_5"}));
  EXPECT_EQ(in.other_entities, 0);
  const auto want = drawnLines();
  ASSERT_EQ(in.polylines.size(), want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    SCOPED_TRACE("line " + std::to_string(k));
    const DxfPolyline& got = in.polylines[k];
    EXPECT_EQ(got.layer, locus::io::polylineLayerName(want[k].family));
    EXPECT_EQ(got.flags & 8, 8); // a 3D polyline
    EXPECT_EQ(got.flags & 1, want[k].closed ? 1 : 0);
    const std::size_t n = want[k].points.size();
    ASSERT_EQ(got.vertices.size(), n + (want[k].closed ? 1 : 0));
    for (std::size_t i = 0; i < got.vertices.size(); ++i)
      EXPECT_EQ(got.vertices[i].cast<float>(), want[k].points[i % n]) << i;
  }
}

TEST_F(PolylineIoTest, BadArgumentsAndTargets)
{
  std::string err;
  const auto lines = sampleLines();
  for (const char* name : {"l.ply", "l.txt", "l", "l.dwg"}) {
    EXPECT_FALSE(locus::io::writePolylines(path(name), lines, &err)) << name;
    EXPECT_NE(err.find(".vtk, .obj or .dxf"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(path(name)));
  }
  EXPECT_FALSE(locus::io::writePolylines(path("no/such/folder/l.vtk"), lines, &err));
  EXPECT_NE(err.find("does not exist"), std::string::npos) << err;
  spit(path("file"), "x");
  EXPECT_FALSE(locus::io::writePolylines(path("file/l.obj"), lines, &err));
  fs::create_directories(path("folder.vtk"));
  EXPECT_FALSE(locus::io::writePolylines(path("folder.vtk"), lines, &err));
  EXPECT_NE(err.find("is a folder"), std::string::npos) << err;

  auto bad = lines;
  bad[0].curvature.pop_back();
  EXPECT_FALSE(locus::io::writePolylines(path("b.vtk"), bad, &err));
  EXPECT_NE(err.find("2 curvatures for 3 points"), std::string::npos) << err;
  bad = lines;
  bad[3].confidence = {1.f};
  EXPECT_FALSE(locus::io::writePolylines(path("b.vtk"), bad, &err));
  // VTK's ASCII reader stops at nan: refused there, not where no array is kept.
  bad = lines;
  bad[3].curvature[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(locus::io::writePolylines(path("b.vtk"), bad, &err));
  EXPECT_NE(err.find("polyline 3 has a non-finite curvature at point 1"),
            std::string::npos)
      << err;
  EXPECT_TRUE(locus::io::writePolylines(path("nan.obj"), bad, &err)) << err;
  EXPECT_TRUE(locus::io::writePolylines(path("nan.dxf"), bad, &err)) << err;
  bad = lines;
  bad[0].confidence[0] = -std::numeric_limits<float>::infinity();
  EXPECT_FALSE(locus::io::writePolylines(path("b.vtk"), bad, &err));
  EXPECT_NE(err.find("non-finite confidence at point 0"), std::string::npos) << err;
  bad = lines;
  bad[1].points[2].y() = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(locus::io::writePolylines(path("b.dxf"), bad, &err));
  EXPECT_NE(err.find("polyline 1 has a non-finite point"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(path("b.vtk")));
  EXPECT_FALSE(fs::exists(path("b.dxf")));

  std::vector<Polyline> back;
  EXPECT_FALSE(locus::io::readPolylines(path("l.dxf"), back, &err)); // not read
  EXPECT_FALSE(locus::io::readPolylines(path("missing.vtk"), back, &err));
  EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
}

TEST_F(PolylineIoTest, UnwritableFolders)
{
  std::string err;
  const auto lines = sampleLines();
  // /proc takes no new files, even from root.
  if (fs::is_directory("/proc/self")) {
    for (const char* name :
         {"/proc/locus_polylines.vtk", "/proc/locus_polylines.dxf"}) {
      EXPECT_FALSE(locus::io::writePolylines(name, lines, &err)) << name;
      EXPECT_NE(err.find("cannot open for writing"), std::string::npos) << err;
    }
  }
  // A read-only folder (root writes anyway: then only the check is skipped).
  fs::create_directories(path("ro"));
  fs::permissions(path("ro"), fs::perms::owner_read | fs::perms::owner_exec);
  if (::access(path("ro").c_str(), W_OK) != 0) {
    EXPECT_FALSE(locus::io::writePolylines(path("ro/l.obj"), lines, &err));
    EXPECT_NE(err.find("cannot open for writing"), std::string::npos) << err;
  }
  fs::permissions(path("ro"), fs::perms::owner_all);
  EXPECT_TRUE(fs::is_empty(path("ro")));
}

TEST_F(PolylineIoTest, FullDiskIsAWriteErrorAndTheDeviceStays)
{
  struct stat st
  {
  };
  if (::stat("/dev/full", &st) != 0 || !S_ISCHR(st.st_mode))
    GTEST_SKIP() << "no /dev/full";
  // Many lines, so that the text is larger than any stream buffer.
  std::vector<Polyline> lines(2000, sampleLines()[1]);
  std::string err;
  for (const char* ext : {"vtk", "obj", "dxf"}) {
    // /dev/full has no extension: a symlink gives it one.
    const std::string link = path(std::string("full.") + ext);
    fs::create_symlink("/dev/full", link);
    EXPECT_FALSE(locus::io::writePolylines(link, lines, &err)) << ext;
    EXPECT_NE(err.find("write error"), std::string::npos) << err;
    EXPECT_TRUE(fs::is_symlink(link)) << link; // written in place, not renamed over
    struct stat after
    {
    };
    ASSERT_EQ(::stat("/dev/full", &after), 0);
    EXPECT_TRUE(S_ISCHR(after.st_mode));
    EXPECT_EQ(after.st_rdev, st.st_rdev);
  }
  // Only the three links in the folder: no temporary file left behind.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 3);
}

TEST_F(PolylineIoTest, TruncatedVtkFails)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.vtk"), sampleLines(), &err)) << err;
  const std::string text = slurp(path("l.vtk"));
  {
    QuietPcl quiet;
    for (std::size_t n = 0; n < text.size(); ++n) {
      spit(path("t.vtk"), text.substr(0, n));
      std::vector<Polyline> back;
      EXPECT_FALSE(locus::io::readPolylines(path("t.vtk"), back, &err))
          << "prefix of " << n << " bytes";
    }
  }
  // Messages on the main cases.
  spit(path("t.vtk"), text.substr(0, text.find("LINES")));
  expectReadFails(path("t.vtk"), "truncated");
  spit(path("t.vtk"), text.substr(0, text.find("5 3 4 5")));
  expectReadFails(path("t.vtk"), "truncated: LINES");
  spit(path("t.vtk"), text.substr(0, text.find("confidence 1 9")));
  expectReadFails(path("t.vtk"), "truncated: FIELD FieldData ends after 1 of 3 arrays");
  spit(path("t.vtk"), text.substr(0, text.size() - 1));
  expectReadFails(path("t.vtk"), "truncated");
}

TEST_F(PolylineIoTest, GarbledVtkFails)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.vtk"), sampleLines(), &err)) << err;
  const std::string text = slurp(path("l.vtk"));
  auto replaced = [&text](const std::string& from, const std::string& to) {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  spit(path("g.vtk"), replaced("1 0.1 0", "1 x0.1 0"));
  expectReadFails(path("g.vtk"), "line 7: 'x0.1' is not a number");
  spit(path("g.vtk"), replaced("5 3 4 5 6 3", "5 3 4 5 6 9"));
  expectReadFails(path("g.vtk"), "out of range");
  spit(path("g.vtk"), replaced("LINES 3 13", "LINES 3 12"));
  expectReadFails(path("g.vtk"));
  spit(path("g.vtk"), replaced("POINT_DATA 9", "POINT_DATA 8"));
  expectReadFails(path("g.vtk"), "POINT_DATA 8 for 9 points");
  spit(path("g.vtk"), replaced("ASCII", "BINARY"));
  expectReadFails(path("g.vtk"), "binary");
  spit(path("g.vtk"), replaced("POLYDATA", "UNSTRUCTURED_GRID"));
  expectReadFails(path("g.vtk"), "not POLYDATA");
  spit(path("g.vtk"), replaced("# vtk", "# vtx"));
  expectReadFails(path("g.vtk"), "not a legacy VTK file");
  spit(path("g.vtk"), "");
  expectReadFails(path("g.vtk"), "empty");
  // The family of a line must be an integer.
  std::string t = text;
  const auto at = t.find("LOOKUP_TABLE default\n", t.find("SCALARS family")) + 21;
  t.replace(at, 1, "0.5");
  spit(path("g.vtk"), t);
  expectReadFails(path("g.vtk"), "family of point 0");
}

TEST_F(PolylineIoTest, VtkFromOtherWritersReadsFieldsAndNewLayout)
{
  // VTK 5.1's LINES layout and FIELD arrays (as vtkPolyDataWriter writes).
  spit(path("n.vtk"),
       "# vtk DataFile Version 5.1\nother\nASCII\nDATASET POLYDATA\n"
       "FIELD FieldData 1\nTIME 1 1 double\n0.5\n"
       "POINTS 3 double\n0 0 0 1 0 0 1 1 0\n"
       "LINES 2 4\nOFFSETS vtktypeint64\n0 4\n"
       "CONNECTIVITY vtktypeint64\n0 1 2 0\n"
       "POINT_DATA 3\nFIELD FieldData 2\n"
       "family 1 3 int\n1 1 1\ncurvature 1 3 float\n0.5 nan 2\n");
  std::vector<Polyline> back;
  std::string err;
  ASSERT_TRUE(locus::io::readPolylines(path("n.vtk"), back, &err)) << err;
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(back[0].closed);
  EXPECT_EQ(back[0].family, 1);
  EXPECT_EQ(back[0].id, 0u);
  ASSERT_EQ(back[0].curvature.size(), 3u);
  EXPECT_TRUE(std::isnan(back[0].curvature[1]));
  EXPECT_TRUE(back[0].confidence.empty());
}

TEST_F(PolylineIoTest, TruncatedOrGarbledObjFails)
{
  std::string err;
  ASSERT_TRUE(locus::io::writePolylines(path("l.obj"), sampleLines(), &err)) << err;
  const std::string text = slurp(path("l.obj"));
  {
    QuietPcl quiet;
    for (std::size_t n = text.find('\n') + 1; n < text.size(); ++n) {
      spit(path("t.obj"), text.substr(0, n));
      std::vector<Polyline> back;
      EXPECT_FALSE(locus::io::readPolylines(path("t.obj"), back, &err))
          << "prefix of " << n << " bytes";
    }
  }
  spit(path("t.obj"), text.substr(0, text.find("g d2_lines")));
  expectReadFails(path("t.obj"), "truncated: the header states 3 lines and 9 vertices");
  spit(path("t.obj"), text.substr(0, 20));
  expectReadFails(path("t.obj"), "truncated LOCUS header");
  spit(path("g.obj"), "v 0 0 0\nv 1 0 0\nl 1 3\n");
  expectReadFails(path("g.obj"), "line 3: vertex index 3 out of range");
  spit(path("g.obj"), "v 0 0 0\nv 1 0 0\nl 1\n");
  expectReadFails(path("g.obj"), "needs two vertices");
  spit(path("g.obj"), "v 0 0\nv 1 0 0\n");
  expectReadFails(path("g.obj"), "line 1: a vertex needs three finite coordinates");
  spit(path("g.obj"), "v 0 0 0\nv 1 0 0\nl 1 two\n");
  expectReadFails(path("g.obj"), "'two' is not a vertex index");
}
