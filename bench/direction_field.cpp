// direction_field: PrincipalDirectionField on noisy synthetic clouds (torus
// and ellipsoid, 0.25, 0.5 and 1.0 h). Mean d1
// error against the truth and singularity count before and after global
// smoothing, for several smoothing weights alpha; seconds. See
// bench/README.md.
#include <locus/features/principal_direction_field.h>
#include <locus/features/robust_curvature_estimation.h>
#include <locus/synth/generator.h>
#include <locus/synth/metrics.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

double
seconds(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

double
meanD1Error(const locus::synth::SynthCloud& s, const locus::CurvatureModel& m)
{
  std::vector<locus::synth::SurfacePoint> truth;
  std::vector<locus::synth::CurvatureEstimate> est;
  std::vector<bool> mask;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    truth.push_back(s.points[i].truth);
    locus::synth::CurvatureEstimate e;
    e.k1 = m[i].k1;
    e.k2 = m[i].k2;
    e.d1 = m[i].d1.cast<double>();
    est.push_back(e);
    mask.push_back(!s.points[i].outlier && !(m[i].flags & locus::FLAG_BOUNDARY));
  }
  return locus::synth::curvatureErrors(truth, est, mask).d1_error_deg;
}

} // namespace

int
main(int argc, char** argv)
{
  std::size_t points = 20000;
  unsigned int threads = 0;
  std::string md;
  std::vector<double> alphas{0.1, 0.3, 0.5, 0.7};
  bool clean = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--points" && a + 1 < argc)
      points = static_cast<std::size_t>(std::atol(argv[++a]));
    else if (arg == "--threads" && a + 1 < argc)
      threads = static_cast<unsigned int>(std::atoi(argv[++a]));
    else if (arg == "--md" && a + 1 < argc)
      md = argv[++a];
    else if (arg == "--alpha" && a + 1 < argc)
      alphas = {std::atof(argv[++a])};
    else if (arg == "--clean")
      clean = true;
    else {
      std::fprintf(stderr,
                   "usage: direction_field [--points N] [--threads N] [--md FILE] "
                   "[--alpha A] [--clean]\n");
      return 2;
    }
  }

  std::string out;
  auto emit = [&](const std::string& line) {
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
    out += line + "\n";
  };
  char buf[512];
  std::snprintf(buf,
                sizeof(buf),
                "# direction_field: %zu points, PCA normals (k = 16), seed 7, threads "
                "%u (0 = all)\n",
                points,
                threads);
  emit(buf);
  emit("d1 error: mean angle in degrees against the true d1 (locus::synth::"
       "curvatureErrors, near-umbilic truth skipped). `estimate` = stage 1's "
       "field, `field` = after the umbilic-region step (alpha 0), `smoothed` = "
       "after global smoothing. Singularities: PrincipalDirectionField's count "
       "(class doc). Seconds: the field alone (regions, smoothing, two counts) "
       "and stage 1 + field, per 20k points.\n");
  emit("| shape | noise | alpha | d1 estimate | d1 field | d1 smoothed | "
       "singularities before | after | index sum after | L-BFGS iterations | "
       "field s | s per 20k (stage 1 + field) |");
  emit("|---|---|---|---|---|---|---|---|---|---|---|---|");
  for (const std::string shape_name : {"torus", "ellipsoid"})
    for (double noise : clean ? std::vector<double>{0.0, 0.25, 0.5, 1.0}
                              : std::vector<double>{0.25, 0.5, 1.0}) {
      const auto shape = locus::synth::makeShape(shape_name, {});
      locus::synth::GeneratorOptions o;
      o.points = points;
      o.noise = noise;
      o.normals = noise == 0.0 ? locus::synth::NormalMode::Exact
                               : locus::synth::NormalMode::Pca;
      const locus::synth::SynthCloud s = locus::synth::generate(*shape, o);
      auto cloud = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
      for (const auto& p : s.points) {
        pcl::PointNormal q;
        q.getVector3fMap() = p.position.cast<float>();
        q.getNormalVector3fMap() = p.normal.cast<float>();
        q.curvature = 0.f;
        cloud->push_back(q);
      }
      const auto t0 = std::chrono::steady_clock::now();
      locus::RobustCurvatureEstimation<pcl::PointNormal,
                                       pcl::PointNormal,
                                       pcl::PrincipalCurvatures>
          est(threads);
      est.setInputCloud(cloud);
      est.setInputNormals(cloud);
      pcl::PointCloud<pcl::PrincipalCurvatures> curvatures;
      est.compute(curvatures);
      const double stage1 = seconds(t0);
      const auto model = est.getModel();
      const double d1_estimate = meanD1Error(s, *model);
      std::vector<double> row_alphas{0.0};
      row_alphas.insert(row_alphas.end(), alphas.begin(), alphas.end());
      double d1_field = 0.0;
      for (double alpha : row_alphas) {
        locus::PrincipalDirectionField<pcl::PointNormal> field(threads);
        field.setInputCloud(cloud);
        field.setCurvatureModel(model);
        field.setSmoothing(alpha);
        locus::CurvatureModel result;
        if (!field.compute(result)) {
          std::fprintf(stderr,
                       "%s %.2f alpha %.1f: compute failed\n",
                       shape_name.c_str(),
                       noise,
                       alpha);
          return 1;
        }
        // The field before smoothing: the first run, without alpha.
        if (alpha == 0.0)
          d1_field = meanD1Error(s, result);
        char alpha_text[16], smoothed_text[16];
        std::snprintf(alpha_text, sizeof(alpha_text), "%.1f", alpha);
        std::snprintf(
            smoothed_text, sizeof(smoothed_text), "%.2f", meanD1Error(s, result));
        const double per20k = (stage1 + field.getReport().seconds) * 20000.0 /
                              static_cast<double>(points);
        std::snprintf(buf,
                      sizeof(buf),
                      "| %s | %.2f h | %s | %.2f | %.2f | %s | %zu | %zu | %g | %d | "
                      "%.2f | %.2f |",
                      shape_name.c_str(),
                      noise,
                      alpha == 0.0 ? "off" : alpha_text,
                      d1_estimate,
                      d1_field,
                      alpha == 0.0 ? "-" : smoothed_text,
                      field.getSingularitiesBeforeSmoothing().size(),
                      field.getSingularities().size(),
                      field.getReport().index_sum,
                      field.getReport().iterations,
                      field.getReport().seconds,
                      per20k);
        emit(buf);
      }
    }
  if (!md.empty()) {
    FILE* f = std::fopen(md.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "cannot write %s\n", md.c_str());
      return 1;
    }
    std::fputs(out.c_str(), f);
    std::fclose(f);
  }
  return 0;
}
