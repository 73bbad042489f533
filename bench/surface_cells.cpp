// surface_cells: SurfaceCells build time and memory at 20k, 200k and 1M points
// (1 and 2 threads), proximity queries per second, and beside them the full
// 3D Delaunay / Voronoi diagram of Qhull (qhull d Qbb Qt) on the same clouds.
// Each measurement runs in a child process, so that its peak resident memory
// is its own. See bench/README.md.
#include <locus/surface/surface_cells.h>
#include <locus/synth/generator.h>

#include <libqhull_r/qhull_ra.h>

#include <malloc.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

namespace {

double
since(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

struct Torus
{
  pcl::PointCloud<pcl::PointXYZ> cloud;
  locus::CurvatureModel model;
  double h{0.0};
};

/// A clean torus sample with its exact normals as the model's corrected
/// normals (the cells read only those and the spacing).
Torus
makeTorus(std::size_t n)
{
  auto shape = locus::synth::makeShape("torus", {});
  locus::synth::GeneratorOptions o;
  o.points = n;
  o.normals = locus::synth::NormalMode::Exact;
  const auto s = locus::synth::generate(*shape, o);
  Torus t;
  for (const auto& p : s.points)
    t.cloud.push_back(pcl::PointXYZ(static_cast<float>(p.position.x()),
                                    static_cast<float>(p.position.y()),
                                    static_cast<float>(p.position.z())));
  t.h = s.spacing;
  t.model.reset(n, locus::CurvatureModel::fingerprint(t.cloud), s.spacing);
  for (std::size_t i = 0; i < n; ++i) {
    t.model.record(i).corrected_normal = s.points[i].normal.cast<float>();
    t.model.record(i).flags = 0;
  }
  return t;
}

/// A field of /proc/self/status in kB (VmRSS:, VmHWM:).
double
statusKb(const char* key)
{
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f)
    return 0.0;
  char line[256];
  double kb = 0.0;
  const std::size_t n = std::strlen(key);
  while (std::fgets(line, sizeof line, f))
    if (std::strncmp(line, key, n) == 0)
      kb = std::atof(line + n);
  std::fclose(f);
  return kb;
}

/// Runs this program again as `--one WHAT N THREADS` (a fresh process: fork
/// alone would inherit OpenMP's thread pool); returns the seconds it prints
/// and its peak resident memory in MB.
std::pair<double, double>
measure(const char* self, const std::string& what, std::size_t n, unsigned int threads)
{
  int fd[2];
  if (pipe(fd) != 0)
    return {-1, -1};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    dup2(fd[1], 1);
    const std::string ns = std::to_string(n), ts = std::to_string(threads);
    execl(self,
          self,
          "--one",
          what.c_str(),
          ns.c_str(),
          ts.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fd[1]);
  char buffer[128] = {0};
  const ssize_t got = read(fd[0], buffer, sizeof buffer - 1);
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  double s = -1.0, mb = -1.0;
  if (got > 0 && std::sscanf(buffer, "%lf %lf", &s, &mb) != 2)
    s = mb = -1.0;
  return {s, mb};
}

double
qhullDelaunay(const pcl::PointCloud<pcl::PointXYZ>& cloud)
{
  std::vector<coordT> coords;
  for (const auto& p : cloud)
    coords.insert(coords.end(), {p.x, p.y, p.z});
  const auto start = std::chrono::steady_clock::now();
  qhT qh_qh;
  qhT* qh = &qh_qh;
  qh_zero(qh, stderr);
  char flags[] = "qhull d Qbb Qt";
  qh_new_qhull(qh,
               3,
               static_cast<int>(cloud.size()),
               coords.data(),
               False,
               flags,
               nullptr,
               stderr);
  const double s = since(start);
  std::size_t tets = 0;
  facetT* facet;
  FORALLfacets
  {
    tets += !facet->upperdelaunay;
  }
  std::fprintf(stderr, "  qhull: %zu tetrahedra\n", tets);
  return s;
}

} // namespace

int
main(int argc, char** argv)
{
  if (argc == 5 && std::string(argv[1]) == "--one") {
    // One measurement in this process: print its seconds.
    const std::string what = argv[2];
    const auto n = static_cast<std::size_t>(std::atol(argv[3]));
    const auto threads = static_cast<unsigned int>(std::atoi(argv[4]));
    const Torus t = makeTorus(n);
    // The peak resident memory of the work alone: the generator's peak is
    // forgotten (clear_refs 5 resets VmHWM), then VmHWM - VmRSS.
    malloc_trim(0);
    if (FILE* f = std::fopen("/proc/self/clear_refs", "w")) {
      std::fputs("5", f);
      std::fclose(f);
    }
    const double base = statusKb("VmRSS:");
    double s = 0.0;
    if (what == "qhull")
      s = qhullDelaunay(t.cloud);
    else if (what == "cells") {
      locus::SurfaceCells cells(threads);
      cells.compute(t.cloud, t.model);
      s = cells.getReport().seconds;
    }
    std::printf("%.6f %.3f\n", s, (statusKb("VmHWM:") - base) / 1024.0);
    return 0;
  }
  std::vector<std::size_t> sizes{20000, 200000, 1000000};
  bool qhull_large = true;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--quick") {
      sizes = {20000, 200000};
      qhull_large = false;
    }
  }
  std::printf(
      "| points | threads | build s | points/s | cells bytes/point | peak RSS MB "
      "over the cloud and model | boundary cells | mean neighbours |\n"
      "|---|---|---|---|---|---|---|---|\n");
  for (const std::size_t n : sizes) {
    const Torus t = makeTorus(n);
    for (const unsigned int threads : {1u, 2u}) {
      const auto m = measure(argv[0], "cells", n, threads);
      locus::SurfaceCells cells(threads);
      cells.compute(t.cloud, t.model);
      const locus::SurfaceCellsReport& report = cells.getReport();
      std::printf("| %zu | %u | %.2f | %.0f | %.1f | %.0f | %zu | %.2f |\n",
                  n,
                  threads,
                  m.first,
                  n / m.first,
                  report.bytes_per_point,
                  m.second,
                  report.boundary_cells,
                  report.mean_neighbours);
      std::fflush(stdout);
    }
  }
  // Proximity: lines registered on the 200k torus, queries at 2 h and 6 h.
  {
    const Torus t = makeTorus(200000);
    locus::SurfaceCells cells(2);
    cells.compute(t.cloud, t.model);
    std::mt19937 rng(1);
    std::uniform_int_distribution<std::size_t> pick(0, t.cloud.size() - 1);
    for (std::uint32_t line = 0; line < 2000; ++line) {
      std::uint32_t c = static_cast<std::uint32_t>(pick(rng));
      Eigen::Vector3f x = cells.site(c);
      Eigen::Vector3f dir = cells.normal(c).unitOrthogonal();
      for (int step = 0; step < 40; ++step) {
        Eigen::Vector3f y = x + static_cast<float>(0.7 * t.h) * dir;
        const std::uint32_t next = cells.locate(y, c);
        const Eigen::Vector3f nn = cells.normal(next);
        y -= nn * nn.dot(y - cells.site(next));
        cells.addSegment(0, line, step, step + 1, x, y, c);
        dir = (y - x - nn * nn.dot(y - x)).normalized();
        x = y;
        c = next;
      }
    }
    std::printf(
        "\nregistry: %zu pieces, %.1f MB\n\n| query distance | queries/s (1 thread) "
        "| mean hits |\n|---|---|---|\n",
        cells.segmentCount(0),
        cells.registryBytes() / 1048576.0);
    for (const double d : {2.0, 6.0}) {
      std::vector<locus::SegmentHit> hits;
      std::size_t total = 0;
      const std::size_t queries = 50000;
      const auto start = std::chrono::steady_clock::now();
      for (std::size_t q = 0; q < queries; ++q) {
        const std::uint32_t c = static_cast<std::uint32_t>(pick(rng));
        cells.findNear(0, cells.site(c), d * t.h, c, hits);
        total += hits.size();
      }
      const double s = since(start);
      std::printf("| %.0f h | %.0f | %.1f |\n",
                  d,
                  queries / s,
                  static_cast<double>(total) / queries);
    }
  }
  std::printf(
      "\n| points | Qhull 3D Delaunay s | peak RSS MB over the cloud and model |\n"
      "|---|---|---|\n");
  for (const std::size_t n : {std::size_t(20000), std::size_t(200000)}) {
    if (n > 20000 && !qhull_large)
      break;
    const auto m = measure(argv[0], "qhull", n, 1);
    std::printf("| %zu | %.2f | %.0f |\n", n, m.first, m.second);
    std::fflush(stdout);
  }
  return 0;
}
