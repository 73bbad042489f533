/// \file ground_truth_io.cpp
/// \brief Ground-truth files, their sidecar, and evaluation of estimates.
#include <locus/common/point_types.h>
#include <locus/synth/ground_truth_io.h>
#include <locus/synth/mesh_shape.h>

#include <pcl/console/print.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

namespace locus {
namespace synth {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool
fail(std::string* error, const std::string& message)
{
  PCL_ERROR("[locus::synth] %s\n", message.c_str());
  if (error)
    *error = message;
  return false;
}

const char*
unitName(LengthUnit u)
{
  switch (u) {
  case LengthUnit::Spacing:
    return "h";
  case LengthUnit::Diagonal:
    return "diag";
  default:
    return "absolute";
  }
}

std::string
sidecarPath(const std::string& path)
{
  return path + ".json";
}

} // namespace

bool
writeGroundTruth(const std::string& path,
                 const SynthCloud& cloud,
                 std::string* error,
                 bool binary)
{
  const std::size_t n = cloud.points.size();
  if (n == 0)
    return fail(error, path + ": no points to write");
  io::BlobBuilder b(n);
  using F = pcl::PCLPointField;
  const char* float_names[] = {"x",        "y",           "z",           "normal_x",
                               "normal_y", "normal_z",    "gt_x",        "gt_y",
                               "gt_z",     "gt_normal_x", "gt_normal_y", "gt_normal_z",
                               "gt_k1",    "gt_k2",       "gt_d1_x",     "gt_d1_y",
                               "gt_d1_z",  "gt_d2_x",     "gt_d2_y",     "gt_d2_z"};
  int f[20];
  for (int i = 0; i < 20; ++i)
    f[i] = b.addField(float_names[i], F::FLOAT32);
  const int f_out = b.addField("gt_outlier", F::UINT8);
  const int f_edge = b.addField("gt_near_edge", F::UINT8);
  const int f_bnd = b.addField("gt_boundary", F::UINT8);
  const int f_patch = b.addField("gt_patch", F::INT32);
  const int f_index = b.addField("index", F::UINT32);
  for (std::size_t i = 0; i < n; ++i) {
    const SynthPoint& p = cloud.points[i];
    const SurfacePoint& t = p.truth;
    const double v[20] = {
        p.position.x(), p.position.y(), p.position.z(), p.normal.x(),   p.normal.y(),
        p.normal.z(),   t.position.x(), t.position.y(), t.position.z(), t.normal.x(),
        t.normal.y(),   t.normal.z(),   t.k1,           t.k2,           t.d1.x(),
        t.d1.y(),       t.d1.z(),       t.d2.x(),       t.d2.y(),       t.d2.z()};
    for (int k = 0; k < 20; ++k)
      b.set(i, f[k], p.outlier && k >= 6 ? kNaN : v[k]);
    b.set(i, f_out, p.outlier ? 1 : 0);
    b.set(i, f_edge, t.near_edge ? 1 : 0);
    b.set(i, f_bnd, t.boundary ? 1 : 0);
    b.set(i, f_patch, t.patch);
    b.set(i, f_index, p.index);
  }
  const pcl::PCLPointCloud2 blob = b.release();

  nlohmann::json side;
  side["generator"] = "locus synth";
  side["shape"] = cloud.shape;
  side["parameters"] = cloud.parameters;
  if (!cloud.source.empty()) // a mesh shape: the file rebuilds it
    side["source"] = std::filesystem::absolute(cloud.source).string();
  side["spacing"] = cloud.spacing;
  side["diagonal"] = cloud.diagonal;
  side["noise_sigma"] = cloud.noise_sigma;
  const auto& o = cloud.options;
  side["options"] = {{"points", o.points},
                     {"noise", o.noise},
                     {"noise_unit", unitName(o.noise_unit)},
                     {"normals", o.normals == NormalMode::Exact ? "exact" : "pca"},
                     {"pca_k", o.pca_k},
                     {"outlier_fraction", o.outlier_fraction},
                     {"blob_fraction", o.blob_fraction},
                     {"blob_size", o.blob_size},
                     {"density_variation", o.density_variation},
                     {"holes", o.holes},
                     {"hole_radius", o.hole_radius},
                     {"seed", o.seed}};
  const std::string side_path = sidecarPath(path);
  const std::string tmp = side_path + ".locus-tmp";
  {
    std::ofstream out(tmp);
    out << side.dump(2) << "\n";
    if (!out)
      return fail(error, side_path + ": cannot write");
  }
  if (!io::writeBlob(path, blob, error, binary)) {
    std::filesystem::remove(tmp);
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, side_path, ec);
  if (ec)
    return fail(error, side_path + ": cannot write (" + ec.message() + ")");
  return true;
}

bool
readGroundTruth(const std::string& path, GroundTruth& gt, std::string* error)
{
  gt = GroundTruth();
  const std::string side_path = sidecarPath(path);
  std::ifstream side_in(side_path);
  if (!side_in)
    return fail(error,
                side_path + ": no ground-truth sidecar (is " + path +
                    " a file written by 'locus synth'?)");
  nlohmann::json side;
  try {
    side_in >> side;
    std::map<std::string, double> params =
        side.at("parameters").get<std::map<std::string, double>>();
    std::string shape_error;
    const std::string name = side.at("shape").get<std::string>();
    if (name == "mesh") {
      MeshShapeOptions mo;
      mo.crease_angle = params.at("crease_angle");
      mo.band = params.at("band");
      gt.shape = readMeshShape(side.at("source").get<std::string>(), mo, &shape_error);
    } else {
      gt.shape = makeShape(name, params, &shape_error);
    }
    if (!gt.shape)
      return fail(error, side_path + ": " + shape_error);
    gt.spacing = side.at("spacing").get<double>();
    gt.diagonal = side.at("diagonal").get<double>();
    gt.noise_sigma = side.at("noise_sigma").get<double>();
  } catch (const std::exception& e) {
    return fail(error, side_path + ": bad sidecar (" + std::string(e.what()) + ")");
  }
  io::CloudData data;
  if (!io::readCloud(path, data, error))
    return false;
  const std::size_t n = data.cloud->size();
  auto need = [&](const std::string& name, std::vector<double>& v) {
    if (!io::readField(data.extra, name, v))
      return fail(error, path + ": no '" + name + "' field (not a ground-truth file)");
    return true;
  };
  std::vector<double> gx, gy, gz, nx, ny, nz, k1, k2, d1x, d1y, d1z, d2x, d2y, d2z, out,
      edge, bnd, patch;
  if (!need("gt_x", gx) || !need("gt_y", gy) || !need("gt_z", gz) ||
      !need("gt_normal_x", nx) || !need("gt_normal_y", ny) ||
      !need("gt_normal_z", nz) || !need("gt_k1", k1) || !need("gt_k2", k2) ||
      !need("gt_d1_x", d1x) || !need("gt_d1_y", d1y) || !need("gt_d1_z", d1z) ||
      !need("gt_d2_x", d2x) || !need("gt_d2_y", d2y) || !need("gt_d2_z", d2z) ||
      !need("gt_outlier", out) || !need("gt_near_edge", edge) ||
      !need("gt_boundary", bnd) || !need("gt_patch", patch))
    return false;
  gt.positions.resize(n);
  gt.truth.resize(n);
  gt.outlier.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = (*data.cloud)[i];
    gt.positions[i] = Eigen::Vector3d(p.x, p.y, p.z);
    SurfacePoint& t = gt.truth[i];
    t.position = Eigen::Vector3d(gx[i], gy[i], gz[i]);
    t.normal = Eigen::Vector3d(nx[i], ny[i], nz[i]);
    t.k1 = k1[i];
    t.k2 = k2[i];
    t.d1 = Eigen::Vector3d(d1x[i], d1y[i], d1z[i]);
    t.d2 = Eigen::Vector3d(d2x[i], d2y[i], d2z[i]);
    t.near_edge = edge[i] != 0;
    t.boundary = bnd[i] != 0;
    t.patch = static_cast<int>(patch[i]);
    gt.outlier[i] = out[i] != 0;
  }
  return true;
}

bool
readIndexFile(const std::string& path,
              std::vector<std::uint32_t>& indices,
              std::string* error)
{
  indices.clear();
  std::ifstream in(path);
  if (!in)
    return fail(error, path + ": cannot open");
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string s = line.substr(0, line.find('#'));
    std::istringstream ls(s);
    std::string token;
    if (!(ls >> token))
      continue;
    char* end = nullptr;
    const long long v = std::strtoll(token.c_str(), &end, 10);
    std::string rest;
    if (*end != '\0' || v < 0 || v > std::numeric_limits<std::uint32_t>::max() ||
        (ls >> rest))
      return fail(error,
                  path + ":" + std::to_string(line_no) +
                      ": expected one index, found '" + s + "'");
    indices.push_back(static_cast<std::uint32_t>(v));
  }
  return true;
}

namespace {

/// The distances to the true surface of the surviving inliers, before (the
/// ground truth's noisy positions) and after (the estimate's), overall and
/// near sharp edges.
void
scorePositions(const GroundTruth& gt,
               const io::CloudData& estimate,
               const std::vector<std::size_t>& match,
               Evaluation& r)
{
  const std::size_t m = match.size();
  double before = 0, after = 0, eb = 0, ea = 0;
  std::size_t count = 0, edge_count = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t i = match[j];
    if (gt.outlier[i])
      continue;
    const auto& p = (*estimate.cloud)[j];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      continue;
    const double db = gt.shape->distance(gt.positions[i]);
    const double da = gt.shape->distance(Eigen::Vector3d(p.x, p.y, p.z));
    before += db * db;
    after += da * da;
    ++count;
    if (gt.truth[i].near_edge) {
      eb += db * db;
      ea += da * da;
      ++edge_count;
    }
  }
  if (count) {
    r.has_positions = true;
    r.rms_before = std::sqrt(before / static_cast<double>(count));
    r.rms_after = std::sqrt(after / static_cast<double>(count));
    r.reduction = r.rms_before > 0 ? 1.0 - r.rms_after / r.rms_before : 0.0;
  }
  if (edge_count) {
    r.has_near_edge = true;
    r.rms_near_edge_before = std::sqrt(eb / static_cast<double>(edge_count));
    r.rms_near_edge_after = std::sqrt(ea / static_cast<double>(edge_count));
  }
}

} // namespace

bool
evaluate(const GroundTruth& gt,
         const io::CloudData& estimate,
         const std::vector<std::uint32_t>* removed,
         Evaluation& r,
         std::string* error)
{
  r = Evaluation();
  const std::size_t n = gt.positions.size();
  const std::size_t m = estimate.cloud->size();
  r.ground_truth_points = n;
  r.estimate_points = m;
  // match[j] = ground-truth index of estimate point j.
  std::vector<std::size_t> match(m);
  std::vector<bool> survived(n, false);
  std::vector<double> index_field;
  if (removed) {
    std::vector<bool> gone(n, false);
    for (auto i : *removed) {
      if (i >= n)
        return fail(error,
                    "removed index " + std::to_string(i) + " is out of range (" +
                        std::to_string(n) + " points)");
      gone[i] = true;
    }
    std::size_t j = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (!gone[i]) {
        if (j < m)
          match[j] = i;
        ++j;
      }
    if (j != m)
      return fail(error,
                  "the estimate has " + std::to_string(m) + " points but " +
                      std::to_string(j) + " survive the removed indices");
    r.matching = "removed indices";
  } else if (io::readField(estimate.extra, "index", index_field)) {
    for (std::size_t j = 0; j < m; ++j) {
      const double v = index_field[j];
      if (!(v >= 0) || v >= static_cast<double>(n))
        return fail(error,
                    "index field value out of range at point " + std::to_string(j));
      match[j] = static_cast<std::size_t>(v);
    }
    r.matching = "index field";
  } else {
    if (m != n)
      return fail(error,
                  "the estimate has " + std::to_string(m) +
                      " points, the ground truth " + std::to_string(n) +
                      ": give --removed-indices or keep an 'index' field");
    for (std::size_t j = 0; j < m; ++j)
      match[j] = j;
    r.matching = "order";
  }
  for (auto i : match)
    survived[i] = true;

  // Curvature.
  std::vector<double> k1, k2, dx, dy, dz;
  bool have_k = io::readField(estimate.extra, "k1", k1) &&
                io::readField(estimate.extra, "k2", k2);
  bool have_d = have_k && io::readField(estimate.extra, "d1_x", dx) &&
                io::readField(estimate.extra, "d1_y", dy) &&
                io::readField(estimate.extra, "d1_z", dz);
  if (!have_k) {
    have_k = io::readField(estimate.extra, "pc1", k1) &&
             io::readField(estimate.extra, "pc2", k2);
    have_d = have_k && io::readField(estimate.extra, "principal_curvature_x", dx) &&
             io::readField(estimate.extra, "principal_curvature_y", dy) &&
             io::readField(estimate.extra, "principal_curvature_z", dz);
  }
  if (have_k) {
    r.has_curvature = true;
    std::vector<SurfacePoint> truth;
    std::vector<CurvatureEstimate> est;
    std::vector<bool> mask;
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t i = match[j];
      truth.push_back(gt.truth[i]);
      CurvatureEstimate e;
      e.k1 = k1[j];
      e.k2 = k2[j];
      e.d1 = have_d ? Eigen::Vector3d(dx[j], dy[j], dz[j])
                    : Eigen::Vector3d(kNaN, kNaN, kNaN);
      est.push_back(e);
      mask.push_back(!gt.outlier[i]);
    }
    r.curvature = curvatureErrors(truth, est, mask);
  }

  // Outliers: removed points, or the outlier bit of LOCUS's flags (a foreign
  // `flags`, of another type, is not LOCUS's bits).
  std::vector<double> flags;
  const bool have_flags = io::hasLocusFlags(estimate.extra) &&
                          io::readField(estimate.extra, "flags", flags);
  std::vector<bool> verdict(n, false);
  bool any_verdict = false;
  for (std::size_t i = 0; i < n; ++i)
    if (!survived[i]) {
      verdict[i] = true;
      any_verdict = true;
    }
  if (have_flags) // a --keep-all output marks outliers instead of removing them
    for (std::size_t j = 0; j < m; ++j)
      if (static_cast<std::uint32_t>(flags[j]) & FLAG_OUTLIER) {
        verdict[match[j]] = true;
        any_verdict = true;
      }
  if (any_verdict || removed) {
    r.has_outliers = true;
    std::vector<double> distance(n, 0.0);
    for (std::size_t i = 0; i < n; ++i)
      if (gt.outlier[i])
        distance[i] = gt.shape->distance(gt.positions[i]);
    r.outliers = outlierScores(
        verdict, gt.outlier, distance, 3.0 * gt.noise_sigma + 2.0 * gt.spacing);
  }

  // Positions of surviving inliers, before and after.
  scorePositions(gt, estimate, match, r);
  return true;
}

} // namespace synth
} // namespace locus
