// Tiles of a large scan (`locus tile`, `locus merge`): the manifest, the
// chain's reach, and the cloud-wide values a stage on one tile takes from the
// manifest instead of deriving them from its own points (docs/tiles.md).
#pragma once

#include "app.h"

#include <locus/features/principal_direction_field.h>
#include <locus/features/robust_curvature_options.h>
#include <locus/filters/irls_outlier_removal.h>
#include <locus/filters/normal_driven_denoising_options.h>
#include <locus/surface/pipeline.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>

namespace locus {
namespace app {

/// The manifest's format tag and version.
constexpr const char* kManifestFormat = "locus-tiles";
constexpr int kManifestVersion = 1;
/// Per-point fields that `locus tile` adds: the point's row in the input
/// (uint32) and whether the tile owns it (uint8, 1 = its cell).
constexpr const char* kTileIndexField = "tile_index";
constexpr const char* kTileOwnedField = "tile_owned";

/// \brief The cloud-wide values of a tiled scan, and the tile a stage runs
/// on, from `--manifest`: a stage takes each value for an option left at its
/// "computed" default (0), so that every tile uses the same one.
struct TileContext
{
  std::string manifest; ///< empty: no --manifest
  double spacing{0.0};  ///< h of the whole cloud (meanSpacing)
  /// h of its surface points (robustSpacing): what the stages after outlier
  /// removal derive
  double clean_spacing{0.0};
  double noise_scale{0.0};             ///< the denoiser's s of the whole cloud
  std::size_t min_component_points{0}; ///< the component rule's size, absolute
  /// Where the tile is complete (its cell and halo, open at the scan's own
  /// ends), in the tile's local frame; empty when the input is not a tile.
  Eigen::AlignedBox3d complete_region;
  int tile{-1}; ///< the tile's id; -1: the input is not one of the tiles
};

/// Adds `--manifest FILE` to a stage's subcommand.
void addManifestOption(CLI::App& cmd, std::string& manifest);

/// \brief Reads `manifest` (throws Error with one line when it cannot) and
/// finds `input` among its tiles by file name. An input that is not one of
/// them (the whole cloud, say) gets the cloud-wide values only. `shift` is
/// the input's global shift (the tile's region is made local with it).
TileContext loadTileContext(const std::string& manifest,
                            const std::string& input,
                            const Eigen::Vector3d& shift);

/// The context's values into a stage's options (only where left at 0).
void applyTile(const TileContext& tile, RobustCurvatureOptions& options);
void applyTile(const TileContext& tile, IRLSOutlierOptions& options);
/// `after_outliers`: the denoiser runs on a cloud cleaned of outliers (the
/// clean spacing; else the raw one).
void applyTile(const TileContext& tile,
               NormalDenoisingOptions& options,
               bool after_outliers = false);
void applyTile(const TileContext& tile, DirectionFieldOptions& options);
/// The chain's steps after outlier removal take the clean spacing (set
/// `remove_outliers` and `denoise` first).
void applyTile(const TileContext& tile, PipelineOptions& options);

/// What the report says of the context (null without --manifest).
nlohmann::json toJson(const TileContext& tile);

/// \brief The reach of a chain of stages, in local spacings h_i: how far from
/// a point the points lie whose values its result depends on (the sum over
/// the stages of their passes' regions). `chain` is one of kChains; `reach`
/// receives the total ("total") and each stage's part.
double chainReach(const std::string& chain,
                  const PipelineOptions& options,
                  nlohmann::json& reach);
/// The chains chainReach knows, the names of the subcommands.
extern const char* const kChains[5];

/// \brief Refuses (Error) a run of `stage` on `points` points whose estimated
/// memory exceeds `limit_gb` (0: the memory the system has available), with a
/// message that suggests `locus tile`. Bytes per point are the measured ones
/// of docs/performance.md.
void requireMemory(const std::string& input,
                   std::size_t points,
                   const std::string& stage,
                   double limit_gb);

} // namespace app
} // namespace locus
