/// \file curvature_quad_mesher.h
/// \brief CurvatureQuadMesher: a curvature-aligned quad-dominant mesh from the
/// network of lines of curvature (paper sections 5.2 and 6; ALGORITHM.md
/// stage 6).
/// \ingroup surface
#pragma once

#include <locus/common/curvature_model.h>
#include <locus/common/export.h>
#include <locus/common/stage.h>
#include <locus/surface/curvature_line_tracer.h>
#include <locus/surface/surface_cells.h>

#include <pcl/PolygonMesh.h>
#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/surface/reconstruction.h>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace locus {

namespace detail {
/// The tracer's options with a constant spacing `S` (h): what a regular mesh
/// needs (ALGORITHM.md stage 5: on a torus the adaptive rule's `d(kappa)`
/// grows without bound on the top and bottom circles). With `turn` > 0 the
/// spacing shrinks on curved shapes (CurvatureLineTracerOptions::spacing_turn;
/// `S` is then its upper bound).
LOCUS_EXPORTS CurvatureLineTracerOptions constantSpacingLines(double spacing,
                                                              double turn = 0.0);
} // namespace detail

/// \brief Options of CurvatureQuadMesher (the class has a setter of the same
/// name for each field). Lengths are in multiples of the cloud's spacing `h`.
struct CurvatureQuadMesherOptions
{
  /// Crossings (and snapped ends) closer than this are one vertex: where
  /// several lines meet, or a crossing seen from two segment pairs.
  double merge_radius{0.5};
  /// A crossing in the tangent plane is kept only when the two re-projected
  /// points (one on each segment) are at most this far apart in 3D.
  double max_crossing_gap{1.0};
  /// An open line's end within this distance of a line of the other family
  /// that it does not cross snaps onto it (a T-junction vertex); 0 = never.
  double snap_distance{2.0};
  /// A crossing, and a snap, needs the normals of the two lines there to agree
  /// within this angle (degrees): no vertex joins lines on the two sides of a
  /// crease, and no end snaps across one onto the next face.
  double normal_angle{30.0};
  /// A loop of half-edges oriented with the normals and of at most this
  /// degree is a face.
  int max_face_degree{6};
  /// Gaps (loops beyond max_face_degree, oriented with the normals, away from
  /// a scan boundary) become one n-gon face when `fill_gaps` is on and both
  /// bounds hold: degree at most max_gap_degree, perimeter at most
  /// max_gap_perimeter (h). Else they stay holes (CurvatureQuadMesherReport).
  bool fill_gaps{true};
  int max_gap_degree{16};
  double max_gap_perimeter{60.0};
  /// Split each quad along its shorter diagonal (the other one when only it
  /// keeps both triangles turning with the normals) and every larger face by
  /// ear clipping in its mean plane.
  bool triangulate{false};
  /// The tracer's options when the mesher traces the lines itself (no
  /// setLines()): the constant-spacing mode by default, at `S = 10 h` shrunk
  /// to as little as 5 h on curved shapes (`spacing_turn` 0.4 radians of
  /// normal turn between neighbouring lines: the torus keeps 10 h, the bunny
  /// gets 5 h; docs/algorithm.md).
  CurvatureLineTracerOptions line_options{detail::constantSpacingLines(10.0, 0.4)};
};

namespace detail {
/// Checks every field of `options` (see OptionCheck).
LOCUS_EXPORTS void checkOptions(const CurvatureQuadMesherOptions& options,
                                OptionCheck& check);
} // namespace detail

/// A boundary loop of the mesh (a hole, or the rim of a scan).
struct QuadMeshHole
{
  std::size_t degree{0}; ///< edges of the loop
  double length{0.0};    ///< perimeter (absolute)
  /// Mean of the loop's vertices (where it is).
  Eigen::Vector3f centre{Eigen::Vector3f::Zero()};
  /// True when the loop runs along the scan's rim (a data point with an open
  /// SurfaceCells cell lies within the loop's longest edge of it); false for
  /// a gap inside a closed surface (where lines stopped).
  bool scan_boundary{false};
};

/// \brief What the mesher did in its last reconstruct().
struct CurvatureQuadMesherReport : StageStatus
{
  std::size_t points{0};                 ///< of the input cloud
  std::size_t lines{0};                  ///< lines meshed
  bool lines_traced{false};              ///< the lines were traced here (no setLines())
  CurvatureLineTracerReport line_report; ///< the tracer's, when traced here
  std::size_t crossings{0};              ///< crossings found (before merging)
  std::size_t snapped_ends{0};           ///< open line ends snapped onto a line
  std::size_t merged_crossings{0};       ///< crossings merged into another one's vertex
  std::size_t trimmed_ends{0};           ///< open line ends cut at their last vertex
  std::size_t pruned_edges{0}; ///< dangling edges removed (a vertex of valence 1)
  /// The quad-dominant mesh (before triangulation):
  std::size_t vertices{0}; ///< referenced by a face
  std::size_t edges{0};
  std::size_t faces{0};
  /// Faces of degree 3, 4, 5 and more than 5.
  std::array<std::size_t, 4> faces_by_degree{0, 0, 0, 0};
  double quad_ratio{0.0}; ///< quads / faces
  std::size_t interior_vertices{0};
  std::size_t irregular_vertices{0}; ///< interior vertices of valence != 4
  std::size_t boundary_loops{0};     ///< loops that are not faces
  std::vector<QuadMeshHole> holes;   ///< every boundary loop
  std::size_t filled_gaps{0};        ///< loops made one n-gon face (fill_gaps)
  /// Vertices whose faces formed more than one fan, split into one vertex per
  /// fan (repaired).
  std::size_t split_vertices{0};
  /// Faces dropped because an edge would have had more than two faces
  /// (repaired; 0 by construction).
  std::size_t dropped_faces{0};
  /// Edges of the output with more than two faces, or used twice in one
  /// direction: always 0 (checked on the output).
  std::size_t non_manifold_edges{0};
  /// V - E + F of the output (0 for a closed torus, 2 for a sphere).
  long euler_characteristic{0};
  std::size_t output_faces{0};   ///< faces written (triangles when triangulated)
  double lines_seconds{0.0};     ///< tracing (when traced here)
  double crossings_seconds{0.0}; ///< crossings, snaps, merging
  double mesh_seconds{0.0};      ///< half-edges, faces, repair
  double output_seconds{0.0};    ///< triangulation, attributes, output
};

/// \brief The half-edge structure the faces were walked on (before the
/// non-manifold vertices are split and before triangulation). Half-edge `h`
/// leaves vertex `origin[h]`; `twin[h]` is `h ^ 1`; `next[h]` leaves the head of
/// `h` and is the half-edge before `twin[h]` in the counter-clockwise order
/// around the head's normal, so that faces run counter-clockwise. Every
/// half-edge is in one loop (`loop[h]`); `loop_kind` says per loop: 1 a face,
/// 2 a filled gap (a face too), 0 a boundary loop.
struct QuadMeshHalfEdges
{
  std::vector<Eigen::Vector3f> positions;              ///< per vertex
  std::vector<Eigen::Vector3f> normals;                ///< per vertex, unit
  std::vector<std::uint32_t> origin, twin, next, loop; ///< per half-edge
  std::vector<std::uint8_t> loop_kind;                 ///< per loop
};

namespace detail {

/// The mesher's input on plain arrays.
struct QuadMeshInput
{
  const std::vector<CurvatureLine>* lines{nullptr};
  const SurfaceCells* cells{nullptr}; ///< with the lines' segments registered
  double spacing{0.0};                ///< h (absolute)
  /// Per data point, packed 0x00RRGGBB colour / intensity (empty: none).
  std::vector<std::uint32_t> rgb;
  std::vector<float> intensity;
};

/// The mesher's output: vertices (with normals, colour, intensity when the
/// input has them) and faces (vertex indices, counter-clockwise around the
/// normals).
struct QuadMeshOutput
{
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::uint32_t> rgb;
  std::vector<float> intensity;
  std::vector<std::vector<std::uint32_t>> faces;
};

/// \brief The mesher's non-template core (curvature_quad_mesher.cpp): the
/// crossings, the half-edges, the faces and the report's counts. Returns false
/// with `report.message` set.
LOCUS_EXPORTS bool meshLines(const QuadMeshInput& input,
                             const CurvatureQuadMesherOptions& options,
                             QuadMeshOutput& output,
                             QuadMeshHalfEdges& half_edges,
                             CurvatureQuadMesherReport& report);

/// The output as a PolygonMesh: fields x y z normal_x normal_y normal_z, then rgb
/// and intensity when present.
LOCUS_EXPORTS void toPolygonMesh(const QuadMeshOutput& mesh, pcl::PolygonMesh& output);

} // namespace detail

/// \brief A curvature-aligned quad-dominant mesh from the lines of curvature
/// (Kalogerakis, Nowrouzezahrai, Simari, McCrae, Singh, "Extracting lines of
/// curvature from noisy point clouds", CAD 41(4), 2009, sections 5.2 and 6).
///
/// \details **Input.** A cloud with normals and either the lines (setLines():
/// a CurvatureLines result of CurvatureLineTracer::traceNetwork on this cloud,
/// its registry included), or nothing more: the mesher then traces the network
/// itself with `line_options` (the constant-spacing mode, `S` from 5 to 10 h
/// by the curvature, by default: regular meshes need it) and the model of
/// setCurvatureModel() when given. The tracer it owns works on a `pcl::PointNormal`
/// copy of the input (xyz and normals: all the tracer reads), so any PointT with
/// normals works.
///
/// **Vertices** (the paper's section 5.2). Per cell of SurfaceCells, every
/// registered piece of family 0 is tested against the pieces of family 1 in
/// the cell and in its adjacent cells (so a crossing at a cell border is not
/// missed); a pair is tested once, on the whole line segments the pieces
/// belong to, projected onto the tangent plane of the cell's site. A
/// documented equivalent of the paper's sweep line: cells hold a few pieces,
/// and brute force over them is exact and simpler. The vertex is the midpoint of
/// the two re-projected points (the points of the two segments at the crossing
/// parameters), its normal the mean of the two segments' interpolated normals;
/// a crossing needs those points within `max_crossing_gap` and those normals
/// within `normal_angle`. Each segment parameter has a margin of 0.02 (a
/// crossing at a sample shared by two segment pairs, each tested in another
/// cell's plane, is otherwise missed by both). Crossings within `merge_radius`
/// are one vertex (mean position and normal).
/// An open line's end within `snap_distance` of a line of the other family
/// it does not cross there snaps onto that line (a vertex on it): T-junctions
/// become vertices. Colour and intensity, when the input has them, are a
/// weighted linear fit in the vertex's tangent plane (weights `exp(-(d /
/// h)^2)`) over its nearest data point and that cell's neighbours, clamped to
/// their range.
///
/// **Edges and faces** (section 6). Edges join consecutive vertices along each
/// line (a closed line closes its loop); the pieces past a line's last vertex
/// are trimmed; an edge repeated by another line is kept once; dangling edges
/// (a vertex of valence 1) are pruned. Per vertex, its edges are sorted
/// counter-clockwise in its tangent plane around its normal; `next(h)` is the
/// half-edge before `twin(h)` in that order at the head of `h`; the loops of
/// `next` are walked until every half-edge is used. A loop oriented with the
/// normals (positive area in the plane of its mean normal, which must be at
/// least half a unit long: no loop around a tube) of at most `max_face_degree`
/// edges is a face; a larger one is a gap, filled with one n-gon face when it
/// is short (`max_gap_degree`, `max_gap_perimeter`) and not on a scan boundary
/// (`fill_gaps`); every other loop is a boundary loop (report: holes, each
/// told apart as a scan boundary or a gap in a closed surface). A loop through
/// a vertex twice is never a face. Non-manifold configurations are repaired:
/// a vertex whose faces form several fans is split into one vertex per fan,
/// and a face that would give an edge a third face (or reuse a directed edge)
/// is dropped; the output is checked. With `triangulate`, quads are split along
/// their shorter diagonal (or the other, in a concave quad) and larger faces by
/// ear clipping.
///
/// **Output.** reconstruct(pcl::PolygonMesh&): `output.cloud` is overwritten
/// with the mesh's vertices (x y z normal_x normal_y normal_z, then rgb and
/// intensity when PointT has them), one `pcl::Vertices` per face,
/// counter-clockwise around the normals. reconstruct(PointCloud<PointT>&,
/// std::vector<pcl::Vertices>&) returns PointT vertices: xyz always, the
/// normal only when PointT has normal fields, rgb and intensity when it has
/// them; other fields keep PointT's defaults. The search tree of
/// pcl::SurfaceReconstruction is not built (`check_tree_` false).
///
/// **Deviations** (docs/algorithm.md, "Stage 6's mesh as implemented"): brute
/// force per cell instead of a sweep line; the T-junction snap; the loop rules
/// (face degree, gaps, orientation) and the repairs, where the paper is silent.
///
/// **Contract.** Deterministic (the tracer is sequential; threads only speed
/// up its field and cells). Bad input (no or empty cloud, lines of another
/// cloud, bad options): PCL_ERROR, empty output, getReport().message says why.
/// Degenerate lines (no crossing at all) give an empty mesh and success.
/// setIndices() is not used (PCL_WARN): the whole cloud is meshed, since the
/// lines' registry holds one cell per input point. Vertex colours are opaque
/// (alpha 255); the input's alpha is not read.
///
/// \code
/// locus::CurvatureQuadMesher<pcl::PointNormal> mesher;
/// mesher.setInputCloud(cloud);            // with normals (denoised)
/// mesher.setCurvatureModel(field.getModel()); // optional
/// pcl::PolygonMesh mesh;
/// mesher.reconstruct(mesh);               // quads along the principal directions
/// std::cout << mesher.getReport().quad_ratio << "\n";
/// \endcode
template <typename PointT>
class CurvatureQuadMesher : public pcl::SurfaceReconstruction<PointT>
{
protected:
  using PointCloud = pcl::PointCloud<PointT>;
  using PointCloudConstPtr = typename PointCloud::ConstPtr;
  using pcl::SurfaceReconstruction<PointT>::input_;
  using pcl::SurfaceReconstruction<PointT>::check_tree_;

public:
  using Ptr = std::shared_ptr<CurvatureQuadMesher<PointT>>;
  using ConstPtr = std::shared_ptr<const CurvatureQuadMesher<PointT>>;

  /// \param[in] nr_threads threads of the tracer's field and cells (0 = all)
  explicit CurvatureQuadMesher(unsigned int nr_threads = 0)
  {
    check_tree_ = false;
    setNumberOfThreads(nr_threads);
  }

  /// Threads (0 = all cores). Not an option: results do not depend on it.
  void setNumberOfThreads(unsigned int nr_threads);
  unsigned int getNumberOfThreads() const { return threads_; }

  /// The cloud to mesh; forgets lines traced here (not those of setLines()).
  void setInputCloud(const PointCloudConstPtr& cloud) override;
  /// \brief The model the tracer follows when the mesher traces the lines
  /// (see CurvatureLineTracer::setCurvatureModel). \return false (PCL_ERROR)
  /// when it does not match the input cloud.
  bool setCurvatureModel(const CurvatureModel::ConstPtr& model);
  void resetCurvatureModel();
  /// \brief Mesh these lines (traced on the input cloud, with the registry
  /// they were registered in) instead of tracing them; null to trace again.
  void setLines(std::shared_ptr<const CurvatureLines> lines);
  const std::shared_ptr<const CurvatureLines>& getLines() const { return lines_; }

  /// All options at once (CurvatureQuadMesherOptions documents each field).
  void setOptions(const CurvatureQuadMesherOptions& options);
  const CurvatureQuadMesherOptions& getOptions() const { return options_; }
  void setMergeRadius(double r) { options_.merge_radius = r; }
  void setMaxCrossingGap(double g) { options_.max_crossing_gap = g; }
  void setSnapDistance(double d) { options_.snap_distance = d; }
  void setNormalAngle(double degrees) { options_.normal_angle = degrees; }
  void setMaxFaceDegree(int n) { options_.max_face_degree = n; }
  void setFillGaps(bool fill) { options_.fill_gaps = fill; }
  void setMaxGapDegree(int n) { options_.max_gap_degree = n; }
  void setMaxGapPerimeter(double p) { options_.max_gap_perimeter = p; }
  void setTriangulate(bool on) { options_.triangulate = on; }
  bool getTriangulate() const { return options_.triangulate; }
  /// The tracer's options (forgets lines traced here).
  void setLineOptions(const CurvatureLineTracerOptions& options);
  /// Progress in [0, 1] of the tracing; return false to cancel.
  void setProgressCallback(ProgressCallback callback)
  {
    progress_ = std::move(callback);
  }

  /// \brief Checks every option and the input (a non-empty cloud, a model or
  /// lines that match it); PCL_ERROR names the bad option; the reason goes to
  /// `message` when given.
  bool validate(std::string* message = nullptr) const;

  /// \brief The mesh (see the class doc); on failure `output` is empty and
  /// getReport().message says why (no input cloud included).
  void reconstruct(pcl::PolygonMesh& output) override;
  /// \brief The mesh's PointT vertices and faces (see the class doc).
  void reconstruct(pcl::PointCloud<PointT>& points,
                   std::vector<pcl::Vertices>& polygons) override;

  /// What the last reconstruct() did.
  const CurvatureQuadMesherReport& getReport() const { return report_; }
  /// The half-edges of the last reconstruct() (QuadMeshHalfEdges).
  const QuadMeshHalfEdges& getHalfEdgeMesh() const { return half_edges_; }
  /// The lines the last reconstruct() meshed (traced or given).
  const std::shared_ptr<const CurvatureLines>& getMeshedLines() const
  {
    return meshed_;
  }

protected:
  std::string getClassName() const override { return "CurvatureQuadMesher"; }
  void performReconstruction(pcl::PolygonMesh& output) override;
  void performReconstruction(pcl::PointCloud<PointT>& points,
                             std::vector<pcl::Vertices>& polygons) override;

private:
  /// Lines (given or traced), the core; false with the report's message set.
  bool run(detail::QuadMeshOutput& mesh);
  /// The lines traced on the input (cached until the input or options change).
  bool traceLines();

  CurvatureQuadMesherOptions options_;
  unsigned int threads_{1};
  ProgressCallback progress_;
  CurvatureModel::ConstPtr input_model_;
  std::shared_ptr<const CurvatureLines> lines_;  ///< given (setLines)
  std::shared_ptr<const CurvatureLines> traced_; ///< traced here, cached
  CurvatureLineTracerReport traced_report_;
  std::shared_ptr<const CurvatureLines> meshed_;
  QuadMeshHalfEdges half_edges_;
  CurvatureQuadMesherReport report_;
};

} // namespace locus

#ifdef PCL_NO_PRECOMPILE
#include <locus/surface/impl/curvature_quad_mesher.hpp>
#endif
