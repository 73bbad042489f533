// The manifest's cloud-wide values in the stages' options, the chain's reach,
// and the memory check (tiles.h).
#include "tiles.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

namespace locus {
namespace app {

namespace fs = std::filesystem;

const char* const kChains[5] = {
    "curvature", "outliers", "denoise", "directions", "run"};

void
addManifestOption(CLI::App& cmd, std::string& manifest)
{
  cmd.add_option("--manifest",
                 manifest,
                 "a tiled scan's manifest.json (locus tile): the cloud-wide spacing, "
                 "noise scale and component size instead of the input's own; on one "
                 "of its tiles, also the tile's region");
}

namespace {

Eigen::Vector3d
vectorOf(const nlohmann::json& j)
{
  if (!j.is_array() || j.size() != 3)
    throw std::runtime_error("expected [x, y, z]");
  return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

/// The tile's halo box in the input's local frame, its faces at the scan's
/// own ends pushed to infinity.
Eigen::AlignedBox3d
completeRegion(const nlohmann::json& manifest,
               const nlohmann::json& tile,
               const Eigen::Vector3d& shift)
{
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d scan_min = vectorOf(manifest.at("bounds").at("min"));
  const Eigen::Vector3d scan_max = vectorOf(manifest.at("bounds").at("max"));
  Eigen::Vector3d lo = vectorOf(tile.at("halo_min"));
  Eigen::Vector3d hi = vectorOf(tile.at("halo_max"));
  for (int a = 0; a < 3; ++a) {
    lo[a] = lo[a] <= scan_min[a] ? -inf : lo[a] - shift[a];
    hi[a] = hi[a] >= scan_max[a] ? inf : hi[a] - shift[a];
  }
  return Eigen::AlignedBox3d(lo, hi);
}

} // namespace

TileContext
loadTileContext(const std::string& manifest,
                const std::string& input,
                const Eigen::Vector3d& shift)
{
  TileContext tile;
  if (manifest.empty())
    return tile;
  tile.manifest = manifest;
  std::ifstream in(manifest);
  if (!in)
    throw Error("--manifest " + manifest + ": cannot read");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
    if (j.value("format", "") != kManifestFormat)
      throw std::runtime_error("not a locus tile manifest (no \"format\": \"" +
                               std::string(kManifestFormat) + "\")");
    const nlohmann::json& stats = j.at("stats");
    tile.spacing = stats.at("spacing").get<double>();
    tile.clean_spacing = stats.at("clean_spacing").get<double>();
    tile.noise_scale = stats.at("noise_scale").get<double>();
    tile.min_component_points = stats.at("min_component_points").get<std::size_t>();
    if (!(tile.spacing > 0) || !std::isfinite(tile.spacing) ||
        !(tile.clean_spacing > 0) || !std::isfinite(tile.clean_spacing) ||
        !(tile.noise_scale >= 0) || !std::isfinite(tile.noise_scale))
      throw std::runtime_error(
          "its spacing and noise scale must be finite and positive");
    const std::string name = fs::path(input).filename().string();
    for (const auto& t : j.at("tiles"))
      if (t.at("file").get<std::string>() == name) {
        tile.tile = t.at("id").get<int>();
        tile.complete_region = completeRegion(j, t, shift);
      }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error("--manifest " + manifest + ": " + e.what());
  }
  return tile;
}

void
applyTile(const TileContext& tile, RobustCurvatureOptions& options)
{
  if (tile.manifest.empty())
    return;
  if (!(options.spacing > 0))
    options.spacing = tile.spacing;
  // The orientation check ran on the whole cloud (locus tile's noise-scale
  // estimate); a tile of mostly outliers would fail it on its own.
  if (tile.tile >= 0)
    options.max_opposed_normals = 1.0;
}

namespace {

void
setSpacing(double& option, double value)
{
  if (!(option > 0))
    option = value;
}

} // namespace

void
applyTile(const TileContext& tile, IRLSOutlierOptions& options)
{
  if (tile.manifest.empty())
    return;
  // As the filter derives them: its estimate on the raw cloud, its length
  // rules from the points that survive the votes.
  applyTile(tile, options.curvature_options);
  setSpacing(options.spacing, tile.clean_spacing);
  // The size rule: the whole cloud's count, not a fraction of the tile's.
  options.min_component_points =
      std::max(options.min_component_points, tile.min_component_points);
  options.min_component_fraction = 0.0;
  options.complete_region = tile.complete_region;
}

void
applyTile(const TileContext& tile, NormalDenoisingOptions& options, bool after_outliers)
{
  if (tile.manifest.empty())
    return;
  const double spacing = after_outliers ? tile.clean_spacing : tile.spacing;
  setSpacing(options.spacing, spacing);
  setSpacing(options.curvature_options.spacing, spacing);
  applyTile(tile, options.curvature_options);
  if (!(options.noise_scale > 0))
    options.noise_scale = tile.noise_scale;
}

void
applyTile(const TileContext& tile, DirectionFieldOptions& options)
{
  applyTile(tile, options.curvature_options);
}

void
applyTile(const TileContext& tile, PipelineOptions& options)
{
  if (tile.manifest.empty())
    return;
  applyTile(tile, options.outlier_options);
  const double after = options.remove_outliers ? tile.clean_spacing : tile.spacing;
  applyTile(tile, options.denoising_options, options.remove_outliers);
  setSpacing(options.direction_options.curvature_options.spacing,
             options.remove_outliers || options.denoise ? after : tile.spacing);
  applyTile(tile, options.direction_options.curvature_options);
}

nlohmann::json
toJson(const TileContext& tile)
{
  if (tile.manifest.empty())
    return nullptr;
  return {{"manifest", tile.manifest},
          {"tile", tile.tile},
          {"spacing", tile.spacing},
          {"clean_spacing", tile.clean_spacing},
          {"noise_scale", tile.noise_scale},
          {"min_component_points", tile.min_component_points}};
}

namespace {

/// One pass of the estimator: its region (or the boundary test's radius) and
/// the minimum neighbourhood, in h_i.
double
passReach(const RobustCurvatureOptions& o)
{
  const double region = o.select_scale ? o.scale_max_factor : o.region_factor;
  return std::max(region, o.boundary_radius) + 1.0;
}

/// The estimator's values and flags: each pass reads the corrected normals of
/// the previous one over its region; the last pass's umbilic test across
/// scales (the significance rule's only) looks up to umbilic_max_factor.
double
estimatorReach(const RobustCurvatureOptions& o)
{
  const double pass = passReach(o);
  const double test =
      o.umbilic_rule == UmbilicRule::Significance ? o.umbilic_max_factor + 1.0 : 0.0;
  return (o.passes - 1) * pass + std::max(pass, test);
}

double
regionOf(const RobustCurvatureOptions& o)
{
  return o.select_scale ? o.scale_max_factor : o.region_factor;
}

} // namespace

double
chainReach(const std::string& chain,
           const PipelineOptions& options,
           nlohmann::json& reach)
{
  const IRLSOutlierOptions& out = options.outlier_options;
  const NormalDenoisingOptions& den = options.denoising_options;
  const RobustCurvatureOptions& field = options.direction_options.curvature_options;
  // Outliers: each vote round's estimate, then the votes of the fits over
  // their regions. The tools run those estimates without the umbilic test
  // across scales (votesOnly), so it adds no reach.
  const RobustCurvatureOptions votes = out.votesOnly().curvature_options;
  const double outliers =
      out.max_iterations * (estimatorReach(votes) + regionOf(votes));
  // Denoising: each outer iteration's estimate (values only) and the fans over
  // its regions.
  const double denoise = den.outer_iterations * (den.curvature_options.passes *
                                                     passReach(den.curvature_options) +
                                                 regionOf(den.curvature_options));
  std::map<std::string, double> parts;
  if (chain == "curvature")
    parts = {{"curvature", estimatorReach(field)}};
  else if (chain == "outliers")
    parts = {{"outliers", outliers}};
  else if (chain == "denoise")
    parts = {{"denoising", denoise}};
  else if (chain == "directions")
    parts = {{"field", estimatorReach(field)}};
  else if (chain == "run")
    parts = {{"outliers", options.remove_outliers ? outliers : 0.0},
             {"denoising", options.denoise ? denoise : 0.0},
             {"field", estimatorReach(field)}};
  else
    throw UsageError("--chain " + chain +
                     ": expected curvature, outliers, denoise, directions or run");
  double total = 0.0;
  reach = nlohmann::json::object();
  for (const auto& p : parts) {
    reach[p.first] = p.second;
    total += p.second;
  }
  reach["total"] = total;
  return total;
}

namespace {

/// MemAvailable of /proc/meminfo in bytes (0 when unknown).
double
availableMemoryBytes()
{
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb = 0.0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:")
      return kb * 1024.0;
  return 0.0;
}

} // namespace

void
requireMemory(const std::string& input,
              std::size_t points,
              const std::string& stage,
              double limit_gb)
{
  // Peak resident memory at the defaults = a fixed part (the libraries and
  // the process, 64 MiB) + bytes per point, the larger of 1 and 2 threads on
  // the reference torus with 5% outliers (docs/tiles.md, "Memory"): 210k
  // points, and 52.5k for run, lines and mesh. Peaks sampled from VmRSS
  // (bench/peak_rss): `run` resets its high-water mark before each stage,
  // so ru_maxrss misses its peak. A margin of a quarter is added below.
  static const std::map<std::string, double> per_point = {{"normals", 901.0},
                                                          {"curvature", 2468.0},
                                                          {"outliers", 2293.0},
                                                          {"denoise", 3920.0},
                                                          {"directions", 4835.0},
                                                          {"run", 4871.0},
                                                          {"lines", 4766.0},
                                                          {"mesh", 4758.0},
                                                          {"tile", 615.0}};
  constexpr double kFixedBytes = 64.0 * 1024.0 * 1024.0;
  const auto it = per_point.find(stage);
  if (it == per_point.end())
    return;
  const double need = 1.25 * (kFixedBytes + it->second * static_cast<double>(points));
  const double have = limit_gb > 0 ? limit_gb * 1e9 : availableMemoryBytes();
  if (have > 0 && need > have) {
    char line[512];
    std::snprintf(line,
                  sizeof(line),
                  "%s: %zu points need about %.1f GB for %s, more than the %.1f GB %s; "
                  "split the cloud with `locus tile` (docs/tiles.md)",
                  input.c_str(),
                  points,
                  need / 1e9,
                  stage.c_str(),
                  have / 1e9,
                  limit_gb > 0 ? "of --memory-limit" : "available");
    throw Error(line);
  }
}

} // namespace app
} // namespace locus
