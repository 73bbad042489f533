/// \file surface_cells.h
/// \brief SurfaceCells: the Voronoi cells of the data points restricted to the
/// surface, the registry of traced flow segments per cell, and proximity
/// queries by walking cells (paper sections 5.1 and 5.2; ALGORITHM.md stage 5).
/// \ingroup surface
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>

#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace locus {

namespace detail {
struct ChunkCells; // the construction's per-chunk results (surface_cells.cpp)
} // namespace detail

/// \brief Options of SurfaceCells (the class has a setter of the same name for
/// each field).
struct SurfaceCellsOptions
{
  /// Each cell is clipped by the bisector planes of at least this many nearest
  /// sites whose normals agree with its own (`n_i . n_j > 0`; ALGORITHM.md:
  /// at least 16), when the cloud has them.
  int neighbours{16};
  /// k-NN candidates searched first (at least `neighbours`): every compatible
  /// one clips the cell. The search doubles while a site beyond it could still
  /// cut the cell (it lies within twice the cell's circumradius: the security
  /// radius), up to `max_candidates`; a cell that stays open (a rim) stops at
  /// four times `candidates`.
  int candidates{32};
  /// The cap of that search.
  int max_candidates{512};
  /// Half-size of the initial tangent square of a cell, in multiples of the
  /// distance to its farthest clipping site: a cell still touching it is a
  /// boundary cell (open on one side).
  double extent{1.5};
};

namespace detail {
/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const SurfaceCellsOptions& options, OptionCheck& check);
} // namespace detail

/// \brief What the last SurfaceCells::compute() built.
struct SurfaceCellsReport : StageStatus
{
  std::size_t points{0};         ///< sites (points of the cloud)
  std::size_t cells{0};          ///< sites with a cell
  std::size_t no_cell{0};        ///< sites without one (non-finite, no normal)
  std::size_t boundary_cells{0}; ///< cells open on a side (the initial square)
  double mean_vertices{0.0};     ///< polygon vertices per cell
  double mean_neighbours{0.0};   ///< symmetric adjacency per cell
  double max_circumradius{0.0};  ///< over the cells (absolute)
  std::size_t bytes{0};          ///< memory held by the cells (registry excluded)
  double bytes_per_point{0.0};   ///< bytes / points
};

/// Where a segment leaves a cell (SurfaceCells::exitCell).
struct CellExit
{
  /// Parameter in [0, 1] of the segment `a + t (b - a)` where it crosses the
  /// first bisector; 1 when it stays in the cell.
  double t{1.0};
  /// The site across that bisector (the next cell), or -1 when it stays.
  std::int64_t next{-1};
};

/// One piece of a segment inside one cell (SurfaceCells::splitSegment).
struct CellPiece
{
  std::uint32_t cell{0};
  double t0{0.0}, t1{1.0}; ///< parameters of the piece along the segment
};

/// A registered flow segment piece: a straight piece of a traced line inside
/// one cell.
struct FlowSegment
{
  Eigen::Vector3f a{Eigen::Vector3f::Zero()}; ///< start (absolute)
  Eigen::Vector3f b{Eigen::Vector3f::Zero()}; ///< end
  float s0{0.f}, s1{0.f};                     ///< positions along the line
  std::uint32_t line{0};                      ///< line id
  std::uint32_t cell{0};                      ///< the cell it lies in
  std::uint32_t next{std::numeric_limits<std::uint32_t>::max()}; ///< in the cell's list
};

/// A proximity hit (SurfaceCells::findNear).
struct SegmentHit
{
  std::uint32_t segment{0}; ///< index of the piece (SurfaceCells::segment)
  double distance{0.0};     ///< from the query point to the piece
};

/// \brief The cells of the data points restricted to the surface, a registry
/// of flow segments per cell, and proximity by walking cells.
///
/// \details **Cells (a documented deviation).** The paper registers segments in
/// the 3D Voronoi cells of the data points (Qhull). Here the cell of site
/// `p_i` is its tangent polygon (the plane through `p_i` normal to its
/// corrected normal `n_i'`, a square of half-size `extent` times the distance
/// to its farthest clipping site) clipped by the bisector planes of its
/// `neighbours` nearest sites with `n_i . n_j > 0`, so that the two sides of
/// a thin sheet never share cells. Why: one Qhull call per site would not fit
/// the time budget and fails on nearly collinear neighbourhoods, and the full
/// 3D diagram costs 72 s and 1.4 GB at 200k points and fails on planar clouds
/// (measured; docs/algorithm.md). The cells' adjacency (the sites whose
/// bisector bounds a polygon, made symmetric) is the surface-restricted
/// Delaunay graph; membership is the nearest site among a cell's adjacency
/// (exactly the bisector half-spaces, in 3D), crossings are bisector planes.
///
/// **Registry.** Append-only, per family (0 and 1), compact: one array of
/// pieces per family and one list head per cell and family (no allocation per
/// cell). addSegment() splits a segment into per-cell pieces.
///
/// **Proximity.** findNear() walks the cells breadth-first from the query's
/// cell, through cells whose site lies within `d + r_max` (`r_max` the largest
/// circumradius of the cells visited), and returns every registered piece of
/// the family within `d`; no k-d tree query per call.
///
/// **Contract.** compute() needs a cloud and its CurvatureModel
/// (`model.matches(cloud)`; the corrected normals, else the input normals of
/// the records); sites with a non-finite position or no normal get no cell
/// (valid() false) and take no part. Deterministic for any thread count;
/// every const query is thread-safe; addSegment() is not (one writer, no
/// concurrent readers), but the two families' registries are separate: one
/// thread may register and query family 0 while another does family 1. Bad input (empty
/// cloud, a model of another cloud, bad options): PCL_ERROR, compute() returns false,
/// getReport().message says why.
///
/// \code
/// locus::SurfaceCells cells;
/// if (!cells.compute(*cloud, *model)) return;
/// const std::uint32_t c = cells.locate(x, hint);      // the cell of x
/// cells.addSegment(0, line_id, s0, s1, a, b, c);      // family 0 (d1)
/// std::vector<locus::SegmentHit> near;
/// cells.findNear(0, x, d, c, near);                   // pieces within d
/// \endcode
class LOCUS_EXPORTS SurfaceCells
{
public:
  using Ptr = std::shared_ptr<SurfaceCells>;
  using ConstPtr = std::shared_ptr<const SurfaceCells>;
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

  /// \param[in] nr_threads threads of the construction (0 = all cores)
  explicit SurfaceCells(unsigned int nr_threads = 0);

  /// Threads (0 = all cores). Not an option: results do not depend on it.
  void setNumberOfThreads(unsigned int nr_threads);
  /// All options at once (SurfaceCellsOptions documents each field).
  void setOptions(const SurfaceCellsOptions& options) { options_ = options; }
  const SurfaceCellsOptions& getOptions() const { return options_; }
  void setNeighbours(int k) { options_.neighbours = k; }
  void setCandidates(int k) { options_.candidates = k; }
  void setMaxCandidates(int k) { options_.max_candidates = k; }
  void setExtent(double factor) { options_.extent = factor; }

  /// Checks every option; PCL_ERROR names the bad one; the reason goes to
  /// `message` when given. compute() calls it.
  bool validate(std::string* message = nullptr) const;

  /// \brief Builds the cells of `cloud` (its xyz) with the normals of `model`.
  /// \return getReport().success
  template <typename PointT>
  bool compute(const pcl::PointCloud<PointT>& cloud, const CurvatureModel& model)
  {
    std::vector<Eigen::Vector3f> positions(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
      positions[i] = Eigen::Vector3f(cloud[i].x, cloud[i].y, cloud[i].z);
    return build(positions, model, model.matches(cloud));
  }
  /// What the last compute() built.
  const SurfaceCellsReport& getReport() const { return report_; }

  // ---- Cells ---------------------------------------------------------------
  /// Sites (points of the cloud).
  std::size_t size() const { return positions_.size(); }
  /// True when site i has a cell.
  bool valid(std::size_t i) const { return valid_[i] != 0; }
  /// True when the cell of site i is open on a side (a rim of the surface).
  bool boundary(std::size_t i) const { return valid_[i] == 2; }
  const Eigen::Vector3f& site(std::size_t i) const { return positions_[i]; }
  /// The unit normal of the cell's tangent plane.
  const Eigen::Vector3f& normal(std::size_t i) const { return normals_[i]; }
  /// Largest distance from the site to its polygon's vertices.
  float circumradius(std::size_t i) const { return radius_[i]; }
  /// The symmetric adjacency of cell i (sorted site indices).
  CurvatureModel::Span<std::uint32_t> neighbours(std::size_t i) const;
  /// The vertices of cell i's polygon (3D, counter-clockwise about the normal).
  std::vector<Eigen::Vector3f> polygon(std::size_t i) const;

  /// \brief True when `x` is in cell i: no site of its adjacency is nearer
  /// (the bisector half-spaces, in 3D).
  bool contains(std::size_t i, const Eigen::Vector3f& x) const;
  /// \brief The cell of `x` (its nearest site), walking from the cell `hint`
  /// to the adjacent site nearest to `x` until none is nearer. kNone when the
  /// hint has no cell.
  std::uint32_t locate(const Eigen::Vector3f& x, std::uint32_t hint) const;
  /// \brief Where the segment `a -> b` (with `a` in cell i) leaves the cell: the
  /// first bisector of the adjacency it crosses.
  CellExit
  exitCell(std::size_t i, const Eigen::Vector3f& a, const Eigen::Vector3f& b) const;
  /// \brief The segment `a -> b` (with `a` in cell `start`) cut into per-cell
  /// pieces, in order; at most `max_pieces` (the rest stays in the last).
  void splitSegment(const Eigen::Vector3f& a,
                    const Eigen::Vector3f& b,
                    std::uint32_t start,
                    std::vector<CellPiece>& pieces,
                    std::size_t max_pieces = 1024) const;

  // ---- Registry of flow segments --------------------------------------------
  /// Forgets every registered piece (the cells stay).
  void clearSegments();
  /// Forgets the pieces of `family` (0 or 1) only.
  void clearSegments(int family);
  /// Adds `offset` to the line id of every piece of `family` (ids drawn in a
  /// family's own numbering, then placed after another's).
  void offsetLineIds(int family, std::uint32_t offset);
  /// \brief Registers the segment `a -> b` of line `line` of `family` (0 or 1),
  /// from position `s0` to `s1` along the line, `a` in cell `start`: split
  /// into per-cell pieces. Returns the pieces added.
  std::size_t addSegment(int family,
                         std::uint32_t line,
                         float s0,
                         float s1,
                         const Eigen::Vector3f& a,
                         const Eigen::Vector3f& b,
                         std::uint32_t start);
  /// Pieces registered for `family`.
  std::size_t segmentCount(int family) const { return segments_[family & 1].size(); }
  const FlowSegment& segment(int family, std::uint32_t id) const
  {
    return segments_[family & 1][id];
  }
  /// The pieces of `family` in cell i (ids, most recent first).
  void segmentsInCell(int family, std::size_t i, std::vector<std::uint32_t>& out) const;
  /// \brief Every piece of `family` within `distance` of `x` (sorted by id),
  /// walking cells from `hint` (a cell near `x`). False (and `out` empty)
  /// when `x` lies in no cell.
  bool findNear(int family,
                const Eigen::Vector3f& x,
                double distance,
                std::uint32_t hint,
                std::vector<SegmentHit>& out) const;
  /// \brief True when a piece of `family` of a line other than `exclude_line`
  /// lies within `distance` of `x` (findNear's walk, stopped at the first).
  bool anyNear(int family,
               const Eigen::Vector3f& x,
               double distance,
               std::uint32_t hint,
               std::uint32_t exclude_line = kNone) const;
  /// Memory of the registry, in bytes.
  std::size_t registryBytes() const;

private:
  /// The walk of findNear: `visit(piece, distance)` for each piece within
  /// `distance` until it returns true; false when `x` lies in no cell.
  template <class Visit>
  bool walkNear(int family,
                const Eigen::Vector3f& x,
                double distance,
                std::uint32_t hint,
                Visit&& visit) const;

  bool build(const std::vector<Eigen::Vector3f>& positions,
             const CurvatureModel& model,
             bool model_matches);
  /// The unit normal of record i (corrected, else input), or NaN.
  static Eigen::Vector3f normalOf(const CurvatureRecord& record);
  /// Buffers of the polygon clipping (one per thread).
  struct ClipScratch
  {
    std::vector<Eigen::Vector2d> poly, next_poly;
    std::vector<std::int64_t> label, next_label;
  };
  /// The polygon and the edge sites of cell i (one thread's work).
  void buildCell(std::size_t i,
                 const std::vector<std::uint32_t>& sites,
                 ClipScratch& scratch,
                 std::vector<Eigen::Vector2f>& polygon,
                 std::vector<std::int64_t>& edges,
                 float& radius,
                 bool& open) const;
  /// The per-chunk results in site order, then the symmetric adjacency.
  void assemble(std::vector<detail::ChunkCells>& results);
  /// The symmetric adjacency from the edge sites of every polygon (CSR).
  void symmetrize(const std::vector<std::uint32_t>& edge_offsets,
                  const std::vector<std::uint32_t>& edge_sites);
  void countReport();

  SurfaceCellsOptions options_;
  unsigned int threads_{1};
  double spacing_{1.0};
  SurfaceCellsReport report_;
  std::vector<Eigen::Vector3f> positions_;
  std::vector<Eigen::Vector3f> normals_;
  std::vector<std::uint8_t> valid_; ///< 0 none, 1 closed, 2 boundary
  std::vector<float> radius_;
  std::vector<std::uint32_t> polygon_offsets_; ///< per cell, into polygon_
  std::vector<Eigen::Vector2f> polygon_;       ///< in the tangent frame
  std::vector<std::uint32_t> adjacency_offsets_;
  std::vector<std::uint32_t> adjacency_;
  std::vector<FlowSegment> segments_[2];
  std::vector<std::uint32_t> heads_[2]; ///< per cell: last piece, or kNone
};

} // namespace locus
