/// \file line_clouds.cpp
/// \brief The benchmark clouds of line_clouds.h.
#include "line_clouds.h"

#include <cstdio>

namespace locus_bench {

pcl::PointCloud<pcl::PointNormal>::Ptr
toPointNormals(const locus::synth::SynthCloud& synth)
{
  auto c = std::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  for (const auto& p : synth.points) {
    pcl::PointNormal q;
    q.getVector3fMap() = p.position.cast<float>();
    q.getNormalVector3fMap() = p.normal.cast<float>();
    q.curvature = 0.f;
    c->push_back(q);
  }
  return c;
}

LineCloud
makeLineCloud(const std::string& shape,
              std::size_t points,
              double noise,
              locus::synth::NormalMode normals,
              int holes)
{
  LineCloud c;
  c.shape = locus::synth::makeShape(shape, {});
  locus::synth::GeneratorOptions g;
  g.points = points;
  g.seed = 7;
  g.normals = normals;
  // The spacing of the clean sample (for the noise in h).
  locus::synth::GeneratorOptions clean = g;
  clean.normals = locus::synth::NormalMode::Exact;
  const auto clean_cloud = locus::synth::generate(*c.shape, clean);
  c.h = clean_cloud.spacing;
  for (const auto& p : clean_cloud.points)
    c.clean.push_back(p.position);
  c.diag = c.shape->boundingBox().diagonal().norm();
  c.noise_h = noise >= 0.0 ? noise : -noise * 0.01 * c.diag / c.h;
  g.noise = c.noise_h;
  g.holes = holes;
  c.synth = locus::synth::generate(*c.shape, g);
  c.cloud = toPointNormals(c.synth);
  char label[64];
  if (noise < 0.0)
    std::snprintf(label, sizeof label, "%.2g%% diag (%.2f h)", -noise, c.noise_h);
  else
    std::snprintf(label, sizeof label, "%.2f h", noise);
  c.label = label;
  return c;
}

} // namespace locus_bench
