// locus::CurvatureLineTracer: the network of lines of curvature over the
// whole cloud, as a pcl::PCLSurfaceBase.
// Usage: example_curvature_line_tracer IN [OUT.vtk|OUT.obj|OUT.dxf]
#include "example_io.h"

#include <locus/io/polyline_io.h>
#include <locus/surface/curvature_line_tracer.h>

#include <cstdio>
#include <string>
#include <vector>

int
main(int argc, char** argv)
{
  if (!locus_example::start(argc, argv, "IN [OUT.vtk|OUT.obj|OUT.dxf]"))
    return 2;
  locus_example::Cloud::Ptr cloud;
  if (!locus_example::readCloud(argv[1], cloud))
    return 1;

  // No model given: the tracer estimates the curvature and the direction field.
  locus::CurvatureLineTracer<pcl::PointNormal> tracer;
  tracer.setInputCloud(cloud);
  locus::CurvatureLines lines;
  if (!tracer.traceNetwork(lines)) {
    std::fprintf(
        stderr, "error: %s: %s\n", argv[1], tracer.getReport().message.c_str());
    return 1;
  }
  if (lines.lines.empty()) {
    std::fprintf(stderr, "error: %s: no line could be traced\n", argv[1]);
    return 1;
  }
  const locus::CurvatureLineTracerReport& r = tracer.getReport();
  std::printf("%s: %zu lines (%zu closed), %zu samples, length %.4g, coverage %.2f "
              "(d1) / %.2f (d2), %.2f s\n",
              argv[1],
              lines.lines.size(),
              r.closed_lines,
              r.samples,
              r.total_length,
              lines.coverage[0],
              lines.coverage[1],
              r.seconds);

  if (argc == 3) { // the lines as polylines, with their curvature and confidence
    std::vector<locus::io::Polyline> polylines;
    for (const locus::CurvatureLine& line : lines.lines) {
      locus::io::Polyline p;
      p.family = line.family;
      p.id = static_cast<std::uint32_t>(polylines.size());
      p.closed = line.closed;
      for (const locus::LineSample& s : line.samples) {
        p.points.push_back(s.position);
        p.curvature.push_back(s.k_along);
        p.confidence.push_back(s.confidence);
      }
      polylines.push_back(std::move(p));
    }
    std::string error;
    if (!locus::io::writePolylines(argv[2], polylines, &error)) {
      std::fprintf(stderr, "error: %s\n", error.c_str());
      return 1;
    }
  }
  return 0;
}
