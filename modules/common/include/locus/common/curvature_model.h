/// \file curvature_model.h
/// \brief The state the paper's stages share: per-point frames, shape
/// operators, principal curvatures, corrected normals and the final IRLS
/// weights.
/// \ingroup common
#pragma once

#include <locus/common/export.h>
#include <locus/common/point_types.h>
#include <locus/common/stage.h>

#include <pcl/console/print.h>
#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace locus {

/// \brief Per-point state of the robust curvature estimate.
/// \details Frame `(u, v, w)`: `w` the unit normal the estimate was made in
/// (the input normal), `u, v` an orthonormal tangent basis. The shape operator
/// `S = [s_uu s_uv; s_uv s_vv]` in that frame follows dN = S dp (a sphere with
/// outward normals has `S = I / r`). `k1 >= k2` its eigenvalues, `d1`, `d2 = w x
/// d1` the directions (3D, tangent). NaN everywhere when not estimated.
struct CurvatureRecord
{
  Eigen::Vector3f u{Eigen::Vector3f::Constant(NAN)};
  Eigen::Vector3f v{Eigen::Vector3f::Constant(NAN)};
  Eigen::Vector3f w{Eigen::Vector3f::Constant(NAN)};
  float s_uu{NAN};
  float s_uv{NAN};
  float s_vv{NAN};
  float k1{NAN};
  float k2{NAN};
  Eigen::Vector3f d1{Eigen::Vector3f::Constant(NAN)};
  Eigen::Vector3f d2{Eigen::Vector3f::Constant(NAN)};
  /// The robustly corrected normal n_i' (paper section 3).
  Eigen::Vector3f corrected_normal{Eigen::Vector3f::Constant(NAN)};
  /// Local base h_i: mean distance to the minimum-neighbourhood points.
  float h{NAN};
  /// In [0, 1]: the share of the operating region's samples the robust fit
  /// kept, weighted by their Geman-McClure weights (1 = every sample fits).
  float confidence{0.f};
  std::uint32_t flags{FLAG_NOT_ESTIMATED};
  /// Robust scale of the final fit (1.4826 median residual, floored).
  float sigma{NAN};
  /// IRLS iterations run.
  std::uint16_t iterations{0};
  /// Radius of the operating region the estimate used (length units): the
  /// per-point scale when RobustCurvatureOptions::select_scale is on,
  /// `region_factor h_i` otherwise. NaN when not estimated.
  float scale{NAN};
  /// Covariance of the shape operator's entries `s = (s_uu, s_uv, s_vv)`,
  /// upper triangle row by row (uu.uu, uu.uv, uu.vv, uv.uv, uv.vv, vv.vv): the
  /// delete-one-point jackknife of the final fit, calibrated
  /// (RobustCurvatureOptions::covariance_inflation) and floored at float
  /// precision. NaN when unknown. Decides the umbilic and flat flags.
  std::array<float, 6> s_cov{{NAN, NAN, NAN, NAN, NAN, NAN}};

  bool estimated() const { return !(flags & FLAG_NOT_ESTIMATED); }

  /// The 3x3 covariance of (s_uu, s_uv, s_vv) (NaN when unknown).
  Eigen::Matrix3d shapeCovariance() const
  {
    Eigen::Matrix3d c;
    c << s_cov[0], s_cov[1], s_cov[2], s_cov[1], s_cov[3], s_cov[4], s_cov[2], s_cov[4],
        s_cov[5];
    return c;
  }
  /// The anisotropy `T = ((s_uu - s_vv) / 2, s_uv)`, so `|k1 - k2| = 2 |T|`.
  Eigen::Vector2d anisotropy() const
  {
    return Eigen::Vector2d(0.5 * (double(s_uu) - double(s_vv)), double(s_uv));
  }
  /// The 2x2 covariance of `T` (`L Sigma_S L^T`, `L = [1/2 0 -1/2; 0 1 0]`).
  Eigen::Matrix2d anisotropyCovariance() const
  {
    Eigen::Matrix<double, 2, 3> L;
    L << 0.5, 0.0, -0.5, 0.0, 1.0, 0.0;
    return L * shapeCovariance() * L.transpose();
  }
  /// The standard error of `k1 - k2` averaged over the directions of `T`:
  /// `sqrt(2 trace Sigma_T)` (1/length; NaN when unknown). `(k1 - k2) /
  /// anisotropySigma()` is how many standard errors the anisotropy stands
  /// from zero.
  float anisotropySigma() const
  {
    return static_cast<float>(std::sqrt(2.0 * anisotropyCovariance().trace()));
  }
};

/// \brief The model of one cloud: what stage 1 computes and every later stage
/// reads (through `setCurvatureModel()`).
/// \details One record per point of the cloud it was computed on. Two sparse
/// rows per point in compressed-sparse-row form (32-bit indices into the
/// cloud):
///  - the minimum neighbourhood (up to six points, one per 60-degree sector);
///  - the final weights `w_i[p_j] = sum_k w^i_jk` of every point `p_j` of the
///    operating region in the fit at `p_i` (the centre included), normalised
///    so that the row sums to 1; points dropped by the robust fit are listed
///    with weight 0, so "inside the region but rejected" is visible.
/// A model remembers the size and a fingerprint of its cloud; `matches()`
/// tells whether it belongs to a given cloud.
class LOCUS_EXPORTS CurvatureModel
{
public:
  using Ptr = std::shared_ptr<CurvatureModel>;
  using ConstPtr = std::shared_ptr<const CurvatureModel>;

  /// A read-only view of one sparse row.
  template <typename T>
  struct Span
  {
    const T* first{nullptr};
    std::size_t count{0};
    const T* begin() const { return first; }
    const T* end() const { return first + count; }
    std::size_t size() const { return count; }
    bool empty() const { return count == 0; }
    const T& operator[](std::size_t i) const { return first[i]; }
  };

  std::size_t size() const { return records_.size(); }
  const CurvatureRecord& operator[](std::size_t i) const { return records_[i]; }
  const std::vector<CurvatureRecord>& records() const { return records_; }

  /// Minimum neighbourhood of point i.
  Span<std::uint32_t> minimumNeighbourhood(std::size_t i) const;
  /// Points of the operating region of point i (indices into the cloud).
  Span<std::uint32_t> regionIndices(std::size_t i) const;
  /// Their final weights w_i[p_j], same order as regionIndices(i).
  Span<float> regionWeights(std::size_t i) const;
  /// w_i[p_j], or 0 when p_j is not in i's operating region.
  float weight(std::size_t i, std::uint32_t j) const;

  /// Spacing h of the cloud (mean nearest-neighbour distance).
  double spacing() const { return spacing_; }
  /// Points with FLAG_NOT_ESTIMATED.
  std::size_t countFlag(std::uint32_t flag) const;

  /// True when the model was computed on a cloud of this size and content.
  template <typename PointT>
  bool matches(const pcl::PointCloud<PointT>& cloud) const
  {
    return cloud.size() == records_.size() && fingerprint(cloud) == fingerprint_;
  }
  /// Fingerprint of a cloud's coordinates (FNV-1a over the xyz bits).
  template <typename PointT>
  static std::uint64_t fingerprint(const pcl::PointCloud<PointT>& cloud)
  {
    std::uint64_t h = 1469598103934665603ull;
    for (const auto& p : cloud.points) {
      const float xyz[3] = {p.x, p.y, p.z};
      const auto* bytes = reinterpret_cast<const unsigned char*>(xyz);
      for (int b = 0; b < 12; ++b) {
        h ^= bytes[b];
        h *= 1099511628211ull;
      }
    }
    return h;
  }

  /// Memory held, in bytes.
  std::size_t memoryBytes() const;

  // ---- Umbilic regions (set by PrincipalDirectionField) -------------------
  /// Label of the umbilic region of point i (0 .. umbilicRegionCount() - 1),
  /// or -1 when the point is in none (or no labels were set).
  std::int32_t umbilicRegion(std::size_t i) const
  {
    return i < umbilic_regions_.size() ? umbilic_regions_[i] : -1;
  }
  /// Number of umbilic regions labelled (0 when no labels were set).
  std::size_t umbilicRegionCount() const { return umbilic_region_count_; }
  /// The labels, one per point (empty when none were set).
  const std::vector<std::int32_t>& umbilicRegions() const { return umbilic_regions_; }
  /// Sets the labels (one per point, -1 = none, others 0 .. count - 1); an
  /// empty vector clears them. Throws std::invalid_argument on a size mismatch.
  void setUmbilicRegions(std::vector<std::int32_t> labels, std::size_t count);
  /// True when the directions were smoothed globally (PrincipalDirectionField
  /// with smoothing > 0): the field is then continuous across the boundaries
  /// of the umbilic regions, and CurvatureLineTracer lets lines cross them.
  bool directionsSmoothed() const { return directions_smoothed_; }
  /// True when umbilic region `label` holds a singularity of the unsmoothed
  /// field (the index along the loop of its neighbours is not zero: an umbilic
  /// the smoothing cannot remove). Set by PrincipalDirectionField.
  bool singularRegion(std::int32_t label) const
  {
    return label >= 0 && static_cast<std::size_t>(label) < singular_regions_.size() &&
           singular_regions_[static_cast<std::size_t>(label)] != 0;
  }
  /// One flag per region (see singularRegion()); an empty vector clears them.
  void setSingularRegions(std::vector<std::uint8_t> flags)
  {
    singular_regions_ = std::move(flags);
  }
  void setDirectionsSmoothed(bool smoothed) { directions_smoothed_ = smoothed; }

  /// \brief The same model on the cloud's points in another order: point `k`
  /// of the result is point `order[k]` of this one (`order` a permutation of
  /// 0 .. size() - 1), its rows' indices renumbered alike; `fingerprint` is
  /// the reordered cloud's. Throws std::invalid_argument when `order` is not
  /// a permutation.
  Ptr permuted(const std::vector<std::uint32_t>& order,
               std::uint64_t fingerprint) const;

  // ---- Building (used by the estimator) -----------------------------------
  /// Resets to `n` not-estimated records.
  void reset(std::size_t n, std::uint64_t fingerprint, double spacing);
  CurvatureRecord& record(std::size_t i) { return records_[i]; }
  /// Sets every row at once from per-point lists (sizes must equal size()).
  void setRows(const std::vector<std::vector<std::uint32_t>>& minimum,
               const std::vector<std::vector<std::uint32_t>>& region,
               const std::vector<std::vector<float>>& weights);

private:
  std::vector<CurvatureRecord> records_;
  std::vector<std::uint64_t> min_offsets_{0};
  std::vector<std::uint32_t> min_indices_;
  std::vector<std::uint64_t> region_offsets_{0};
  std::vector<std::uint32_t> region_indices_;
  std::vector<float> region_weights_;
  std::uint64_t fingerprint_{0};
  double spacing_{0.0};
  std::vector<std::int32_t> umbilic_regions_;
  std::size_t umbilic_region_count_{0};
  bool directions_smoothed_{false};
  std::vector<std::uint8_t> singular_regions_;
};

/// \brief What every stage's setCurvatureModel() checks: true when `model` is
/// null, `cloud` is not set yet, or the model was computed on `cloud`;
/// otherwise PCL_ERROR naming `who` and false (the model is not to be taken).
template <typename PointT>
bool
modelFitsCloud(const CurvatureModel::ConstPtr& model,
               const std::shared_ptr<const pcl::PointCloud<PointT>>& cloud,
               const std::string& who)
{
  if (!model || !cloud || model->matches(*cloud))
    return true;
  PCL_ERROR("[locus::%s::setCurvatureModel] the model (%zu records) was not "
            "computed on the input cloud (%zu points); not taken\n",
            who.c_str(),
            model->size(),
            cloud->size());
  return false;
}

namespace detail {

/// \brief The input checks every stage's validate() shares: a cloud (and not
/// an empty one, when `non_empty`) and, when a model is given, one computed on
/// that cloud.
template <typename PointT>
void
checkCloudAndModel(OptionCheck& check,
                   const std::shared_ptr<const pcl::PointCloud<PointT>>& cloud,
                   const CurvatureModel::ConstPtr& model,
                   bool non_empty)
{
  if (!cloud || (non_empty && cloud->empty()))
    check.fail(non_empty ? "no input cloud, or an empty one" : "no input cloud");
  else if (model && !model->matches(*cloud))
    check.fail("the curvature model (" + std::to_string(model->size()) +
               " records) was not computed on the input cloud (" +
               std::to_string(cloud->size()) + " points)");
}

} // namespace detail
} // namespace locus
