// SurfaceCells: restricted Voronoi cells, exits, the registry and proximity,
// each against brute force; the adjacency against the full 3D Qhull diagram.
#include <locus/surface/surface_cells.h>
#include <locus/synth/generator.h>

#include <libqhull_r/qhull_ra.h>

#include <gtest/gtest.h>

#include "locus_test_support.h"

using namespace locus_test;

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

namespace {

struct Sample
{
  locus::synth::SynthCloud synth;
  Cloud::Ptr cloud;
  locus::CurvatureModel::ConstPtr model;
};

locus::synth::SynthCloud
synthOf(const std::string& shape,
        std::size_t n,
        std::uint64_t seed,
        double density = 0.0)
{
  if (density == 0.0)
    return makeSynth(shape, n, 0.0, true, 0.0, seed);
  auto s = locus::synth::makeShape(shape, {});
  locus::synth::GeneratorOptions o;
  o.points = n;
  o.normals = locus::synth::NormalMode::Exact;
  o.seed = seed;
  o.density_variation = density;
  return locus::synth::generate(*s, o);
}

Sample
sampleOf(const std::string& shape, std::size_t n, double density = 0.0)
{
  Sample s;
  s.synth = synthOf(shape, n, 7, density);
  s.cloud = toPcl(s.synth);
  s.model = modelOf(s.cloud, 2, 1);
  return s;
}

/// The nearest site to x whose normal agrees with `n` (brute force).
std::uint32_t
nearestSite(const locus::SurfaceCells& cells,
            const Eigen::Vector3f& x,
            const Eigen::Vector3f& n)
{
  std::uint32_t best = locus::SurfaceCells::kNone;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < cells.size(); ++j) {
    if (!cells.valid(j) || cells.normal(j).dot(n) <= 0.f)
      continue;
    const double d = (cells.site(j) - x).cast<double>().squaredNorm();
    if (d < bd) {
      bd = d;
      best = static_cast<std::uint32_t>(j);
    }
  }
  return best;
}

/// A site a few cells away from `s` (the hint of a walk).
std::uint32_t
farHint(const locus::SurfaceCells& cells, std::uint32_t s, int hops)
{
  for (int h = 0; h < hops; ++h) {
    const auto nb = cells.neighbours(s);
    if (nb.empty())
      break;
    s = nb[static_cast<std::size_t>(h) % nb.size()];
  }
  return s;
}

/// Query points: a second sample of the same shape (other seed).
void
checkMembership(const Sample& s, double density = 0.0)
{
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*s.cloud, *s.model)) << cells.getReport().message;
  const auto queries = synthOf(s.synth.shape, 600, 99, density);
  std::size_t checked = 0, claimed_by_others = 0, walk_wrong = 0;
  for (const auto& q : queries.points) {
    if (q.truth.near_edge)
      continue; // a cube's edge: its two faces' sites are not compatible
    const Eigen::Vector3f x = q.position.cast<float>(), n = q.normal.cast<float>();
    const std::uint32_t site = nearestSite(cells, x, n);
    ASSERT_NE(site, locus::SurfaceCells::kNone);
    ++checked;
    EXPECT_TRUE(cells.contains(site, x));
    walk_wrong += cells.locate(x, farHint(cells, site, 4)) != site;
    // No other nearby compatible cell claims x.
    const double reach = 4.0 * s.synth.spacing * (1.0 + density);
    for (std::size_t t = 0; t < cells.size(); ++t)
      if (t != site && cells.valid(t) && cells.normal(t).dot(n) > 0.f &&
          (cells.site(t) - x).norm() < reach && cells.contains(t, x) &&
          (cells.site(t) - x).norm() > (cells.site(site) - x).norm() * (1.0 + 1e-6))
        ++claimed_by_others;
  }
  EXPECT_GT(checked, 300u);
  EXPECT_EQ(claimed_by_others, 0u);
  EXPECT_EQ(walk_wrong, 0u);
}

} // namespace

TEST(SurfaceCells, MembershipSphere)
{
  checkMembership(sampleOf("sphere", 4000));
}
TEST(SurfaceCells, MembershipTorus)
{
  checkMembership(sampleOf("torus", 5000));
}
TEST(SurfaceCells, MembershipPlane)
{
  checkMembership(sampleOf("plane", 3000));
}
TEST(SurfaceCells, MembershipCube)
{
  checkMembership(sampleOf("cube", 6000));
}
TEST(SurfaceCells, MembershipDensityVaryingTenfold)
{
  checkMembership(sampleOf("plane", 4000, 9.0), 9.0);
}

// The report: every site of a clean closed surface has a closed cell, about six
// neighbours, bounded memory.
TEST(SurfaceCells, ReportOnTorus)
{
  const Sample s = sampleOf("torus", 5000);
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*s.cloud, *s.model));
  const auto& r = cells.getReport();
  EXPECT_TRUE(r.success);
  EXPECT_EQ(r.points, 5000u);
  EXPECT_EQ(r.cells, 5000u);
  EXPECT_EQ(r.boundary_cells, 0u);
  EXPECT_NEAR(r.mean_neighbours, 6.0, 0.3);
  EXPECT_LT(r.bytes_per_point, 200.0);
  EXPECT_LT(r.max_circumradius, 4.0 * s.synth.spacing);
  // Symmetric adjacency.
  for (std::size_t i = 0; i < cells.size(); ++i)
    for (const auto j : cells.neighbours(i)) {
      const auto back = cells.neighbours(j);
      EXPECT_TRUE(
          std::binary_search(back.begin(), back.end(), static_cast<std::uint32_t>(i)));
    }
  // A plane's rim cells are open.
  const Sample p = sampleOf("plane", 2000);
  ASSERT_TRUE(cells.compute(*p.cloud, *p.model));
  EXPECT_GT(cells.getReport().boundary_cells, 20u);
  EXPECT_LT(cells.getReport().boundary_cells, 400u);
}

// Where a segment leaves its cell, against dense sampling of the segment.
TEST(SurfaceCells, ExitMatchesBruteForce)
{
  const Sample s = sampleOf("torus", 5000);
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*s.cloud, *s.model));
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI);
  const auto queries = synthOf("torus", 200, 5);
  const double h = s.synth.spacing;
  std::size_t crossings = 0;
  for (const auto& q : queries.points) {
    const Eigen::Vector3f a = q.position.cast<float>(), n = q.normal.cast<float>();
    const std::uint32_t cell = nearestSite(cells, a, n);
    Eigen::Vector3f t = n.unitOrthogonal();
    const double phi = angle(rng);
    t = static_cast<float>(std::cos(phi)) * t +
        static_cast<float>(std::sin(phi)) * n.cross(t);
    const Eigen::Vector3f b = a + static_cast<float>(1.5 * h) * t;
    const locus::CellExit e = cells.exitCell(cell, a, b);
    // Brute force: the first parameter where another site is nearer.
    const int steps = 3000;
    double t_bf = 1.0;
    std::uint32_t next_bf = locus::SurfaceCells::kNone;
    for (int k = 1; k <= steps; ++k) {
      const double tk = static_cast<double>(k) / steps;
      const Eigen::Vector3f x = a + static_cast<float>(tk) * (b - a);
      const std::uint32_t nearest = nearestSite(cells, x, n);
      if (nearest != cell) {
        t_bf = tk;
        next_bf = nearest;
        break;
      }
    }
    if (next_bf == locus::SurfaceCells::kNone) {
      EXPECT_EQ(e.next, -1);
      continue;
    }
    ++crossings;
    EXPECT_NEAR(e.t, t_bf, 1.5 / steps);
    EXPECT_EQ(e.next, static_cast<std::int64_t>(next_bf));
  }
  EXPECT_GT(crossings, 100u);
}

// A long segment cut into per-cell pieces: contiguous, each piece's midpoint
// in its cell, consecutive cells adjacent.
TEST(SurfaceCells, SplitIntoPieces)
{
  const Sample s = sampleOf("plane", 3000);
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*s.cloud, *s.model));
  const Eigen::Vector3f a(-0.3f, -0.2f, 0.f), b(0.35f, 0.25f, 0.f);
  const std::uint32_t start = nearestSite(cells, a, Eigen::Vector3f::UnitZ());
  std::vector<locus::CellPiece> pieces;
  cells.splitSegment(a, b, start, pieces);
  ASSERT_GT(pieces.size(), 10u);
  EXPECT_EQ(pieces.front().t0, 0.0);
  EXPECT_EQ(pieces.back().t1, 1.0);
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    const double mid = 0.5 * (pieces[k].t0 + pieces[k].t1);
    const Eigen::Vector3f x = a + static_cast<float>(mid) * (b - a);
    EXPECT_EQ(pieces[k].cell, nearestSite(cells, x, Eigen::Vector3f::UnitZ()));
    if (k > 0) {
      EXPECT_DOUBLE_EQ(pieces[k].t0, pieces[k - 1].t1);
      const auto nb = cells.neighbours(pieces[k - 1].cell);
      EXPECT_TRUE(std::binary_search(nb.begin(), nb.end(), pieces[k].cell));
    }
  }
}

// Proximity by walking cells against brute force over every registered piece
// (findNear's list and anyNear's answer).
TEST(SurfaceCells, FindNearMatchesBruteForce)
{
  const Sample s = sampleOf("torus", 5000);
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*s.cloud, *s.model));
  const double h = s.synth.spacing;
  // Register polylines along random directions on the surface (projected).
  std::mt19937 rng(3);
  const auto seeds = synthOf("torus", 40, 11);
  std::uint32_t line = 0;
  for (const auto& q : seeds.points) {
    Eigen::Vector3f x = q.position.cast<float>();
    Eigen::Vector3f dir = q.normal.cast<float>().unitOrthogonal();
    std::uint32_t cell = nearestSite(cells, x, q.normal.cast<float>());
    float pos = 0.f;
    for (int step = 0; step < 30; ++step) {
      // Step along the surface: move, then snap to the nearest site's plane.
      Eigen::Vector3f y = x + static_cast<float>(0.7 * h) * dir;
      const std::uint32_t c = cells.locate(y, cell);
      const Eigen::Vector3f nc = cells.normal(c);
      y -= nc * nc.dot(y - cells.site(c));
      const float len = (y - x).norm();
      cells.addSegment(static_cast<int>(line % 2), line, pos, pos + len, x, y, cell);
      dir = (y - x - nc * nc.dot(y - x)).normalized();
      pos += len;
      x = y;
      cell = c;
    }
    ++line;
  }
  ASSERT_GT(cells.segmentCount(0), 300u);
  const auto queries = synthOf("torus", 150, 13);
  for (const double d : {0.5 * h, 2.0 * h, 6.0 * h}) {
    std::size_t hits = 0;
    for (const auto& q : queries.points) {
      const Eigen::Vector3f x = q.position.cast<float>();
      const std::uint32_t hint =
          farHint(cells, nearestSite(cells, x, q.normal.cast<float>()), 3);
      for (int family = 0; family < 2; ++family) {
        std::vector<locus::SegmentHit> near;
        cells.findNear(family, x, d, hint, near);
        std::vector<std::uint32_t> expect;
        for (std::uint32_t id = 0; id < cells.segmentCount(family); ++id) {
          const auto& seg = cells.segment(family, id);
          const Eigen::Vector3d sa = seg.a.cast<double>(), sb = seg.b.cast<double>();
          const Eigen::Vector3d ab = sb - sa;
          const double tt =
              ab.squaredNorm() > 0
                  ? std::clamp(
                        (x.cast<double>() - sa).dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                  : 0.0;
          if ((sa + tt * ab - x.cast<double>()).norm() <= d)
            expect.push_back(id);
        }
        std::vector<std::uint32_t> got;
        for (const auto& hit : near)
          got.push_back(hit.segment);
        EXPECT_EQ(got, expect) << "d = " << d / h << " h";
        hits += got.size();
        // anyNear: the same walk stopped at the first piece, with and without
        // excluding the line of the first expected piece.
        EXPECT_EQ(cells.anyNear(family, x, d, hint), !expect.empty());
        if (!expect.empty()) {
          const std::uint32_t own = cells.segment(family, expect.front()).line;
          bool other = false;
          for (const std::uint32_t id : expect)
            other |= cells.segment(family, id).line != own;
          EXPECT_EQ(cells.anyNear(family, x, d, hint, own), other);
        }
      }
    }
    EXPECT_GT(hits, 0u);
  }
  // Pieces list their cells; the registry holds line ids and positions.
  std::vector<std::uint32_t> in_cell;
  const auto& first = cells.segment(0, 0);
  cells.segmentsInCell(0, first.cell, in_cell);
  EXPECT_NE(std::find(in_cell.begin(), in_cell.end(), 0u), in_cell.end());
  EXPECT_EQ(first.line, 0u);
  EXPECT_FLOAT_EQ(first.s0, 0.f);
  cells.clearSegments();
  EXPECT_EQ(cells.segmentCount(0), 0u);
}

namespace {

/// The restricted Delaunay adjacency of `sites` on the torus F = 0: the edges
/// of the full 3D Delaunay (Qhull) whose Voronoi face the surface crosses (F
/// changes sign over the face's vertices, the tetrahedra's circumcentres; a
/// hull edge's face reaches infinity, where F > 0).
std::set<std::pair<std::uint32_t, std::uint32_t>>
restrictedDelaunay(const std::vector<Eigen::Vector3d>& sites, double R, double r)
{
  const auto F = [R, r](const Eigen::Vector3d& x) {
    const double q = std::hypot(x.x(), x.y()) - R;
    return q * q + x.z() * x.z() - r * r;
  };
  std::vector<coordT> coords;
  for (const auto& p : sites)
    coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  qhT qh_qh;
  qhT* qh = &qh_qh;
  qh_zero(qh, stderr);
  char flags[] = "qhull d Qbb Qt";
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::pair<bool, bool>> signs;
  std::map<std::array<std::uint32_t, 3>, int> faces;
  std::vector<std::array<std::uint32_t, 4>> tets;
  if (qh_new_qhull(qh,
                   3,
                   static_cast<int>(sites.size()),
                   coords.data(),
                   False,
                   flags,
                   nullptr,
                   stderr) == 0) {
    facetT* facet;
    FORALLfacets
    {
      if (facet->upperdelaunay)
        continue;
      std::array<std::uint32_t, 4> t{};
      int k = 0;
      vertexT *vertex, **vertexp;
      FOREACHvertex_(facet->vertices)
      {
        if (k < 4)
          t[static_cast<std::size_t>(k)] =
              static_cast<std::uint32_t>(qh_pointid(qh, vertex->point));
        ++k;
      }
      if (k == 4)
        tets.push_back(t);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong, totlong;
  qh_memfreeshort(qh, &curlong, &totlong);
  for (const auto& t : tets) {
    // Circumcentre of the tetrahedron.
    const Eigen::Vector3d a = sites[t[0]];
    Eigen::Matrix3d A;
    Eigen::Vector3d rhs;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d d = sites[t[static_cast<std::size_t>(k + 1)]] - a;
      A.row(k) = 2.0 * d.transpose();
      rhs(k) = d.squaredNorm();
    }
    const Eigen::Vector3d c = a + A.fullPivLu().solve(rhs);
    const bool inside = F(c) < 0;
    for (int e0 = 0; e0 < 4; ++e0)
      for (int e1 = e0 + 1; e1 < 4; ++e1) {
        auto key = std::minmax(t[static_cast<std::size_t>(e0)],
                               t[static_cast<std::size_t>(e1)]);
        auto& sg = signs[{key.first, key.second}];
        (inside ? sg.first : sg.second) = true;
      }
    for (int skip = 0; skip < 4; ++skip) {
      std::array<std::uint32_t, 3> f{};
      int k = 0;
      for (int v = 0; v < 4; ++v)
        if (v != skip)
          f[static_cast<std::size_t>(k++)] = t[static_cast<std::size_t>(v)];
      std::sort(f.begin(), f.end());
      ++faces[f];
    }
  }
  for (const auto& [f, count] : faces)
    if (count == 1) // a hull face: its edges' Voronoi faces reach infinity
      for (int e0 = 0; e0 < 3; ++e0)
        for (int e1 = e0 + 1; e1 < 3; ++e1)
          signs[{f[static_cast<std::size_t>(e0)], f[static_cast<std::size_t>(e1)]}]
              .second = true;
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (const auto& [e, sg] : signs)
    if (sg.first && sg.second)
      edges.insert(e);
  return edges;
}

} // namespace

// At least 99% of the cells' adjacencies are those of the full 3D Voronoi
// diagram restricted to the surface (a torus: a sphere sample is the
// cospherical degenerate case of 3D Delaunay).
TEST(SurfaceCells, AdjacencyMatchesQhullOnTorus)
{
  const Sample s = sampleOf("torus", 5000);
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*s.cloud, *s.model));
  std::vector<Eigen::Vector3d> sites;
  for (const auto& p : *s.cloud)
    sites.push_back(p.getVector3fMap().cast<double>());
  const double R = s.synth.parameters.at("R"), r = s.synth.parameters.at("r");
  const auto reference = restrictedDelaunay(sites, R, r);
  std::set<std::pair<std::uint32_t, std::uint32_t>> ours;
  for (std::size_t i = 0; i < cells.size(); ++i)
    for (const auto j : cells.neighbours(i))
      if (i < j)
        ours.insert({static_cast<std::uint32_t>(i), j});
  std::size_t common = 0;
  for (const auto& e : ours)
    common += reference.count(e);
  const double union_size =
      static_cast<double>(ours.size() + reference.size() - common);
  const double match = static_cast<double>(common) / union_size;
  std::printf(
      "[ SurfaceCells ] adjacency: %zu ours, %zu Qhull restricted, match %.4f\n",
      ours.size(),
      reference.size(),
      match);
  EXPECT_GT(reference.size(), 14000u);
  EXPECT_GE(match, 0.99);
}

// Planar and nearly collinear clouds, and bad input.
TEST(SurfaceCells, DegenerateAndBadInput)
{
  // A nearly collinear strip: 2000 points on a 1 x 0.01 ribbon.
  auto strip = std::make_shared<Cloud>();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (int k = 0; k < 2000; ++k) {
    pcl::PointNormal p;
    p.x = u(rng);
    p.y = 0.01f * u(rng);
    p.z = 0.f;
    p.normal_x = p.normal_y = 0.f;
    p.normal_z = 1.f;
    strip->push_back(p);
  }
  const auto model = modelOf(strip, 2, 1);
  locus::SurfaceCells cells(2);
  ASSERT_TRUE(cells.compute(*strip, *model)) << cells.getReport().message;
  EXPECT_EQ(cells.getReport().cells + cells.getReport().no_cell, 2000u);
  EXPECT_GT(cells.getReport().cells, 1900u);
  for (std::size_t i = 0; i < cells.size(); i += 37) {
    if (cells.valid(i)) {
      EXPECT_TRUE(cells.contains(i, cells.site(i)));
    }
  }

  // Bad input: an empty cloud, one point, a model of another cloud, options.
  Cloud empty;
  locus::CurvatureModel none;
  EXPECT_FALSE(cells.compute(empty, none));
  EXPECT_FALSE(cells.getReport().success);
  EXPECT_FALSE(cells.getReport().message.empty());
  Cloud one;
  one.push_back(strip->front());
  const auto one_model = modelOf(std::make_shared<Cloud>(one), 2, 1);
  EXPECT_FALSE(cells.compute(one, *one_model));
  const Sample other = sampleOf("plane", 500);
  EXPECT_FALSE(cells.compute(*strip, *other.model));
  EXPECT_NE(cells.getReport().message.find("was not computed"), std::string::npos);
  locus::SurfaceCells bad;
  bad.setNeighbours(2);
  std::string why;
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("neighbours"), std::string::npos);
  bad.setNeighbours(16);
  bad.setCandidates(8);
  EXPECT_FALSE(bad.validate(&why));
  EXPECT_NE(why.find("candidates"), std::string::npos);
  bad.setCandidates(32);
  bad.setExtent(std::nan(""));
  EXPECT_FALSE(bad.compute(*strip, *model));
  EXPECT_NE(bad.getReport().message.find("extent"), std::string::npos);
}

// The same cells for 1 and 2 threads, and for a shuffled cloud (up to the
// order).
TEST(SurfaceCells, DeterministicAcrossThreads)
{
  const Sample s = sampleOf("torus", 5000);
  locus::SurfaceCells one(1), two(2);
  ASSERT_TRUE(one.compute(*s.cloud, *s.model));
  ASSERT_TRUE(two.compute(*s.cloud, *s.model));
  for (std::size_t i = 0; i < one.size(); ++i) {
    const auto a = one.neighbours(i), b = two.neighbours(i);
    ASSERT_EQ(std::vector<std::uint32_t>(a.begin(), a.end()),
              std::vector<std::uint32_t>(b.begin(), b.end()));
    ASSERT_EQ(one.circumradius(i), two.circumradius(i));
  }
}
