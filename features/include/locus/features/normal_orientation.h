/// \file normal_orientation.h
/// \brief Consistent orientation of unoriented normals (Hoppe et al. 1992) and
/// oriented PCA normals from positions only.
/// \ingroup features
#pragma once

#include <locus/common/export.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace locus {

/// \brief How NormalOrientation chooses the sign of each normal.
enum class NormalOrientationMode
{
  /// Propagation along a minimum spanning tree of the k-NN graph (Hoppe et al.
  /// 1992): one consistent orientation per connected component.
  MinimumSpanningTree,
  /// Each normal independently flipped to face the viewpoint, as
  /// pcl::flipNormalTowardsViewpoint does.
  Viewpoint
};

namespace detail {

/// \brief Parameters of orientByMinimumSpanningTree (see NormalOrientation).
struct MstOrientationParams
{
  int k{16};               ///< graph neighbours, >= 1
  unsigned int threads{0}; ///< 0: omp_get_max_threads()
  Eigen::Vector3f seed_direction{Eigen::Vector3f::UnitZ()}; ///< "up" of the seed rule
  bool seed_from_viewpoint{false}; ///< seed at the point closest to `viewpoint`
  Eigen::Vector3f viewpoint{Eigen::Vector3f::Zero()};
};

/// \brief The MST orientation on plain arrays.
/// \details `positions` and `normals` are #N finite points and #N non-zero
/// finite normals (any length). On return `flip` has #N entries, 1 where the
/// normal must be negated and 0 elsewhere. Returns the number of connected
/// components of the symmetric k-NN graph. Deterministic for any thread
/// count (only the k-NN queries run in parallel).
LOCUS_EXPORTS std::size_t
orientByMinimumSpanningTree(const std::vector<Eigen::Vector3f>& positions,
                            const std::vector<Eigen::Vector3f>& normals,
                            const MstOrientationParams& params,
                            std::vector<std::uint8_t>& flip);

} // namespace detail

/// \brief Consistent orientation of the normals of a cloud, in place.
///
/// \details The normals of a cloud estimated by PCA have arbitrary signs. In
/// the default mode, NormalOrientation::Mode::MinimumSpanningTree, the signs
/// are made consistent as in H. Hoppe, T. DeRose, T. Duchamp, J. McDonald and
/// W. Stuetzle, "Surface reconstruction from unorganized points", SIGGRAPH
/// 1992:
///  - The graph joins every valid point to its k nearest valid neighbours
///    (k-d tree, `setKSearch`, default 16), made symmetric (i~j when j is among
///    the k nearest of i or i among those of j).
///  - An edge costs 1 - |n_i . n_j| (unit normals), so that the tree follows
///    nearly parallel normals, where propagating a sign is safe. Edges of equal
///    cost are ordered by length, then by vertex index (a documented tie-break
///    that makes flat regions propagate between nearest neighbours).
///  - A minimum spanning tree is grown by Prim's algorithm with a binary heap in
///    each connected component, from the component's seed. The seed is the
///    point with the highest projection on the seed direction (`setSeedDirection`,
///    default +z; ties: lowest index) and its normal is made to point along
///    that direction (dot > 0); on a closed surface this is the outward normal.
///    When a viewpoint was set explicitly with `setViewpoint` (or
///    `setSeedFromViewpoint(true)`), the seed is instead the point closest to
///    the viewpoint and its normal is made to face it.
///  - Walking down the tree, a child is flipped when n_child . n_parent < 0.
///
/// In NormalOrientation::Mode::Viewpoint each normal is flipped independently
/// so that (viewpoint - p) . n >= 0; the viewpoint is the one given to
/// `setViewpoint`, else the cloud's `sensor_origin_`.
///
/// Only signs change: a normal is either left bit for bit as it was or
/// negated. Points with a non-finite coordinate and points whose normal is zero
/// or non-finite are skipped (left unchanged, counted by `getSkippedCount`) and
/// take no part in the graph. The result does not depend on the number of
/// threads (the k-NN queries run in parallel with OpenMP into per-point arrays;
/// the tree is built serially with deterministic tie-breaks) nor, except for
/// exact ties, on the order of the points.
///
/// Limitation (inherent to the 1 - |n_i . n_j| cost): where two sheets of the
/// surface closer than the k-NN radius have parallel normals (a thin plate),
/// the tree may jump between them and orient one side inward. Use a smaller k
/// or denser sampling there.
///
/// \code
/// pcl::PointCloud<pcl::PointNormal> cloud = ...; // PCA normals, random signs
/// locus::NormalOrientation<pcl::PointNormal> orientation;
/// orientation.setKSearch(16);
/// if (!orientation.orient(cloud))
///   return 1;
/// std::printf("%zu components, %zu points skipped\n",
///             orientation.getComponentCount(), orientation.getSkippedCount());
/// \endcode
/// \ingroup features
template <typename PointT>
class LOCUS_EXPORTS NormalOrientation
{
public:
  using Ptr = std::shared_ptr<NormalOrientation<PointT>>;
  using ConstPtr = std::shared_ptr<const NormalOrientation<PointT>>;
  using PointCloud = pcl::PointCloud<PointT>;
  using Mode = NormalOrientationMode;

  /// \brief Constructor.
  /// \param[in] nr_threads threads of the k-NN queries (0: OpenMP's default,
  /// omp_get_max_threads())
  explicit NormalOrientation(unsigned int nr_threads = 0) : threads_(nr_threads) {}

  /// Number of threads of the k-NN queries (0: OpenMP's default).
  void setNumberOfThreads(unsigned int nr_threads) { threads_ = nr_threads; }
  unsigned int getNumberOfThreads() const { return threads_; }

  /// Neighbours per point of the orientation graph (>= 1, default 16).
  void setKSearch(int k) { k_ = k; }
  int getKSearch() const { return k_; }

  /// Orientation rule (default Mode::MinimumSpanningTree).
  void setMode(Mode mode) { mode_ = mode; }
  Mode getMode() const { return mode_; }

  /// \brief Sets the viewpoint explicitly (default: the cloud's
  /// `sensor_origin_`). In MST mode this also turns on seeding from the
  /// viewpoint (`setSeedFromViewpoint(true)`); call `setSeedFromViewpoint(false)`
  /// afterwards to keep the highest-point seed.
  void setViewpoint(const Eigen::Vector3f& viewpoint)
  {
    viewpoint_ = viewpoint;
    has_viewpoint_ = true;
    seed_from_viewpoint_ = true;
  }
  /// The explicit viewpoint (meaningful when hasViewpoint()).
  Eigen::Vector3f getViewpoint() const { return viewpoint_; }
  /// True when setViewpoint was called (and not reset).
  bool hasViewpoint() const { return has_viewpoint_; }
  /// Back to the cloud's `sensor_origin_` and to the highest-point seed.
  void resetViewpoint()
  {
    has_viewpoint_ = false;
    seed_from_viewpoint_ = false;
  }

  /// \brief MST mode: seed each component at its point closest to the viewpoint,
  /// with its normal facing the viewpoint (default false; set by setViewpoint).
  void setSeedFromViewpoint(bool enable) { seed_from_viewpoint_ = enable; }
  bool getSeedFromViewpoint() const { return seed_from_viewpoint_; }

  /// \brief MST mode: "up" direction of the highest-point seed rule (non-zero,
  /// any length; default +z).
  void setSeedDirection(const Eigen::Vector3f& direction)
  {
    seed_direction_ = direction;
  }
  Eigen::Vector3f getSeedDirection() const { return seed_direction_; }

  /// \brief Flips normals of `cloud` in place to a consistent orientation.
  /// \return false (with PCL_ERROR, cloud untouched) for an empty cloud, k < 1
  /// in MST mode, a zero or non-finite seed direction, or a non-finite viewpoint
  /// where one is needed; true otherwise (also when every point is skipped).
  bool orient(PointCloud& cloud);

  /// Points of the last orient() left alone (non-finite xyz, zero or non-finite
  /// normal).
  std::size_t getSkippedCount() const { return skipped_; }
  /// Connected components of the graph in the last orient() (0 in Viewpoint mode).
  std::size_t getComponentCount() const { return components_; }
  /// Normals negated by the last orient().
  std::size_t getFlippedCount() const { return flipped_; }

  /// Class name used in messages.
  const std::string& getClassName() const { return class_name_; }

protected:
  std::string class_name_{"NormalOrientation"};
  unsigned int threads_{0};
  int k_{16};
  Mode mode_{Mode::MinimumSpanningTree};
  Eigen::Vector3f viewpoint_{Eigen::Vector3f::Zero()};
  bool has_viewpoint_{false};
  bool seed_from_viewpoint_{false};
  Eigen::Vector3f seed_direction_{Eigen::Vector3f::UnitZ()};
  std::size_t skipped_{0};
  std::size_t components_{0};
  std::size_t flipped_{0};
};

/// \brief Options of estimateOrientedNormals.
struct OrientedNormalsOptions
{
  /// Neighbours of the PCA normals (when radius_h <= 0) and of the orientation
  /// graph (>= 1; PCA needs at least 3 neighbours to give a normal). Default 16.
  int k{16};
  /// > 0: PCA over the neighbours within radius_h * h, h = locus::meanSpacing of
  /// the finite points; <= 0 (default): the k nearest neighbours.
  double radius_h{0.0};
  /// Orientation rule (default MST, see NormalOrientation).
  NormalOrientationMode mode{NormalOrientationMode::MinimumSpanningTree};
  /// Explicit viewpoint (see NormalOrientation::setViewpoint); none by default:
  /// Viewpoint mode then uses the input's `sensor_origin_` and MST mode the
  /// highest-point seed.
  std::optional<Eigen::Vector3f> viewpoint;
  /// "Up" of the highest-point seed rule (default +z).
  Eigen::Vector3f seed_direction{Eigen::Vector3f::UnitZ()};
  /// Threads (0, default: omp_get_max_threads()).
  unsigned int threads{0};
};

/// \brief Oriented normals from positions only: PCA normals
/// (pcl::NormalEstimationOMP) followed by NormalOrientation.
/// \details `out` has the size, order, width/height and sensor pose of `in`, the
/// input xyz, the oriented normals and PCL's surface variation in `curvature`.
/// Any normals `in` may carry are ignored. Points with non-finite xyz, or whose
/// neighbourhood gives no normal, get NaN normal and curvature, and then
/// `out.is_dense` is false.
/// \return false (with PCL_ERROR) when `in` is empty (`out` is cleared), the
/// options are invalid (k < 1), radius_h > 0 but the spacing is undefined, or
/// no normal at all could be estimated; true otherwise.
/// \code
/// pcl::PointCloud<pcl::PointXYZ> scan = ...;
/// pcl::PointCloud<pcl::PointNormal> oriented;
/// locus::OrientedNormalsOptions opt;
/// opt.radius_h = 4.0; // PCA within 4 h
/// locus::estimateOrientedNormals(scan, oriented, opt);
/// \endcode
template <typename PointInT>
LOCUS_EXPORTS bool estimateOrientedNormals(const pcl::PointCloud<PointInT>& in,
                                           pcl::PointCloud<pcl::PointNormal>& out,
                                           const OrientedNormalsOptions& opt = {});

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/features/impl/normal_orientation.hpp>
#endif
