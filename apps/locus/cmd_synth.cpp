// locus synth SHAPE OUT and locus eval EST GT.
#include "app.h"

#include <locus/synth/ground_truth_io.h>
#include <locus/synth/mesh_shape.h>

#include <cmath>
#include <cstdio>

namespace locus {
namespace app {

namespace {

/// Parses "0.25h", "0.01diag", "0.003abs" or a bare number (in h).
void
parseLength(const std::string& text, double& value, synth::LengthUnit& unit)
{
  std::size_t end = 0;
  try {
    value = std::stod(text, &end);
  } catch (const std::exception&) {
    throw UsageError("--noise '" + text +
                     "': expected a number with an optional h, diag or abs");
  }
  const std::string suffix = text.substr(end);
  if (suffix.empty() || suffix == "h")
    unit = synth::LengthUnit::Spacing;
  else if (suffix == "diag" || suffix == "d")
    unit = synth::LengthUnit::Diagonal;
  else if (suffix == "abs")
    unit = synth::LengthUnit::Absolute;
  else
    throw UsageError("--noise '" + text + "': unknown unit '" + suffix +
                     "' (h, diag or abs)");
  if (!std::isfinite(value) || value < 0)
    throw UsageError("--noise '" + text + "': must be finite and >= 0");
}

/// The mesh shape of `path`; `params` may set crease_angle (degrees) and band
/// (absolute); any other key is a usage error.
synth::Shape::Ptr
meshShape(const std::string& path, const std::map<std::string, double>& params)
{
  synth::MeshShapeOptions o;
  for (const auto& [key, value] : params) {
    if (key == "crease_angle")
      o.crease_angle = value;
    else if (key == "band")
      o.band = value;
    else
      throw UsageError("--param " + key + ": a mesh has crease_angle and band");
  }
  std::string err;
  if (!synth::validate(o, &err))
    throw UsageError("--param: " + err);
  auto shape = synth::readMeshShape(path, o, &err);
  if (!shape)
    throw Error(err);
  return shape;
}

} // namespace

void
registerSynth(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string shape, output, noise{"0"};
    std::vector<std::string> params;
    synth::GeneratorOptions gen;
    bool exact_normals{false}, ascii{false};
    Common common;
  };
  auto opt = std::make_shared<Options>();
  std::string names;
  for (const auto& n : synth::shapeNames())
    names += (names.empty() ? "" : ", ") + n;
  CLI::App* cmd = root.add_subcommand("synth",
                                      "sample an analytic test shape or a triangle "
                                      "mesh with exact ground-truth fields");
  cmd->add_option(
         "SHAPE",
         opt->shape,
         "one of: " + names +
             "; or mesh:FILE (a triangle mesh .off/.obj/.ply, sampled by area)")
      ->required();
  cmd->add_option("OUT", opt->output, "output cloud (.pcd .ply); sidecar OUT.json")
      ->required();
  cmd->add_option("--points,-n", opt->gen.points, "surface points")->default_val(20000);
  cmd->add_option("--noise",
                  opt->noise,
                  "Gaussian noise per coordinate: 0.25h, 0.01diag, 0.002abs")
      ->default_val("0");
  cmd->add_option("--outliers",
                  opt->gen.outlier_fraction,
                  "uniform outliers in the bounding box, fraction of --points")
      ->default_val(0.0);
  cmd->add_option(
         "--blobs",
         opt->gen.blob_fraction,
         "structured outliers (dense blobs off the surface), fraction of --points")
      ->default_val(0.0);
  cmd->add_option("--blob-size", opt->gen.blob_size, "points per blob")
      ->default_val(25);
  cmd->add_option("--holes", opt->gen.holes, "number of circular holes")
      ->default_val(0);
  cmd->add_option(
         "--hole-radius", opt->gen.hole_radius, "hole radius, fraction of the diagonal")
      ->default_val(0.05);
  cmd->add_option("--density-variation",
                  opt->gen.density_variation,
                  "density grows along x by the factor 1 + V")
      ->default_val(0.0);
  cmd->add_option("--seed", opt->gen.seed, "random seed")->default_val(7);
  cmd->add_option("--pca-k", opt->gen.pca_k, "neighbours of the PCA normals")
      ->default_val(16);
  cmd->add_flag("--exact-normals",
                opt->exact_normals,
                "write the exact normals instead of PCA normals oriented to the truth");
  cmd->add_option(
      "--param", opt->params, "shape parameter KEY=VALUE (repeatable), e.g. R=1");
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common, /*reads_cloud=*/false);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      std::map<std::string, double> params;
      for (const auto& kv : opt->params) {
        const auto eq = kv.find('=');
        double v = 0;
        try {
          if (eq == std::string::npos)
            throw std::invalid_argument("no =");
          v = std::stod(kv.substr(eq + 1));
        } catch (const std::exception&) {
          throw UsageError("--param '" + kv + "': expected KEY=VALUE");
        }
        params[kv.substr(0, eq)] = v;
      }
      std::string err;
      const bool from_mesh = opt->shape.rfind("mesh:", 0) == 0;
      synth::Shape::Ptr shape;
      if (from_mesh)
        shape = meshShape(opt->shape.substr(5), params);
      else
        shape = synth::makeShape(opt->shape, params, &err);
      if (!shape)
        throw Error(err);
      parseLength(opt->noise, opt->gen.noise, opt->gen.noise_unit);
      opt->gen.normals =
          opt->exact_normals ? synth::NormalMode::Exact : synth::NormalMode::Pca;
      if (opt->gen.points < 10)
        throw UsageError("--points must be at least 10");
      Progress progress(opt->common, "synth");
      synth::SynthCloud cloud;
      try {
        // A mesh's near-edge band is 2 h of its sampling unless given.
        const auto* mesh = dynamic_cast<const synth::MeshShape*>(shape.get());
        cloud = mesh && !params.count("band")
                    ? synth::generateMeshCloud(*mesh, opt->gen)
                    : synth::generate(*shape, opt->gen);
      } catch (const std::exception& e) {
        throw Error(e.what());
      }
      if (!synth::writeGroundTruth(opt->output, cloud, &err, !opt->ascii))
        throw Error(err);
      progress.done();
      std::size_t outliers = 0;
      for (const auto& p : cloud.points)
        outliers += p.outlier ? 1 : 0;
      std::printf("%s: %zu points (%zu outliers) of %s, h = %g, diagonal = %g, noise "
                  "sigma = %g\n",
                  opt->output.c_str(),
                  cloud.points.size(),
                  outliers,
                  shape->name().c_str(),
                  cloud.spacing,
                  cloud.diagonal,
                  cloud.noise_sigma);
      nlohmann::json report = {{"command", "synth"},
                               {"output", opt->output},
                               {"sidecar", opt->output + ".json"},
                               {"shape", shape->name()},
                               {"parameters", cloud.parameters},
                               {"points", cloud.points.size()},
                               {"outliers", outliers},
                               {"spacing", cloud.spacing},
                               {"diagonal", cloud.diagonal},
                               {"noise_sigma", cloud.noise_sigma},
                               {"seed", opt->gen.seed}};
      writeReport(opt->common, report);
    };
  });
}

void
registerEval(CLI::App& root, Action& action)
{
  struct Options
  {
    std::string estimate, truth, removed;
    Common common;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = root.add_subcommand(
      "eval",
      "score an estimate (any method's) against the ground truth of 'locus synth'");
  cmd->add_option("EST",
                  opt->estimate,
                  "the estimate: a cloud with k1 k2 d1_* (or pc1 pc2 "
                  "principal_curvature_*), or fewer points")
      ->required();
  cmd->add_option("GT", opt->truth, "the ground-truth cloud written by 'locus synth'")
      ->required();
  cmd->add_option("--removed-indices",
                  opt->removed,
                  "file of removed 0-based input indices (one per line)");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() {
    action = [opt]() {
      applyCommon(opt->common);
      std::string err;
      synth::GroundTruth gt;
      if (!synth::readGroundTruth(opt->truth, gt, &err))
        throw Error(err);
      // A lines file (locus lines): the line metrics.
      const io::Format format = io::formatFromPath(opt->estimate);
      if (format == io::Format::Vtk || format == io::Format::Obj) {
        nlohmann::json report = {{"command", "eval"},
                                 {"estimate", opt->estimate},
                                 {"ground_truth", opt->truth},
                                 {"shape", gt.shape->name()}};
        if (evaluateLinesFile(opt->estimate, gt, Eigen::Vector3d::Zero(), report)) {
          writeReport(opt->common, report);
          return;
        }
      }
      // A mesh file (locus mesh, or any .ply/.obj/.vtk with faces).
      if (format == io::Format::Vtk || format == io::Format::Obj ||
          format == io::Format::Ply) {
        nlohmann::json report = {{"command", "eval"},
                                 {"estimate", opt->estimate},
                                 {"ground_truth", opt->truth},
                                 {"shape", gt.shape->name()}};
        if (evaluateMeshFile(opt->estimate, gt, Eigen::Vector3d::Zero(), report)) {
          writeReport(opt->common, report);
          return;
        }
        if (format == io::Format::Vtk)
          throw Error(opt->estimate + ": no polylines or faces to score");
      }
      const io::CloudData est = readInput(opt->estimate, opt->common);
      std::vector<std::uint32_t> removed;
      if (!opt->removed.empty() && !synth::readIndexFile(opt->removed, removed, &err))
        throw Error(err);
      synth::Evaluation ev;
      if (!synth::evaluate(
              gt, est, opt->removed.empty() ? nullptr : &removed, ev, &err))
        throw Error(opt->estimate + ": " + err);
      nlohmann::json report = {{"command", "eval"},
                               {"estimate", opt->estimate},
                               {"ground_truth", opt->truth},
                               {"shape", gt.shape->name()},
                               {"matching", ev.matching},
                               {"ground_truth_points", ev.ground_truth_points},
                               {"estimate_points", ev.estimate_points}};
      std::printf("| metric | value |\n|---|---|\n");
      std::printf("| points (estimate / truth) | %zu / %zu (matched by %s) |\n",
                  ev.estimate_points,
                  ev.ground_truth_points,
                  ev.matching.c_str());
      auto num = [](double v) {
        return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
      };
      if (ev.has_curvature) {
        const auto& c = ev.curvature;
        std::printf("| curvature relRMS | %.4f |\n", c.rel_rms);
        std::printf(
            "| d1 error (deg) | %.3f (%zu points) |\n", c.d1_error_deg, c.d1_count);
        std::printf("| valid fraction | %.4f |\n", c.valid_fraction);
        report["curvature"] = {{"rel_rms", num(c.rel_rms)},
                               {"d1_error_deg", num(c.d1_error_deg)},
                               {"valid_fraction", num(c.valid_fraction)},
                               {"evaluated", c.evaluated},
                               {"valid", c.valid},
                               {"d1_count", c.d1_count}};
      }
      if (ev.has_outliers) {
        const auto& o = ev.outliers;
        std::printf("| outliers precision / recall / F1 | %.4f / %.4f / %.4f |\n",
                    o.precision,
                    o.recall,
                    o.f1);
        std::printf("| outliers TP / FP / FN / ignored | %zu / %zu / %zu / %zu |\n",
                    o.true_positives,
                    o.false_positives,
                    o.false_negatives,
                    o.ignored);
        report["outliers"] = {{"precision", o.precision},
                              {"recall", o.recall},
                              {"f1", o.f1},
                              {"true_positives", o.true_positives},
                              {"false_positives", o.false_positives},
                              {"false_negatives", o.false_negatives},
                              {"ignored", o.ignored}};
      }
      if (ev.has_positions) {
        std::printf(
            "| RMS distance to surface (input -> estimate) | %.6g -> %.6g (%.1f%% "
            "reduction) |\n",
            ev.rms_before,
            ev.rms_after,
            100.0 * ev.reduction);
        report["positions"] = {{"rms_before", ev.rms_before},
                               {"rms_after", ev.rms_after},
                               {"reduction", ev.reduction}};
      }
      if (ev.has_near_edge) {
        std::printf("| near-edge RMS (input -> estimate) | %.6g -> %.6g |\n",
                    ev.rms_near_edge_before,
                    ev.rms_near_edge_after);
        report["near_edge"] = {{"rms_before", ev.rms_near_edge_before},
                               {"rms_after", ev.rms_near_edge_after}};
      }
      writeReport(opt->common, report);
    };
  });
}

} // namespace app
} // namespace locus
