// locus merge MANIFEST OUT: each point's result from the tile that owns it, in
// the input's point order (docs/tiles.md).
#include "app.h"
#include "tiles.h"

#include <pcl/common/io.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <stdexcept>

namespace locus {
namespace app {

namespace fs = std::filesystem;

namespace {

struct MergeOptions
{
  std::string manifest, output;
  std::string product{"curvature.pcd"};
  bool ascii{false};
  Common common;
};

nlohmann::json
readManifest(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw Error(path + ": cannot read");
  try {
    nlohmann::json j = nlohmann::json::parse(in);
    if (j.value("format", "") != kManifestFormat)
      throw std::runtime_error("not a locus tile manifest");
    if (j.value("version", 0) > kManifestVersion)
      throw std::runtime_error("made by a newer locus (version " +
                               std::to_string(j.value("version", 0)) + ")");
    j.at("tiles");
    j.at("shift");
    j.at("input_points");
    return j;
  } catch (const std::exception& e) {
    throw Error(path + ": " + e.what());
  }
}

/// True when `folder` is a run folder of a tile whose every point is an
/// outlier (its report.json says "empty_tile"): it has no product.
bool
emptyTile(const fs::path& folder)
{
  std::ifstream in(folder / "report.json");
  if (!in)
    return false;
  try {
    return nlohmann::json::parse(in).value("empty_tile", false);
  } catch (const std::exception&) {
    return false;
  }
}

/// A tile's result: `stem.out.pcd|.ply|.xyz`, or the run folder `stem.out/`
/// with `product` (and its removed_indices.txt); empty for a run folder of a
/// tile of outliers only.
fs::path
resultOf(const fs::path& dir, const std::string& stem, const std::string& product)
{
  std::error_code ec;
  if (emptyTile(dir / (stem + ".out")))
    return {};
  for (const char* ext : {".pcd", ".ply", ".xyz"}) {
    const fs::path p = dir / (stem + ".out" + ext);
    if (fs::is_regular_file(p, ec))
      return p;
  }
  const fs::path folder = dir / (stem + ".out") / product;
  if (fs::is_regular_file(folder, ec))
    return folder;
  throw Error(stem + ": no result (" + stem + ".out.pcd, .ply, .xyz or " + stem +
              ".out/" + product + "): run its job first");
}

/// Reads a cloud into one blob (xyz, the normals when it has them, every other
/// field) in the manifest's frame.
pcl::PCLPointCloud2
readBlob(const fs::path& path, const Eigen::Vector3d& shift)
{
  io::ReadOptions ro;
  ro.shift_mode = io::ShiftMode::Given;
  ro.shift = shift;
  io::CloudData data;
  std::string err;
  if (!io::readCloud(path.string(), data, ro, &err))
    throw Error(err);
  pcl::PCLPointCloud2 base, core, blob;
  if (!io::toBlob(*data.cloud, nullptr, base, &err))
    throw Error(err);
  std::vector<std::string> names{"x", "y", "z"};
  if (data.has_normals)
    names.insert(names.end(), {"normal_x", "normal_y", "normal_z"});
  io::selectFields(base, names, core);
  if (!io::mergeFields(core, data.extra, blob, &err))
    throw Error(err);
  return blob;
}

/// For each row of a tile's result, its row in the tile: the result's own
/// tile_index when it kept it, else row for row (a stage that keeps every
/// point), else the survivors of the run folder's removed_indices.txt.
std::vector<std::size_t>
tileRows(const pcl::PCLPointCloud2& result,
         const std::vector<double>& tile_index,
         const fs::path& path)
{
  const std::size_t rows = result.width * result.height;
  std::vector<std::size_t> out(rows);
  std::vector<double> own;
  if (io::readField(result, kTileIndexField, own)) {
    // tile_index is increasing in the tile (input order).
    for (std::size_t r = 0; r < rows; ++r) {
      const auto it = std::lower_bound(tile_index.begin(), tile_index.end(), own[r]);
      if (it == tile_index.end() || *it != own[r])
        throw Error(path.string() + ": a tile_index that its tile does not have");
      out[r] = static_cast<std::size_t>(it - tile_index.begin());
    }
    return out;
  }
  if (rows == tile_index.size()) {
    std::iota(out.begin(), out.end(), 0);
    return out;
  }
  const fs::path removed = path.parent_path() / "removed_indices.txt";
  std::ifstream in(removed);
  if (!in)
    throw Error(path.string() + ": " + std::to_string(rows) + " points for a tile of " +
                std::to_string(tile_index.size()) +
                ", no tile_index field and no removed_indices.txt beside it");
  std::vector<std::uint8_t> gone(tile_index.size(), 0);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#')
      continue;
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos)
      continue;
    unsigned long long i = 0;
    try {
      if (line.find_first_not_of("0123456789 \t\r", first) != std::string::npos)
        throw std::invalid_argument(line);
      i = std::stoull(line.substr(first));
    } catch (const std::exception&) {
      throw Error(removed.string() + ": not a list of point indices (\"" + line +
                  "\")");
    }
    if (i < gone.size())
      gone[i] = 1;
  }
  std::size_t r = 0;
  for (std::size_t t = 0; t < tile_index.size(); ++t)
    if (!gone[t]) {
      if (r == rows)
        break;
      out[r++] = t;
    }
  if (r != rows)
    throw Error(path.string() + ": its rows do not match its tile's survivors");
  return out;
}

/// The layout of a blob's fields (names, types, offsets), for comparing tiles.
std::string
layoutOf(const pcl::PCLPointCloud2& blob)
{
  std::string s;
  for (const auto& f : blob.fields)
    s += f.name + ":" + std::to_string(f.datatype) + ":" + std::to_string(f.count) +
         ":" + std::to_string(f.offset) + ",";
  return s + std::to_string(blob.point_step);
}

struct Gathered
{
  pcl::PCLPointCloud2 layout; ///< the fields (no rows)
  std::vector<std::uint8_t> rows;
  std::vector<std::uint32_t> index; ///< per gathered row, its input row
};

/// The owned rows of one tile's result into `all`.
void
gatherTile(const fs::path& dir,
           const nlohmann::json& t,
           const std::string& product,
           const Eigen::Vector3d& shift,
           Gathered& all)
{
  const std::string file = t.at("file").get<std::string>();
  const std::string stem = fs::path(file).stem().string();
  const pcl::PCLPointCloud2 tile = readBlob(dir / file, shift);
  std::vector<double> tile_index, owned;
  if (!io::readField(tile, kTileIndexField, tile_index) ||
      !io::readField(tile, kTileOwnedField, owned))
    throw Error((dir / file).string() + ": not a tile (no tile_index and tile_owned)");
  const fs::path path = resultOf(dir, stem, product);
  if (path.empty())
    return; // every point of the tile is an outlier
  const pcl::PCLPointCloud2 result = readBlob(path, shift);
  const std::vector<std::size_t> rows = tileRows(result, tile_index, path);
  pcl::PCLPointCloud2 values;
  io::dropFields(result, {kTileIndexField, kTileOwnedField}, values);
  if (all.layout.fields.empty()) {
    all.layout = values;
    all.layout.data.clear();
  } else if (layoutOf(values) != layoutOf(all.layout))
    throw Error(path.string() + ": its fields differ from the first tile's result");
  const std::size_t step = values.point_step;
  for (std::size_t r = 0; r < rows.size(); ++r)
    if (owned[rows[r]] != 0.0) {
      const std::uint8_t* src = values.data.data() + r * step;
      all.rows.insert(all.rows.end(), src, src + step);
      all.index.push_back(static_cast<std::uint32_t>(tile_index[rows[r]]));
    }
}

/// The gathered rows in input order, with an `index` field when points are
/// missing (removed by a stage, or non-finite and never tiled).
pcl::PCLPointCloud2
assemble(const Gathered& all, std::size_t input_points, bool& with_index)
{
  std::vector<std::size_t> order(all.index.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return all.index[a] < all.index[b];
  });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (all.index[order[k]] == all.index[order[k - 1]])
      throw Error("point " + std::to_string(all.index[order[k]]) +
                  " is owned by two tiles (a damaged manifest or tile)");
  pcl::PCLPointCloud2 out = all.layout;
  const std::size_t step = out.point_step;
  out.width = static_cast<std::uint32_t>(order.size());
  out.height = 1;
  out.row_step = static_cast<std::uint32_t>(step * order.size());
  out.data.resize(step * order.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    std::memcpy(out.data.data() + k * step, all.rows.data() + order[k] * step, step);
  with_index = order.size() != input_points;
  if (!with_index)
    return out;
  const auto names = io::fieldNames(out);
  const bool taken = std::find(names.begin(), names.end(), "index") != names.end();
  io::BlobBuilder b(order.size());
  const int f =
      b.addField(taken ? kTileIndexField : "index", pcl::PCLPointField::UINT32);
  for (std::size_t k = 0; k < order.size(); ++k)
    b.set(k, f, all.index[order[k]]);
  pcl::PCLPointCloud2 merged;
  std::string err;
  if (!io::mergeFields(out, b.release(), merged, &err))
    throw Error(err);
  return merged;
}

void
merge(MergeOptions& opt)
{
  applyCommon(opt.common);
  requireCloudOutput(opt.output);
  const auto start = std::chrono::steady_clock::now();
  const nlohmann::json manifest = readManifest(opt.manifest);
  const fs::path dir = fs::absolute(opt.manifest).parent_path();
  const Eigen::Vector3d shift(manifest["shift"][0].get<double>(),
                              manifest["shift"][1].get<double>(),
                              manifest["shift"][2].get<double>());
  opt.common.shift = shift;
  const auto input_points = manifest["input_points"].get<std::size_t>();
  Gathered all;
  Progress progress(opt.common, "merge");
  const auto& tiles = manifest["tiles"];
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    gatherTile(dir, tiles[k], opt.product, shift, all);
    if (!progress(static_cast<double>(k + 1) / static_cast<double>(tiles.size())))
      throw Error("cancelled");
  }
  progress.done();
  if (all.index.empty())
    throw Error(opt.manifest + ": the tiles' results hold no owned point");
  bool with_index = false;
  const pcl::PCLPointCloud2 out = assemble(all, input_points, with_index);
  std::string err;
  const OutputGuard output_guard(opt.output);
  if (!io::writeBlob(opt.output,
                     out,
                     &err,
                     !opt.ascii,
                     Eigen::Vector4f::Zero(),
                     Eigen::Quaternionf::Identity(),
                     shift))
    throw Error(err);
  std::printf("%s: %zu points from %zu tiles, of %zu input points%s (%.2f s)\n",
              opt.output.c_str(),
              static_cast<std::size_t>(out.width),
              tiles.size(),
              input_points,
              with_index ? "; field index gives each point's input row" : "",
              secondsSince(start));
  writeReport(opt.common,
              {{"command", "merge"},
               {"manifest", opt.manifest},
               {"output", opt.output},
               {"tiles", tiles.size()},
               {"input_points", input_points},
               {"output_points", out.width},
               {"seconds", secondsSince(start)}});
}

} // namespace

void
registerMerge(CLI::App& root, Action& action)
{
  auto opt = std::make_shared<MergeOptions>();
  CLI::App* cmd = root.add_subcommand(
      "merge",
      "join the results of the tiles of `locus tile`: each point's from the tile that "
      "owns it, in the input's point order");
  cmd->add_option("MANIFEST", opt->manifest, "the manifest.json of locus tile")
      ->required();
  cmd->add_option("OUT", opt->output, "the merged cloud (.pcd .ply .xyz)")->required();
  cmd->add_option("--product",
                  opt->product,
                  "in run folders (tile_NNNN.out/), the file to merge")
      ->capture_default_str();
  cmd->add_flag("--ascii", opt->ascii, "ASCII instead of binary output");
  addCommonOptions(*cmd, opt->common, false);
  cmd->callback([opt, &action]() { action = [opt]() { merge(*opt); }; });
}

} // namespace app
} // namespace locus
