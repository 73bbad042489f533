// locus tile IN OUTDIR --size S: a scan split into tiles with halos and a
// manifest, for a scheduler; locus merge MANIFEST OUT: each point's result
// from the tile that owns it (docs/tiles.md).
#include "app.h"
#include "tiles.h"

#include <locus/common/spacing.h>
#include <locus/filters/normal_driven_denoising.h>

#include <pcl/common/io.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace locus {
namespace app {

namespace fs = std::filesystem;

namespace {

/// h_i against h: the halo in scene units is the reach (in h_i) times h
/// times this margin, so that sparser parts of a scan are still covered.
constexpr double kDensityMargin = 1.5;
/// Centres of the noise-scale estimate (estimateDenoisingNoiseScale).
constexpr std::size_t kNoiseCentres = 20000;

struct TileOptions
{
  std::string input, outdir;
  double size{0.0};
  double halo{-1.0}; ///< < 0: the chain's reach
  std::string chain{"run"};
  bool force{false};
  Common common;
};

/// The grid of cells of side `size` over the finite points' bounds.
struct Grid
{
  Eigen::Vector3d origin{Eigen::Vector3d::Zero()}; ///< local frame
  Eigen::AlignedBox3d bounds;                      ///< the finite points'
  double size{1.0};
  Eigen::Vector3i cells{Eigen::Vector3i::Ones()};
  long linear(const Eigen::Vector3i& c) const
  {
    return (static_cast<long>(c.z()) * cells.y() + c.y()) * cells.x() + c.x();
  }
  int axis(double q, int a) const
  {
    const double c = std::floor(q / size);
    return static_cast<int>(std::clamp(c, 0.0, static_cast<double>(cells[a] - 1)));
  }
};

Grid
makeGrid(const pcl::PointCloud<pcl::PointNormal>& cloud, double size)
{
  Eigen::AlignedBox3d box;
  for (const auto& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      box.extend(p.getVector3fMap().cast<double>());
  if (box.isEmpty())
    throw Error("no finite point to tile");
  Grid grid;
  grid.origin = box.min();
  grid.bounds = box;
  grid.size = size;
  double total = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double n = std::max(1.0, std::ceil(box.sizes()[a] / size));
    total *= n;
    if (total > 1e6)
      throw UsageError("--size " + std::to_string(size) +
                       " makes more than a million cells; choose a larger size");
    grid.cells[a] = static_cast<int>(n);
  }
  return grid;
}

/// Per tile (non-empty cell, in cell order): its cell and its points (owned
/// and halo, in input order).
struct Tiling
{
  std::vector<Eigen::Vector3i> cell;
  std::vector<std::vector<std::uint32_t>> points;
  std::vector<std::vector<std::uint8_t>> owned;
};

Tiling
assignPoints(const pcl::PointCloud<pcl::PointNormal>& cloud,
             const Grid& grid,
             double halo)
{
  const std::size_t n = cloud.size();
  std::vector<long> owner(n, -1);
  std::set<long> used;
  auto local = [&](std::size_t i) {
    return Eigen::Vector3d(cloud[i].getVector3fMap().cast<double>() - grid.origin);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = cloud[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      continue;
    const Eigen::Vector3d q = local(i);
    owner[i] =
        grid.linear({grid.axis(q.x(), 0), grid.axis(q.y(), 1), grid.axis(q.z(), 2)});
    used.insert(owner[i]);
  }
  Tiling tiling;
  std::map<long, std::size_t> id;
  for (long c : used) {
    id[c] = tiling.cell.size();
    const long xy = static_cast<long>(grid.cells.x()) * grid.cells.y();
    tiling.cell.emplace_back(static_cast<int>(c % grid.cells.x()),
                             static_cast<int>((c % xy) / grid.cells.x()),
                             static_cast<int>(c / xy));
  }
  tiling.points.resize(id.size());
  tiling.owned.resize(id.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (owner[i] < 0)
      continue;
    const Eigen::Vector3d q = local(i);
    Eigen::Vector3i lo, hi;
    for (int a = 0; a < 3; ++a) {
      lo[a] = grid.axis(q[a] - halo, a);
      hi[a] = grid.axis(q[a] + halo, a);
    }
    for (int z = lo.z(); z <= hi.z(); ++z)
      for (int y = lo.y(); y <= hi.y(); ++y)
        for (int x = lo.x(); x <= hi.x(); ++x) {
          const auto it = id.find(grid.linear({x, y, z}));
          if (it == id.end())
            continue;
          tiling.points[it->second].push_back(static_cast<std::uint32_t>(i));
          tiling.owned[it->second].push_back(it->first == owner[i] ? 1 : 0);
        }
  }
  return tiling;
}

nlohmann::json
vectorJson(const Eigen::Vector3d& v)
{
  return {v.x(), v.y(), v.z()};
}

std::string
tileName(std::size_t t)
{
  char name[32];
  std::snprintf(name, sizeof(name), "tile_%04zu", t + 1);
  return name;
}

/// The cloud-wide values every tile takes (TileContext).
nlohmann::json
cloudStats(const io::CloudData& data, const Common& common, const std::string& input)
{
  const double h = meanSpacing(*data.cloud);
  if (!(h > 0) || !std::isfinite(h))
    throw Error(input + ": too few distinct finite points to tile");
  const IRLSOutlierOptions outliers;
  const double clean = robustSpacing(*data.cloud, outliers.isolation_radius);
  NormalDenoisingOptions denoise;
  denoise.spacing = clean;
  std::string why;
  const double s =
      estimateDenoisingNoiseScale(data.cloud,
                                  denoise,
                                  kNoiseCentres,
                                  static_cast<unsigned int>(common.threads),
                                  &why);
  if (!std::isfinite(s))
    throw Error(input + ": cannot estimate the noise scale: " + why);
  const auto finite = static_cast<double>(countFinite(*data.cloud));
  const auto components = static_cast<std::size_t>(
      std::max(static_cast<double>(outliers.min_component_points),
               std::ceil(outliers.min_component_fraction * finite)));
  return {
      {"spacing", h},
      {"clean_spacing", clean},
      {"noise_scale", s},
      {"noise_centres", std::min<std::size_t>(kNoiseCentres, countFinite(*data.cloud))},
      {"min_component_points", components}};
}

/// Writes every tile into `dir`; returns their manifest entries.
nlohmann::json
writeTiles(const fs::path& dir,
           const io::CloudData& data,
           const Grid& grid,
           const Tiling& tiling,
           double halo,
           const Common& common)
{
  pcl::PCLPointCloud2 all;
  std::string err;
  if (!io::toBlob(*data.cloud, &data.extra, all, &err))
    throw Error(err);
  const Eigen::Vector3d& shift = data.shift;
  nlohmann::json tiles = nlohmann::json::array();
  Progress progress(common, "tiles");
  for (std::size_t t = 0; t < tiling.points.size(); ++t) {
    const auto& rows = tiling.points[t];
    pcl::PCLPointCloud2 part;
    pcl::copyPointCloud(all, pcl::Indices(rows.begin(), rows.end()), part);
    io::BlobBuilder helper(rows.size());
    const int fi = helper.addField(kTileIndexField, pcl::PCLPointField::UINT32);
    const int fo = helper.addField(kTileOwnedField, pcl::PCLPointField::UINT8);
    std::size_t owned = 0;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      helper.set(r, fi, rows[r]);
      helper.set(r, fo, tiling.owned[t][r]);
      owned += tiling.owned[t][r];
    }
    pcl::PCLPointCloud2 tile;
    if (!io::mergeFields(part, helper.release(), tile, &err))
      throw Error(err);
    const std::string file = tileName(t) + ".pcd";
    if (!io::writeBlob((dir / file).string(),
                       tile,
                       &err,
                       true,
                       data.cloud->sensor_origin_,
                       data.cloud->sensor_orientation_,
                       shift))
      throw Error(err);
    const Eigen::Vector3d lo = grid.origin + grid.size * tiling.cell[t].cast<double>();
    const Eigen::Vector3d hi = lo + Eigen::Vector3d::Constant(grid.size);
    tiles.push_back(
        {{"id", t + 1},
         {"file", file},
         {"cell", {tiling.cell[t].x(), tiling.cell[t].y(), tiling.cell[t].z()}},
         {"cell_min", vectorJson(lo + shift)},
         {"cell_max", vectorJson(hi + shift)},
         {"halo_min", vectorJson(lo - Eigen::Vector3d::Constant(halo) + shift)},
         {"halo_max", vectorJson(hi + Eigen::Vector3d::Constant(halo) + shift)},
         {"points", rows.size()},
         {"owned", owned}});
    if (!progress(static_cast<double>(t + 1) /
                  static_cast<double>(tiling.points.size())))
      throw Error("cancelled");
  }
  progress.done();
  return tiles;
}

void
checkTileOptions(const TileOptions& opt)
{
  if (!(opt.size > 0) || !std::isfinite(opt.size))
    throw UsageError("--size must be a positive number (scene units)");
  if (opt.halo >= 0 && !std::isfinite(opt.halo))
    throw UsageError("--halo must be finite");
  std::error_code ec;
  if (fs::exists(opt.outdir, ec) && !opt.force)
    throw Error(opt.outdir + ": exists (use --force to replace it)");
  const fs::path parent = fs::absolute(opt.outdir).parent_path();
  if (!fs::is_directory(parent, ec))
    throw Error(opt.outdir + ": folder " + parent.string() + " does not exist");
  if (io::formatFromPath(opt.input) == io::Format::Unknown)
    throw Error(opt.input + ": unknown input extension");
}

/// The tile list for a scheduler (one absolute path per line).
void
writeTileList(const fs::path& dir,
              const fs::path& final_dir,
              const nlohmann::json& tiles)
{
  std::ofstream list(dir / "tiles.txt");
  for (const auto& t : tiles)
    list << (final_dir / t.at("file").get<std::string>()).string() << "\n";
  if (!list)
    throw Error((dir / "tiles.txt").string() + ": cannot write");
}

void
tile(TileOptions& opt)
{
  applyCommon(opt.common);
  nlohmann::json reach;
  const double reach_hi = chainReach(opt.chain, PipelineOptions(), reach);
  checkTileOptions(opt);
  io::CloudData data = readInput(opt.input, opt.common);
  requireMemory(opt.input, data.cloud->size(), "tile", opt.common.memory_limit_gb);
  const auto start = std::chrono::steady_clock::now();
  for (const auto& name : io::fieldNames(data.extra))
    if (name == kTileIndexField || name == kTileOwnedField)
      throw Error(opt.input + ": already has a " + name + " field (is it a tile?)");
  ensureNormals(data, opt.common, opt.input);
  const nlohmann::json stats = cloudStats(data, opt.common, opt.input);
  const double h = stats.at("clean_spacing").get<double>();
  const double halo = opt.halo >= 0 ? opt.halo : reach_hi * h * kDensityMargin;
  const Grid grid = makeGrid(*data.cloud, opt.size);
  const Tiling tiling = assignPoints(*data.cloud, grid, halo);

  const fs::path final_dir = fs::absolute(opt.outdir);
  const fs::path work = final_dir.string() + ".partial";
  std::error_code ec;
  fs::remove_all(work, ec);
  if (!fs::create_directories(work, ec))
    throw Error(work.string() + ": cannot create (" + ec.message() + ")");
  registerCleanup(work.string());
  try {
    const nlohmann::json tiles = writeTiles(work, data, grid, tiling, halo, opt.common);
    const Eigen::AlignedBox3d& bounds = grid.bounds;
    std::size_t written = 0;
    for (const auto& t : tiles)
      written += t.at("points").get<std::size_t>();
    nlohmann::json manifest{
        {"format", kManifestFormat},
        {"version", kManifestVersion},
        {"input", fs::absolute(opt.input).string()},
        {"input_points", data.cloud->size()},
        {"finite_points", countFinite(*data.cloud)},
        {"normals", data.has_normals ? "input" : "estimated (oriented PCA)"},
        {"shift", vectorJson(data.shift)},
        {"bounds",
         {{"min", vectorJson(bounds.min() + data.shift)},
          {"max", vectorJson(bounds.max() + data.shift)}}},
        {"size", opt.size},
        {"grid", {grid.cells.x(), grid.cells.y(), grid.cells.z()}},
        {"chain", opt.chain},
        {"reach_hi", reach},
        {"halo", halo},
        {"halo_h", halo / h},
        {"stats", stats},
        {"points_written", written},
        {"tiles", tiles}};
    std::ofstream out(work / "manifest.json");
    out << manifest.dump(2) << "\n";
    if (!out)
      throw Error((work / "manifest.json").string() + ": cannot write");
    out.close();
    writeTileList(work, final_dir, tiles);
    throwIfCancelled();
    fs::remove_all(final_dir, ec);
    fs::rename(work, final_dir, ec);
    if (ec)
      throw Error(opt.outdir + ": cannot rename the finished folder (" + ec.message() +
                  ")");
    unregisterCleanup(work.string());
    std::printf(
        "%s: %zu tiles (grid %d x %d x %d of %g), halo %g (%.1f h), %zu points "
        "written for %zu (x%.2f) (%.2f s)\n",
        opt.outdir.c_str(),
        tiles.size(),
        grid.cells.x(),
        grid.cells.y(),
        grid.cells.z(),
        opt.size,
        halo,
        halo / h,
        written,
        static_cast<std::size_t>(countFinite(*data.cloud)),
        static_cast<double>(written) /
            std::max<double>(1.0, static_cast<double>(countFinite(*data.cloud))),
        secondsSince(start));
    writeReport(opt.common, manifest);
  } catch (...) {
    fs::remove_all(work, ec);
    unregisterCleanup(work.string());
    throw;
  }
}

} // namespace

void
registerTile(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<TileOptions>();
  CLI::App* cmd = root.add_subcommand(
      "tile",
      "split a scan into tiles with halos (tile_NNNN.pcd), a manifest.json with the "
      "cloud-wide values every tile's job takes (--manifest) and tiles.txt, for a "
      "scheduler (GNU parallel, a Slurm job array); locus merge joins the results");
  cmd->add_option("IN", opt->input, "input cloud (normals estimated when absent)")
      ->required();
  cmd->add_option("OUTDIR", opt->outdir, "output folder (written to OUTDIR.partial)")
      ->required();
  cmd->add_option("--size", opt->size, "the side of a tile's cell, in scene units")
      ->required();
  cmd->add_option("--halo",
                  opt->halo,
                  "the halo around each cell, in scene units (default: the chain's "
                  "reach times 1.5 h)");
  cmd->add_option("--chain",
                  opt->chain,
                  "the stages each tile will run, for the default halo: curvature, "
                  "outliers, denoise, directions or run")
      ->capture_default_str()
      ->check(CLI::IsMember({"curvature", "outliers", "denoise", "directions", "run"}));
  cmd->add_flag("--force", opt->force, "replace OUTDIR when it exists");
  addCommonOptions(*cmd, opt->common);
  cmd->callback([opt, &action]() { action = [opt]() { tile(*opt); }; });
}

} // namespace app
} // namespace locus
