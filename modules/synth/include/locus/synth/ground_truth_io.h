/// \file ground_truth_io.h
/// \brief Ground-truth clouds on disk (what `locus synth` writes) and the
/// scoring of any estimate against them (what `locus eval` prints).
/// \ingroup synth
#pragma once

#include <locus/io/cloud_io.h>
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>

#include <cstdint>
#include <string>
#include <vector>

namespace locus {
namespace synth {

/// \brief Writes a synthetic cloud with its ground-truth fields, and the
/// sidecar `<path>.json` holding the shape, its parameters and the generator
/// options, so that the true surface can be rebuilt.
/// \details Fields: `x y z normal_x normal_y normal_z` (what a method sees),
/// `gt_x gt_y gt_z` (clean sample), `gt_normal_x/y/z`, `gt_k1 gt_k2`,
/// `gt_d1_x/y/z`, `gt_d2_x/y/z` (NaN for outliers), `gt_outlier`,
/// `gt_near_edge`, `gt_boundary` (0/1), `gt_patch`, `index`.
LOCUS_EXPORTS bool writeGroundTruth(const std::string& path,
                                    const SynthCloud& cloud,
                                    std::string* error = nullptr,
                                    bool binary = true);

/// A ground-truth cloud read back from disk.
struct GroundTruth
{
  Shape::Ptr shape;    ///< rebuilt from the sidecar
  double spacing{0.0}; ///< h of the clean samples
  double diagonal{0.0};
  double noise_sigma{0.0};                ///< absolute per-coordinate sigma
  std::vector<Eigen::Vector3d> positions; ///< the noisy positions a method saw
  std::vector<SurfacePoint> truth;        ///< NaN geometry for outliers
  std::vector<bool> outlier;
};

/// Reads a file written by writeGroundTruth (and its sidecar).
LOCUS_EXPORTS bool
readGroundTruth(const std::string& path, GroundTruth& gt, std::string* error = nullptr);

/// \brief Every metric of docs/quality.md that an estimate allows.
struct Evaluation
{
  std::size_t ground_truth_points{0};
  std::size_t estimate_points{0};
  std::string matching; ///< "order", "index field" or "removed indices"
  bool has_curvature{false};
  CurvatureErrors curvature;
  bool has_outliers{false};
  OutlierScores outliers;
  bool has_positions{false};
  double rms_before{0.0}; ///< input inliers' RMS distance to the surface
  double rms_after{0.0};  ///< estimate's surviving inliers' RMS distance
  double reduction{0.0};  ///< 1 - after / before
  bool has_near_edge{false};
  double rms_near_edge_before{0.0};
  double rms_near_edge_after{0.0};
};

/// \brief Scores `estimate` against `gt`.
/// \details Survivors are matched through `removed` (0-based input indices of
/// removed points; the estimate then holds the others in input order), else
/// through an `index` field, else by order (equal sizes). Curvature is scored
/// when the estimate has `k1 k2` (and `d1_x d1_y d1_z`), or PCL's `pc1 pc2
/// principal_curvature_x/y/z`; outliers when points were removed or carry the
/// outlier bit of `flags` (outliers within 3 sigma + 2 h of the surface count
/// neither way); positions always (RMS distance of surviving inliers to the
/// true surface, before and after, and near sharp edges when the shape has
/// them).
LOCUS_EXPORTS bool evaluate(const GroundTruth& gt,
                            const io::CloudData& estimate,
                            const std::vector<std::uint32_t>* removed,
                            Evaluation& result,
                            std::string* error = nullptr);

/// Reads a removed-indices file: one 0-based index per line, `#` comments.
LOCUS_EXPORTS bool readIndexFile(const std::string& path,
                                 std::vector<std::uint32_t>& indices,
                                 std::string* error = nullptr);

} // namespace synth
} // namespace locus
