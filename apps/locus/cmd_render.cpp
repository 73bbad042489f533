// locus render IN OUT.png: a picture of a cloud coloured by curvature, with
// lines of curvature and a mesh over it (VTK off-screen; modules/render).
#include "app.h"
#include "chain.h"
#include "render_pictures.h"

#include <locus/io/cloud_io.h>
#include <locus/io/polyline_io.h>
#include <locus/render/render.h>

#include <cstdio>
#include <memory>
#include <regex>

namespace locus {
namespace app {

namespace {

struct RenderCommand
{
  std::string input, output, lines, mesh;
  std::string color, view{"iso"}, size, up{"z"};
  render::RenderOptions options;
  Common common;
};

/// "WxH" into the options' size.
void
parseSize(const std::string& size, render::RenderOptions& options)
{
  std::smatch m;
  if (!std::regex_match(size, m, std::regex("([0-9]{1,5})[xX]([0-9]{1,5})")))
    throw UsageError("--size " + size + ": expected WxH, e.g. 1200x900");
  options.width = std::stoi(m[1]);
  options.height = std::stoi(m[2]);
}

/// The options from the flags; `data` decides the default colour field.
void
resolveOptions(RenderCommand& cmd, const io::CloudData& data)
{
  if (!cmd.size.empty())
    parseSize(cmd.size, cmd.options);
  if (cmd.up != "x" && cmd.up != "y" && cmd.up != "z")
    throw UsageError("--up " + cmd.up + ": expected x, y or z");
  cmd.options.up_axis = cmd.up[0] - 'x';
  if (!render::parseView(cmd.view, cmd.options.view))
    throw UsageError("--view " + cmd.view + ": expected iso, top or front");
  if (cmd.color.empty()) { // mean curvature when the cloud has it
    std::vector<double> v;
    cmd.color = io::readField(data.extra, "k1", v) && io::readField(data.extra, "k2", v)
                    ? "mean"
                    : "none";
  }
  if (!render::parseColorField(cmd.color, cmd.options.color))
    throw UsageError("--color " + cmd.color +
                     ": expected k1, k2, mean, gauss, confidence, flags or none");
  std::string why;
  if (!render::validate(cmd.options, &why))
    throw UsageError(why);
}

void
run(RenderCommand& cmd)
{
  applyCommon(cmd.common);
  if (!isPng(cmd.output))
    throw UsageError(cmd.output + ": the picture must be a .png");
  io::CloudData data = readInput(cmd.input, cmd.common);
  resolveOptions(cmd, data);
  Picture picture;
  picture.setCloud(data, cmd.options.color, cmd.input);
  if (!cmd.lines.empty())
    picture.readLines(cmd.lines, cmd.common.shift);
  if (!cmd.mesh.empty()) { // the cloud then only colours the mesh
    picture.readMesh(cmd.mesh, cmd.common.shift);
    picture.drawPoints(false);
  } else if (!data.faces.empty())
    picture.meshOfInput(data);
  const OutputGuard output_guard(cmd.output); // its temporary file, if stopped
  const render::RenderReport r = picture.write(cmd.output, cmd.options);
  if (!cmd.common.quiet)
    std::printf("%s: %zu points, %zu lines, %zu faces; %s in [%.6g, %.6g]\n",
                cmd.output.c_str(),
                r.points,
                r.lines,
                r.faces,
                render::colorFieldName(cmd.options.color),
                r.range_low,
                r.range_high);
  writeReport(cmd.common,
              {{"command", "render"},
               {"input", cmd.input},
               {"output", cmd.output},
               {"success", true},
               {"color", render::colorFieldName(cmd.options.color)},
               {"view", render::viewName(cmd.options.view)},
               {"width", cmd.options.width},
               {"height", cmd.options.height},
               {"points", r.points},
               {"lines", r.lines},
               {"faces", r.faces},
               {"range", {r.range_low, r.range_high}},
               {"point_size", r.point_size},
               {"started_xvfb", r.started_xvfb}});
}

} // namespace

void
registerRender(CLI::App& root, Action& action)
{
  auto cmd = std::make_shared<RenderCommand>();
  CLI::App* sub = root.add_subcommand(
      "render",
      "a PNG of a cloud coloured by curvature, with lines and a mesh over it (VTK "
      "off screen; starts Xvfb when there is no display)");
  sub->add_option(
         "IN", cmd->input, "cloud (a LOCUS curvature.pcd for the colours), or a mesh")
      ->required();
  sub->add_option("OUT", cmd->output, "the picture (.png)")->required();
  sub->add_option("--color",
                  cmd->color,
                  "k1, k2, mean, gauss, confidence, flags or none (default: mean when "
                  "IN has k1 and k2, else none)");
  sub->add_option(
      "--lines", cmd->lines, "lines of curvature (.vtk or .obj) over the cloud");
  sub->add_option(
      "--mesh", cmd->mesh, "a mesh (.ply, .obj or .vtk), drawn with its edges");
  sub->add_option("--view", cmd->view, "iso, top or front")->default_val("iso");
  sub->add_option("--up", cmd->up, "the axis pointing up: x, y or z")->default_val("z");
  sub->add_option("--size", cmd->size, "WxH in pixels (default 1200x900)");
  sub->add_option("--point-size",
                  cmd->options.point_size,
                  "point size in pixels (default: from the size and the point count)");
  sub->add_option(
         "--percentiles",
         [cmd](const CLI::results_t& v) {
           cmd->options.low_percentile = std::stod(v[0]);
           cmd->options.high_percentile = std::stod(v[1]);
           return true;
         },
         "the colour range: percentiles LOW HIGH of the values (default 2 98)")
      ->expected(2)
      ->type_name("LOW HIGH");
  sub->add_flag(
      "--no-colour-bar",
      [cmd](std::int64_t) { cmd->options.colour_bar = false; },
      "no colour bar");
  sub->add_flag(
      "--no-edges",
      [cmd](std::int64_t) { cmd->options.mesh_edges = false; },
      "the mesh without its edges");
  addCommonOptions(*sub, cmd->common);
  sub->callback([cmd, &action]() { action = [cmd]() { run(*cmd); }; });
}

} // namespace app
} // namespace locus
