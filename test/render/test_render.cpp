// Tests of modules/render: the pictures are not blank, their colours follow
// a known curvature (the torus's k2 and mean curvature differ between the
// outer and the inner equator, k1 = 1/r does not), lines get their family's
// colour, meshes show their edges; bad scenes and paths fail cleanly.
#include <locus/render/render.h>

#include "locus_test_support.h"

#include <pcl/conversions.h>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>

#include <gtest/gtest.h>

#include <filesystem>

namespace {

namespace fs = std::filesystem;
using locus::render::ColorField;
using Rgb = std::array<int, 3>;

/// A decoded PNG.
struct Image
{
  int width{0}, height{0};
  std::vector<Rgb> pixels; ///< row 0 at the bottom (VTK's order)
  Rgb at(int x, int y) const { return pixels[static_cast<std::size_t>(y * width + x)]; }
};

Image
readPng(const std::string& path)
{
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* data = reader->GetOutput();
  Image image;
  int dims[3];
  data->GetDimensions(dims);
  image.width = dims[0];
  image.height = dims[1];
  const int channels = data->GetNumberOfScalarComponents();
  const auto* p = static_cast<const unsigned char*>(data->GetScalarPointer());
  for (int i = 0; i < image.width * image.height; ++i, p += channels)
    image.pixels.push_back({p[0], p[1], p[2]});
  return image;
}

bool
white(const Rgb& c)
{
  return c[0] > 245 && c[1] > 245 && c[2] > 245;
}

fs::path
scratch(const std::string& name)
{
  const fs::path dir = fs::temp_directory_path() / "locus_render_test";
  fs::create_directories(dir);
  return dir / name;
}

/// The clean torus (R = 1, r = 0.5 about z) with exact k1, k2 as a scene.
struct Torus
{
  locus::synth::SynthCloud synth = locus_test::makeSynth("torus", 20000, 0.0, true);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  std::vector<double> k1, k2;
  Torus()
  {
    for (const auto& p : synth.points) {
      cloud->push_back(pcl::PointXYZ(static_cast<float>(p.position.x()),
                                     static_cast<float>(p.position.y()),
                                     static_cast<float>(p.position.z())));
      k1.push_back(p.truth.k1);
      k2.push_back(p.truth.k2);
    }
  }
};

/// Renders the torus from the top, coloured by `values`; returns the colours
/// a few pixels inside the inner and the outer equator on the left of the
/// middle row.
std::pair<Rgb, Rgb>
equators(const Torus& torus, const std::vector<double>& values, ColorField field)
{
  locus::render::Scene scene;
  scene.cloud = torus.cloud;
  scene.values = values;
  locus::render::RenderOptions options;
  options.color = field;
  options.view = locus::render::View::Top;
  options.width = options.height = 400;
  options.colour_bar = false;
  options.point_size = 2.0; // flat, unlit squares: the map's own colours
  const std::string path =
      scratch(std::string("torus_") + colorFieldName(field) + ".png");
  locus::render::RenderReport report;
  EXPECT_TRUE(locus::render::renderPng(scene, options, path, report)) << report.message;
  const Image image = readPng(path);
  const int y = image.height / 2;
  int inner = image.width / 2, outer = 0;
  while (inner > 0 && white(image.at(inner, y)))
    --inner; // from the hole outwards: the inner equator
  while (outer < image.width && white(image.at(outer, y)))
    ++outer; // from the left edge inwards: the outer equator
  EXPECT_GT(inner - outer, 40) << "the tube is wide in the picture";
  return {image.at(inner - 3, y), image.at(outer + 3, y)};
}

TEST(Render, ColoursFollowTheTorusK2)
{
  const Torus torus;
  const auto [inner, outer] = equators(torus, torus.k2, ColorField::K2);
  // k2 = -1/(R - r) < 0 inside (blue), +1/(R + r) > 0 outside (red).
  EXPECT_GT(inner[2], inner[0] + 40);
  EXPECT_GT(outer[0], outer[2] + 20);
}

TEST(Render, ColoursFollowTheTorusMeanCurvature)
{
  const Torus torus;
  std::vector<double> mean(torus.k1.size());
  for (std::size_t i = 0; i < mean.size(); ++i)
    mean[i] = 0.5 * (torus.k1[i] + torus.k2[i]);
  const auto [inner, outer] = equators(torus, mean, ColorField::Mean);
  // H = 2/3 inside, 4/3 outside (both positive): the low and the high end.
  EXPECT_GT(inner[2] - inner[0], 40);
  EXPECT_GT(outer[0] - outer[2], 40);
}

TEST(Render, ConstantK1IsOneColour)
{
  const Torus torus;
  const auto [inner, outer] = equators(torus, torus.k1, ColorField::K1);
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(inner[c], outer[c], 40) << "k1 = 1/r on both equators";
}

TEST(Render, PointsWithNormalsAreLitLikeASurface)
{
  const Torus torus; // exact normals: makeSynth(..., true)
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  for (const auto& p : torus.synth.points)
    normals->push_back(pcl::Normal(static_cast<float>(p.normal.x()),
                                   static_cast<float>(p.normal.y()),
                                   static_cast<float>(p.normal.z())));
  locus::render::Scene scene;
  scene.cloud = torus.cloud;
  scene.normals = normals;
  locus::render::RenderOptions options;
  options.view = locus::render::View::Top;
  options.width = options.height = 400;
  const std::string path = scratch("torus_lit.png");
  locus::render::RenderReport report;
  ASSERT_TRUE(locus::render::renderPng(scene, options, path, report)) << report.message;
  const Image image = readPng(path);
  const int y = image.height / 2;
  int inner = image.width / 2, outer = 0;
  while (inner > 0 && white(image.at(inner, y)))
    --inner;
  while (outer < image.width && white(image.at(outer, y)))
    ++outer;
  ASSERT_GT(inner - outer, 40);
  // The tube's crest faces the camera (bright); at the outer equator the
  // surface is seen edge-on (dark). Unlit points would be one grey.
  const Rgb crest = image.at((inner + outer) / 2, y);
  const Rgb rim = image.at(outer + 2, y);
  EXPECT_GT(crest[0], rim[0] + 30) << "crest " << crest[0] << ", rim " << rim[0];
}

/// The bounding box (width, height) in pixels of the picture's non-white
/// pixels.
std::pair<int, int>
drawnExtent(const Image& image)
{
  int x0 = image.width, x1 = -1, y0 = image.height, y1 = -1;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (!white(image.at(x, y))) {
        x0 = std::min(x0, x), x1 = std::max(x1, x);
        y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
  return {x1 - x0 + 1, y1 - y0 + 1};
}

TEST(Render, UpAxisTurnsTheView)
{
  // A thin rod along y: with y up the front view shows it standing; with z
  // up the front view looks along y, down the rod.
  locus::render::Scene scene;
  pcl::PointCloud<pcl::PointXYZ>::Ptr rod(new pcl::PointCloud<pcl::PointXYZ>);
  for (int i = 0; i < 400; ++i)
    rod->push_back(pcl::PointXYZ(0.01f * (i % 3), 0.0025f * i, 0.01f * (i % 5)));
  scene.cloud = rod;
  locus::render::RenderOptions options;
  options.view = locus::render::View::Front;
  options.width = options.height = 300;
  options.point_size = 3.0;
  locus::render::RenderReport report;
  options.up_axis = 1;
  const std::string y_up = scratch("rod_y_up.png");
  ASSERT_TRUE(locus::render::renderPng(scene, options, y_up, report)) << report.message;
  const auto [w1, h1] = drawnExtent(readPng(y_up));
  EXPECT_GT(h1, 4 * w1) << w1 << " x " << h1;
  options.up_axis = 2;
  const std::string z_up = scratch("rod_z_up.png");
  ASSERT_TRUE(locus::render::renderPng(scene, options, z_up, report)) << report.message;
  const auto [w2, h2] = drawnExtent(readPng(z_up));
  EXPECT_LT(h2, 2 * w2) << w2 << " x " << h2;
  options.up_axis = 3;
  EXPECT_FALSE(locus::render::renderPng(scene, options, z_up, report));
}

/// Counts the pixels within `tolerance` of `colour`.
std::size_t
count(const Image& image, const std::array<std::uint8_t, 3>& colour, int tolerance = 30)
{
  std::size_t n = 0;
  for (const Rgb& p : image.pixels)
    if (std::abs(p[0] - colour[0]) <= tolerance &&
        std::abs(p[1] - colour[1]) <= tolerance &&
        std::abs(p[2] - colour[2]) <= tolerance)
      ++n;
  return n;
}

TEST(Render, LinesHaveTheirFamilysColour)
{
  locus::render::Scene scene;
  for (int i = 0; i < 10; ++i) { // a grid: family 0 along x, family 1 along y
    locus::io::Polyline a, b;
    a.family = 0;
    b.family = 1;
    for (int j = 0; j <= 20; ++j) {
      a.points.emplace_back(0.05f * j, 0.1f * i, 0.f);
      b.points.emplace_back(0.1f * i, 0.05f * j, 0.f);
    }
    scene.lines.push_back(a);
    scene.lines.push_back(b);
  }
  locus::render::RenderOptions options;
  options.view = locus::render::View::Top;
  options.width = options.height = 300;
  const std::string path = scratch("lines.png").string();
  locus::render::RenderReport report;
  ASSERT_TRUE(locus::render::renderPng(scene, options, path, report)) << report.message;
  EXPECT_EQ(report.lines, 20u);
  const Image image = readPng(path);
  EXPECT_GT(count(image, locus::render::lineColour(0)), 500u);
  EXPECT_GT(count(image, locus::render::lineColour(1)), 500u);
}

TEST(Render, MeshShowsFacesAndEdges)
{
  pcl::PointCloud<pcl::PointXYZ> grid;
  pcl::PolygonMesh mesh;
  const int n = 6;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j)
      grid.push_back(pcl::PointXYZ(float(i), float(j), 0.f));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      pcl::Vertices quad;
      const auto v = [n](int a, int b) { return pcl::index_t(a * (n + 1) + b); };
      quad.vertices = {v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)};
      mesh.polygons.push_back(quad);
    }
  pcl::toPCLPointCloud2(grid, mesh.cloud);
  locus::render::Scene scene;
  scene.mesh = &mesh;
  locus::render::RenderOptions options;
  options.view = locus::render::View::Top;
  options.width = options.height = 300;
  const std::string path = scratch("mesh.png").string();
  locus::render::RenderReport report;
  ASSERT_TRUE(locus::render::renderPng(scene, options, path, report)) << report.message;
  EXPECT_EQ(report.faces, 36u);
  const Image image = readPng(path);
  std::size_t dark = 0, face = 0, background = 0;
  for (const Rgb& p : image.pixels) {
    if (white(p))
      ++background;
    else if (p[0] < 90)
      ++dark; // an edge
    else
      ++face;
  }
  EXPECT_GT(face, image.pixels.size() / 4) << "not blank";
  EXPECT_GT(dark, 1500u) << "7 + 7 edge lines of the grid";
  EXPECT_GT(background, 1000u);
}

TEST(Render, BadScenesAndPathsFailCleanly)
{
  locus::render::Scene empty;
  locus::render::RenderOptions options;
  locus::render::RenderReport report;
  const fs::path path = scratch("never.png");
  fs::remove(path);
  EXPECT_FALSE(locus::render::renderPng(empty, options, path.string(), report));
  EXPECT_NE(report.message.find("nothing to draw"), std::string::npos);
  const Torus torus;
  locus::render::Scene scene;
  scene.cloud = torus.cloud;
  options.color = ColorField::K2; // but no values
  EXPECT_FALSE(locus::render::renderPng(scene, options, path.string(), report));
  options.color = ColorField::None;
  options.width = 0;
  EXPECT_FALSE(locus::render::renderPng(scene, options, path.string(), report));
  EXPECT_NE(report.message.find("width"), std::string::npos);
  EXPECT_FALSE(fs::exists(path));
  options.width = 100;
  EXPECT_FALSE(
      locus::render::renderPng(scene, options, "/nonexistent/dir/x.png", report));
  EXPECT_FALSE(report.message.empty());
  std::vector<double> nan(torus.cloud->size(), std::nan(""));
  scene.values = nan;
  options.color = ColorField::Mean;
  EXPECT_FALSE(locus::render::renderPng(scene, options, path.string(), report));
  EXPECT_FALSE(fs::exists(path));
}

TEST(Render, RobustRangeIgnoresWildValues)
{
  std::vector<double> v(1000);
  for (std::size_t i = 0; i < v.size(); ++i)
    v[i] = 1.0 + 0.001 * static_cast<double>(i);
  v[3] = 1e9;
  v[4] = std::nan("");
  locus::render::RenderOptions options;
  double low = 0, high = 0;
  ASSERT_TRUE(locus::render::robustRange(v, options, low, high));
  EXPECT_NEAR(low, 1.02, 0.005);
  EXPECT_NEAR(high, 1.98, 0.005);
  for (auto& x : v)
    x -= 1.5; // straddles zero: symmetric
  ASSERT_TRUE(locus::render::robustRange(v, options, low, high));
  EXPECT_DOUBLE_EQ(low, -high);
  std::vector<double> constant(10, 2.0);
  ASSERT_TRUE(locus::render::robustRange(constant, options, low, high));
  EXPECT_LT(low, 2.0);
  EXPECT_GT(high, 2.0);
  EXPECT_FALSE(locus::render::robustRange({std::nan("")}, options, low, high));
}

TEST(Render, FieldValuesNameWhatIsMissing)
{
  pcl::PointCloud<pcl::PointXYZ> xyz(3, 1);
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(xyz, blob);
  std::vector<double> values;
  std::string error;
  EXPECT_FALSE(locus::render::fieldValues(blob, ColorField::Mean, values, &error));
  EXPECT_NE(error.find("k1"), std::string::npos);
  EXPECT_TRUE(locus::render::fieldValues(blob, ColorField::None, values, &error));
  locus::render::ColorField f;
  EXPECT_TRUE(locus::render::parseColorField("gauss", f));
  EXPECT_EQ(f, ColorField::Gauss);
  EXPECT_FALSE(locus::render::parseColorField("curvy", f));
}

} // namespace
