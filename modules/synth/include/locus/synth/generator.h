/// \file generator.h
/// \brief Synthetic clouds: samples of a Shape with noise, outliers, holes,
/// non-uniform density and exact or PCA normals, all with ground truth.
/// \ingroup synth
#pragma once

#include <locus/synth/shapes.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace locus {
namespace synth {

/// Unit of a length option.
enum class LengthUnit
{
  Spacing,  ///< multiples of the clean cloud's spacing h (mean NN distance)
  Diagonal, ///< fraction of the bounding-box diagonal of the shape
  Absolute  ///< an absolute length
};

/// How the output normals are made.
enum class NormalMode
{
  Exact, ///< the exact normal at the clean sample
  Pca    ///< PCA over the k nearest noisy points, oriented to agree with the truth
};

/// \brief Options of generate(). Defaults: 20,000 clean points, no noise,
/// PCA normals with k = 16, no outliers, seed 7.
struct GeneratorOptions
{
  std::size_t points{20000}; ///< surface points (outliers come on top)
  double noise{0.0};         ///< Gaussian sigma per coordinate, in noise_unit
  LengthUnit noise_unit{LengthUnit::Spacing};
  NormalMode normals{NormalMode::Pca};
  int pca_k{16};                 ///< neighbours for PCA normals
  double outlier_fraction{0.0};  ///< uniform outliers in the bounding box, as a
                                 ///< fraction of `points`
  double blob_fraction{0.0};     ///< structured outliers: dense blobs off the
                                 ///< surface, as a fraction of `points`
  int blob_size{25};             ///< points per blob
  double blob_offset_min{0.015}; ///< blob centre distance off the surface,
  double blob_offset_max{0.04};  ///< as fractions of the diagonal
  double blob_radius{0.5};       ///< blob radius in h
  double density_variation{0.0}; ///< 0 uniform; v > 0: density grows linearly
                                 ///< along x by a factor (1 + v) across the box
  int holes{0};                  ///< number of circular holes
  double hole_radius{0.05};      ///< hole radius, fraction of the diagonal
  std::uint64_t seed{7};
  /// Seed of the position noise alone (0 = drawn from `seed`'s stream): the
  /// same clean samples under independent noise draws (in one order for every
  /// non-zero noise_seed; the shuffle of the single stream differs).
  std::uint64_t noise_seed{0};
};

/// One point of a synthetic cloud.
struct SynthPoint
{
  Eigen::Vector3d position{Eigen::Vector3d::Zero()}; ///< noisy position
  Eigen::Vector3d normal{Eigen::Vector3d::UnitZ()};  ///< exact or PCA normal
  SurfacePoint truth;     ///< clean sample and exact geometry (NaN for outliers)
  bool outlier{false};    ///< a uniform or blob outlier
  std::uint32_t index{0}; ///< position in the generated cloud
};

/// A synthetic cloud with everything needed to score an estimate.
struct SynthCloud
{
  std::string shape;                        ///< shape name
  std::map<std::string, double> parameters; ///< shape parameters
  std::string source; ///< the mesh file of a mesh shape (Shape::source), else empty
  GeneratorOptions options;
  double spacing{0.0};            ///< h: mean NN distance of the clean surface samples
  double diagonal{0.0};           ///< bounding-box diagonal of the shape
  double noise_sigma{0.0};        ///< absolute noise sigma per coordinate
  std::vector<SynthPoint> points; ///< surface points first, then outliers,
                                  ///< shuffled together with `index` = order
  std::vector<Eigen::Vector3d> hole_centres; ///< clean positions of the hole
                                             ///< centres (options.holes of them)
};

/// \brief Generates a cloud. Deterministic in (shape, options).
LOCUS_EXPORTS SynthCloud generate(const Shape& shape, const GeneratorOptions& options);

/// Mean nearest-neighbour distance of the positions (k-d tree).
LOCUS_EXPORTS double
meanNearestNeighbourDistance(const std::vector<Eigen::Vector3d>& positions);

} // namespace synth
} // namespace locus
