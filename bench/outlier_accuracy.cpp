// outlier_accuracy: IRLSOutlierRemoval against PCL's StatisticalOutlierRemoval
// and RadiusOutlierRemoval (each at its best parameters from a sweep), on the
// same clouds in one run, scored with docs/quality.md's rule (outliers within
// 3 sigma + 2 h of the true surface count neither way). See bench/README.md.
#include <locus/filters/irls_outlier_removal.h>
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>

#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace {

struct Cloud
{
  std::string label;
  locus::synth::SynthCloud synth;
  locus::synth::Shape::Ptr shape;
  pcl::PointCloud<pcl::PointNormal>::Ptr points;
  std::vector<bool> is_outlier;
  std::vector<double> distance;
};

Cloud
makeCloud(const std::string& shape, double uniform, double blobs)
{
  Cloud c;
  c.shape = locus::synth::makeShape(shape, {});
  locus::synth::GeneratorOptions o;
  o.points = 20000;
  o.noise = 0.25;
  o.outlier_fraction = uniform;
  o.blob_fraction = blobs;
  c.synth = locus::synth::generate(*c.shape, o);
  c.points = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (const auto& p : c.synth.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.curvature = 0.f;
    c.points->push_back(q);
    c.is_outlier.push_back(p.outlier);
    c.distance.push_back(p.outlier ? c.shape->distance(p.position) : 0.0);
  }
  char buf[128];
  std::snprintf(buf,
                sizeof buf,
                "%s %s",
                shape.c_str(),
                blobs > 0 ? "5% blobs"
                          : (uniform > 0.1 ? "20% uniform" : "5% uniform"));
  c.label = buf;
  return c;
}

struct Row
{
  std::string method, params;
  locus::synth::OutlierScores s;
  double seconds;
};

Row
score(const Cloud& c,
      const std::string& method,
      const std::string& params,
      const pcl::Indices& removed,
      double seconds)
{
  std::vector<bool> verdict(c.points->size(), false);
  for (auto i : removed)
    verdict[static_cast<std::size_t>(i)] = true;
  const double ignore = 3.0 * c.synth.noise_sigma + 2.0 * c.synth.spacing;
  return {method,
          params,
          locus::synth::outlierScores(verdict, c.is_outlier, c.distance, ignore),
          seconds};
}

template <typename F>
double
timed(F&& f)
{
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

int
main(int argc, char** argv)
{
  std::string csv_path;
  bool quick = false;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--csv") && a + 1 < argc)
      csv_path = argv[++a];
    else if (!std::strcmp(argv[a], "--quick"))
      quick = true;
    else {
      std::fprintf(stderr, "usage: outlier_accuracy [--quick] [--csv FILE]\n");
      return 2;
    }
  }
  std::vector<std::function<Cloud()>> clouds = {
      [] { return makeCloud("torus", 0.05, 0.0); },
      [] { return makeCloud("torus", 0.20, 0.0); },
      [] { return makeCloud("torus", 0.0, 0.05); },
      [] { return makeCloud("sphere", 0.05, 0.0); },
      [] { return makeCloud("sphere", 0.20, 0.0); },
      [] { return makeCloud("sphere", 0.0, 0.05); }};
  if (quick)
    clouds.resize(3);
  std::FILE* csv = csv_path.empty() ? nullptr : std::fopen(csv_path.c_str(), "w");
  if (csv)
    std::fprintf(csv, "cloud,method,params,precision,recall,f1,points_per_second\n");
  std::printf("20,000 surface points, noise 0.25 h, PCA normals (k = 16), seed 7; "
              "outliers within 3 sigma + 2 h of the surface count neither way.\n\n");
  std::printf(
      "| cloud | method | best parameters | precision | recall | F1 | points/s |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& make : clouds) {
    const Cloud c = make();
    const double n = static_cast<double>(c.points->size());
    const double h = c.synth.spacing;
    std::vector<Row> rows;
    {
      locus::IRLSOutlierRemoval<pcl::PointNormal> f(true);
      f.setInputCloud(c.points);
      pcl::PointCloud<pcl::PointNormal> out;
      const double t = timed([&] { f.filter(out); });
      rows.push_back(
          score(c, "LOCUS IRLSOutlierRemoval", "defaults", *f.getRemovedIndices(), t));
    }
    Row best_sor{"", "", {}, 0.0};
    best_sor.s.f1 = -1.0;
    for (int k : {8, 16, 32, 64})
      for (double sd : {0.5, 1.0, 2.0, 3.0}) {
        pcl::StatisticalOutlierRemoval<pcl::PointNormal> f(true);
        f.setInputCloud(c.points);
        f.setMeanK(k);
        f.setStddevMulThresh(sd);
        pcl::PointCloud<pcl::PointNormal> out;
        const double t = timed([&] { f.filter(out); });
        char p[64];
        std::snprintf(p, sizeof p, "k %d, %.1f sd", k, sd);
        Row r = score(c, "PCL StatisticalOutlierRemoval", p, *f.getRemovedIndices(), t);
        if (r.s.f1 > best_sor.s.f1)
          best_sor = r;
      }
    rows.push_back(best_sor);
    Row best_ror{"", "", {}, 0.0};
    best_ror.s.f1 = -1.0;
    for (double rad : {2.0, 3.0, 4.0, 6.0})
      for (int mn : {2, 4, 8, 16}) {
        pcl::RadiusOutlierRemoval<pcl::PointNormal> f(true);
        f.setInputCloud(c.points);
        f.setRadiusSearch(rad * h);
        f.setMinNeighborsInRadius(mn);
        pcl::PointCloud<pcl::PointNormal> out;
        const double t = timed([&] { f.filter(out); });
        char p[64];
        std::snprintf(p, sizeof p, "r %.0f h, %d neighbours", rad, mn);
        Row r = score(c, "PCL RadiusOutlierRemoval", p, *f.getRemovedIndices(), t);
        if (r.s.f1 > best_ror.s.f1)
          best_ror = r;
      }
    rows.push_back(best_ror);
    for (const auto& r : rows) {
      std::printf("| %s | %s | %s | %.3f | %.3f | %.3f | %.0f |\n",
                  c.label.c_str(),
                  r.method.c_str(),
                  r.params.c_str(),
                  r.s.precision,
                  r.s.recall,
                  r.s.f1,
                  n / r.seconds);
      if (csv)
        std::fprintf(csv,
                     "%s,%s,%s,%.4f,%.4f,%.4f,%.0f\n",
                     c.label.c_str(),
                     r.method.c_str(),
                     r.params.c_str(),
                     r.s.precision,
                     r.s.recall,
                     r.s.f1,
                     n / r.seconds);
    }
    std::fflush(stdout);
  }
  if (csv)
    std::fclose(csv);
  return 0;
}
