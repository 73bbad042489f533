// VTK off-screen rendering of a cloud, its lines and its mesh to PNG
// (render.h).
#include <locus/common/spacing.h>
#include <locus/render/render.h>

#include "display.h"

#include <pcl/common/io.h>
#include <pcl/common/point_tests.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/kdtree/kdtree_flann.h>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkFloatArray.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkOutputWindow.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>

namespace locus {
namespace render {

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

using Rgb = std::array<std::uint8_t, 3>;

vtkSmartPointer<vtkUnsignedCharArray>
colourArray(std::size_t n)
{
  auto colours = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colours->SetNumberOfComponents(3);
  colours->SetName("colours");
  colours->SetNumberOfTuples(static_cast<vtkIdType>(n));
  return colours;
}

void
setColour(vtkUnsignedCharArray& colours, vtkIdType i, const Rgb& c)
{
  colours.SetTypedTuple(i, c.data());
}

/// The direction from the scene towards the camera for `view` with
/// `up_axis` up (not normalised), and the camera's up vector.
Eigen::Vector3d
eyeDirection(View view, int up_axis, Eigen::Vector3d* view_up)
{
  // The axes a, b, u: (x, y, z) with z up, turned cyclically for another up.
  Eigen::Vector3d axis[3];
  for (int k = 0; k < 3; ++k)
    axis[k] = Eigen::Vector3d::Unit((up_axis + 1 + k) % 3);
  const Eigen::Vector3d &a = axis[0], &b = axis[1], &u = axis[2];
  *view_up = u;
  if (view == View::Top) {
    *view_up = b;
    return u;
  }
  if (view == View::Front)
    return -b;
  return a - b + 0.8 * u;
}

/// True when the scene's points carry normals to be lit by.
bool
litPoints(const Scene& scene)
{
  return scene.normals && scene.cloud && scene.normals->size() == scene.cloud->size();
}

/// The finite points of the scene's cloud, coloured by the field (lit by
/// their normals when the scene has them).
vtkSmartPointer<vtkActor>
cloudActor(const Scene& scene,
           const RenderOptions& options,
           double low,
           double high,
           RenderReport& report)
{
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> vertices;
  auto colours = colourArray(0);
  vtkNew<vtkFloatArray> normals;
  normals->SetNumberOfComponents(3);
  const bool lit = litPoints(scene);
  // Points have no back face: each normal is turned towards the camera, so an
  // unoriented or inward normal is lit like an outward one.
  Eigen::Vector3d up;
  const Eigen::Vector3f eye =
      eyeDirection(options.view, options.up_axis, &up).cast<float>();
  const bool coloured = options.color != ColorField::None;
  for (std::size_t i = 0; i < scene.cloud->size(); ++i) {
    const auto& p = (*scene.cloud)[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      continue;
    const vtkIdType id = points->InsertNextPoint(p.x, p.y, p.z);
    vertices->InsertNextCell(1, &id);
    const double v = coloured ? scene.values[i] : 0.0;
    const Rgb c = fieldColour(options.color, v, low, high);
    colours->InsertNextTypedTuple(c.data());
    if (lit) {
      Eigen::Vector3f n = (*scene.normals)[i].getNormalVector3fMap();
      if (!n.allFinite() || !(n.norm() > 0.0f))
        n = eye; // no normal: lit as if facing the camera
      n.normalize();
      if (n.dot(eye) < 0.0f)
        n = -n;
      normals->InsertNextTypedTuple(n.data());
    }
  }
  report.points = static_cast<std::size_t>(points->GetNumberOfPoints());
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  data->SetVerts(vertices);
  data->GetPointData()->SetScalars(colours);
  if (lit)
    data->GetPointData()->SetNormals(normals);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(data);
  mapper->SetColorModeToDirectScalars();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  if (lit) {
    actor->GetProperty()->SetAmbient(0.35);
    actor->GetProperty()->SetDiffuse(0.65);
    actor->GetProperty()->SetSpecular(0.0);
  }
  return actor;
}

/// The mesh's faces, grey or coloured by the nearest cloud point's value,
/// with its edges.
vtkSmartPointer<vtkActor>
meshActor(const Scene& scene,
          const RenderOptions& options,
          double low,
          double high,
          RenderReport& report)
{
  pcl::PointCloud<pcl::PointXYZ> vertices;
  pcl::fromPCLPointCloud2(scene.mesh->cloud, vertices);
  vtkNew<vtkPoints> points;
  for (const auto& p : vertices)
    points->InsertNextPoint(p.x, p.y, p.z);
  vtkNew<vtkCellArray> polys;
  for (const auto& f : scene.mesh->polygons) {
    std::vector<vtkIdType> ids;
    for (const auto v : f.vertices)
      if (static_cast<std::size_t>(v) < vertices.size())
        ids.push_back(static_cast<vtkIdType>(v));
    if (ids.size() >= 3 && ids.size() == f.vertices.size())
      polys->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
  }
  report.faces = static_cast<std::size_t>(polys->GetNumberOfCells());
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  data->SetPolys(polys);
  const bool coloured =
      options.color != ColorField::None && scene.cloud && !scene.values.empty();
  if (coloured) {
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(scene.cloud);
    auto colours = colourArray(vertices.size());
    pcl::Indices k(1);
    std::vector<float> d(1);
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      double v = std::numeric_limits<double>::quiet_NaN();
      if (pcl::isFinite(vertices[i]) && tree.nearestKSearch(vertices[i], 1, k, d) == 1)
        v = scene.values[static_cast<std::size_t>(k[0])];
      setColour(*colours,
                static_cast<vtkIdType>(i),
                fieldColour(options.color, v, low, high));
    }
    data->GetPointData()->SetScalars(colours);
  }
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(data);
  mapper->SetColorModeToDirectScalars();
  mapper->SetScalarVisibility(coloured);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(0.82, 0.82, 0.82);
  actor->GetProperty()->SetAmbient(0.25);
  actor->GetProperty()->SetDiffuse(0.8);
  actor->GetProperty()->SetEdgeVisibility(options.mesh_edges);
  actor->GetProperty()->SetEdgeColor(0.15, 0.15, 0.15);
  actor->GetProperty()->SetLineWidth(1.0f);
  return actor;
}

/// The lines, each family in its colour, moved `lift` towards the camera so
/// the points they lie on do not hide them.
vtkSmartPointer<vtkActor>
linesActor(const Scene& scene,
           const RenderOptions& options,
           const Eigen::Vector3d& lift,
           RenderReport& report)
{
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> cells;
  auto colours = colourArray(0);
  for (const auto& line : scene.lines) {
    std::vector<vtkIdType> ids;
    for (const auto& p : line.points)
      if (p.allFinite()) {
        const Eigen::Vector3d q = p.cast<double>() + lift;
        ids.push_back(points->InsertNextPoint(q.data()));
      }
    if (ids.size() < 2)
      continue;
    cells->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
    const Rgb c = lineColour(line.family);
    colours->InsertNextTypedTuple(c.data());
    ++report.lines;
  }
  vtkNew<vtkPolyData> data;
  data->SetPoints(points);
  data->SetLines(cells);
  data->GetCellData()->SetScalars(colours);
  vtkNew<vtkPolyDataMapper> mapper;
  mapper->SetInputData(data);
  mapper->SetColorModeToDirectScalars();
  mapper->SetScalarModeToUseCellData();
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetLineWidth(static_cast<float>(options.line_width));
  actor->GetProperty()->SetLighting(false);
  return actor;
}

const char*
barTitle(ColorField field)
{
  switch (field) {
  case ColorField::K1:
    return "k1";
  case ColorField::K2:
    return "k2";
  case ColorField::Mean:
    return "mean curvature";
  case ColorField::Gauss:
    return "Gaussian curvature";
  case ColorField::Confidence:
    return "confidence";
  case ColorField::Flags:
    return "flags";
  default:
    return "";
  }
}

/// The share of the picture's height under the shape that holds the colour bar.
constexpr double kBarStrip = 0.16;

/// The colour bar of the field (the flags' classes as a legend).
vtkSmartPointer<vtkScalarBarActor>
colourBar(ColorField field, double low, double high)
{
  vtkNew<vtkLookupTable> table;
  if (field == ColorField::Flags) {
    const std::pair<std::uint32_t, const char*> classes[] = {{0u, "regular"},
                                                             {2u, "umbilic"},
                                                             {18u, "flat"},
                                                             {1u, "boundary"},
                                                             {8u, "not estimated"}};
    table->SetNumberOfTableValues(5);
    table->IndexedLookupOn();
    for (int i = 0; i < 5; ++i) {
      const Rgb c = fieldColour(field, classes[i].first, 0.0, 1.0);
      table->SetTableValue(i, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, 1.0);
      table->SetAnnotation(vtkVariant(i), classes[i].second);
    }
  } else {
    table->SetNumberOfTableValues(256);
    table->SetRange(low, high);
    for (int i = 0; i < 256; ++i) {
      const Rgb c = fieldColour(field, low + (high - low) * i / 255.0, low, high);
      table->SetTableValue(i, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0, 1.0);
    }
  }
  auto bar = vtkSmartPointer<vtkScalarBarActor>::New();
  bar->SetLookupTable(table);
  bar->SetTitle(barTitle(field));
  bar->UnconstrainedFontSizeOn();
  bar->SetNumberOfLabels(5);
  bar->SetLabelFormat("%.3g");
  bar->SetOrientationToHorizontal();
  // In its own strip under the picture (kBarStrip): nothing covers the shape.
  bar->SetPosition(0.2, 0.04);
  bar->SetWidth(0.6);
  bar->SetHeight(0.92);
  for (vtkTextProperty* t : {bar->GetTitleTextProperty(),
                             bar->GetLabelTextProperty(),
                             bar->GetAnnotationTextProperty()}) {
    t->SetColor(0.1, 0.1, 0.1);
    t->SetFontSize(t == bar->GetTitleTextProperty() ? 22 : 18);
    t->BoldOff();
    t->ShadowOff();
    t->ItalicOff();
  }
  return bar;
}

/// Places the camera for `view` (with `up_axis` up) around everything in
/// `renderer`; returns the
/// world size of one pixel at the focal point.
double
placeCamera(vtkRenderer& renderer, View view, int up_axis, int height)
{
  Eigen::Vector3d view_up;
  const Eigen::Vector3d position = eyeDirection(view, up_axis, &view_up);
  vtkCamera* camera = renderer.GetActiveCamera();
  camera->SetFocalPoint(0, 0, 0);
  camera->SetPosition(position.data());
  camera->SetViewUp(view_up.data());
  camera->SetParallelProjection(view != View::Iso);
  renderer.ResetCamera();
  camera->Zoom(view == View::Iso ? 1.25 : 1.15);
  if (view != View::Iso)
    return 2.0 * camera->GetParallelScale() / height;
  const double angle = camera->GetViewAngle() * M_PI / 180.0;
  return 2.0 * camera->GetDistance() * std::tan(0.5 * angle) / height;
}

/// Splats about 3 spacings wide (the surface reads closed), 1 to 12 pixels,
/// unless the options give the size.
void
sizePoints(vtkActor& actor,
           const Scene& scene,
           const RenderOptions& options,
           double pixel,
           RenderReport& report)
{
  double size = options.point_size;
  if (!(size > 0.0)) {
    const double h = meanSpacing(*scene.cloud, 4000);
    size =
        std::isfinite(h) && pixel > 0.0 ? std::clamp(3.0 * h / pixel, 1.0, 12.0) : 2.0;
  }
  report.point_size = size;
  actor.GetProperty()->SetPointSize(static_cast<float>(size));
  // Spheres give unlit points their depth; lit points are flat splats.
  actor.GetProperty()->SetRenderPointsAsSpheres(size >= 3.0 && !litPoints(scene));
}

bool
fail(RenderReport& report, const std::string& why)
{
  report.message = why;
  PCL_ERROR("[locus::render::renderPng] %s\n", why.c_str());
  return false;
}

/// Renders the window into the PNG `path` through a temporary file.
bool
writePng(vtkRenderWindow& window, const std::string& path, RenderReport& report)
{
  namespace fs = std::filesystem;
  window.Render();
  if (kAddressSanitizer)
    detail::keepDriverMapped(); // the driver's globals stay visible to LSan
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(&window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  // Encoded in memory and written here: VTK's writer leaks libpng's structs
  // when it cannot open the file, and this way a full disk is caught too.
  vtkNew<vtkPNGWriter> writer;
  writer->WriteToMemoryOn();
  writer->SetInputConnection(grab->GetOutputPort());
  writer->Write();
  vtkUnsignedCharArray* png = writer->GetResult();
  if (writer->GetErrorCode() != 0 || !png || png->GetNumberOfValues() == 0)
    return fail(report, path + ": cannot encode the picture");
  const fs::path target(path);
  fs::path temp = target;
  temp += ".partial.png";
  std::error_code ec;
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(png->GetPointer(0)),
              static_cast<std::streamsize>(png->GetNumberOfValues()));
    out.close();
    if (!out) {
      fs::remove(temp, ec);
      return fail(report, path + ": cannot write the picture");
    }
  }
  fs::rename(temp, target, ec);
  if (ec) {
    fs::remove(temp, ec);
    return fail(report, path + ": cannot write the picture (" + ec.message() + ")");
  }
  return true;
}

/// Checks the scene and finds the colour range; false with the reason.
bool
prepare(const Scene& scene,
        const RenderOptions& options,
        double& low,
        double& high,
        RenderReport& report)
{
  std::string why;
  if (!validate(options, &why))
    return fail(report, why);
  const bool has_cloud = scene.cloud && !scene.cloud->empty();
  const bool finite_point =
      has_cloud &&
      std::any_of(scene.cloud->begin(), scene.cloud->end(), [](const auto& p) {
        return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
      });
  if (!(finite_point && scene.draw_points) && scene.lines.empty() &&
      !(scene.mesh && !scene.mesh->polygons.empty()))
    return fail(report,
                has_cloud ? "nothing to draw (no finite point, no lines or faces)"
                          : "nothing to draw (no points, lines or faces)");
  low = 0.0;
  high = 1.0;
  if (options.color == ColorField::None)
    return true;
  if (!has_cloud || scene.values.size() != scene.cloud->size())
    return fail(report,
                std::string("colouring by ") + colorFieldName(options.color) +
                    " needs one value per point");
  if (options.color != ColorField::Flags &&
      !robustRange(scene.values, options, low, high))
    return fail(report,
                std::string("no finite ") + colorFieldName(options.color) +
                    " value to colour by");
  report.range_low = low;
  report.range_high = high;
  return true;
}

} // namespace

bool
renderPng(const Scene& scene,
          const RenderOptions& options,
          const std::string& path,
          RenderReport& report)
{
  report = RenderReport();
  double low = 0.0, high = 1.0;
  if (!prepare(scene, options, low, high, report))
    return false;
  std::string why;
  if (!ensureDisplay(&why, &report.started_xvfb))
    return fail(report, why);
  static std::mutex vtk_mutex; // one render at a time: VTK's X state is global
  const std::lock_guard<std::mutex> lock(vtk_mutex);
  vtkObject::GlobalWarningDisplayOff();
  vtkNew<vtkRenderer> renderer;
  renderer->SetBackground(1.0, 1.0, 1.0);
  const bool bar = options.colour_bar && options.color != ColorField::None;
  const double strip = bar ? kBarStrip : 0.0;
  renderer->SetViewport(0.0, strip, 1.0, 1.0);
  vtkSmartPointer<vtkActor> points;
  if (scene.cloud && !scene.cloud->empty() && scene.draw_points) {
    points = cloudActor(scene, options, low, high, report);
    renderer->AddActor(points);
  }
  if (scene.mesh && !scene.mesh->polygons.empty())
    renderer->AddActor(meshActor(scene, options, low, high, report));
  if (renderer->GetActors()->GetNumberOfItems() == 0) // lines alone
    renderer->AddActor(linesActor(scene, options, Eigen::Vector3d::Zero(), report));
  const int shape_height =
      static_cast<int>(std::lround(options.height * (1.0 - strip)));
  const double pixel =
      placeCamera(*renderer, options.view, options.up_axis, shape_height);
  if (points)
    sizePoints(*points, scene, options, pixel, report);
  if (!scene.lines.empty() && report.lines == 0) {
    double eye[3], focus[3];
    renderer->GetActiveCamera()->GetPosition(eye);
    renderer->GetActiveCamera()->GetFocalPoint(focus);
    const Eigen::Vector3d towards = (Eigen::Vector3d(eye[0], eye[1], eye[2]) -
                                     Eigen::Vector3d(focus[0], focus[1], focus[2]))
                                        .normalized();
    const double lift = (0.5 * report.point_size + options.line_width) * pixel;
    renderer->AddActor(linesActor(scene, options, lift * towards, report));
  }
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetMultiSamples(0);
  window->SetSize(options.width, options.height);
  window->AddRenderer(renderer);
  vtkNew<vtkRenderer> legend;
  if (bar) {
    legend->SetBackground(1.0, 1.0, 1.0);
    legend->SetViewport(0.0, 0.0, 1.0, strip);
    legend->AddActor2D(colourBar(options.color, low, high));
    window->AddRenderer(legend);
  }
  return writePng(*window, path, report);
}

} // namespace render
} // namespace locus
