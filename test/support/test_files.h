/// \file test_files.h
/// \brief Files as other tools write them, made byte by byte in the tests:
/// MeshLab/VCG range-scan PLY (a `camera` element before the vertices, vertex
/// `flags` and `quality`, faces with their own `flags`) in ASCII or binary of
/// either byte order, and ASPRS LAS 1.2-1.4 files of any point format. The
/// layouts are written from the format descriptions, independently of the
/// readers (header-only; no LOCUS library needed).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace locus_test {

/// Appends `v` in little- or big-endian byte order.
template <typename T>
void
putBytes(std::string& out, T v, bool big = false)
{
  unsigned char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  if (big)
    std::reverse(raw, raw + sizeof(T));
  out.append(reinterpret_cast<const char*>(raw), sizeof(T));
}

/// A MeshLab-style range scan: vertices on a sphere cap of radius `radius`
/// centred at `centre`, a grid of `side` x `side`, two triangles per cell.
struct MeshLabScan
{
  std::vector<Eigen::Vector3d> xyz;
  std::vector<std::int32_t> flags; ///< VCG bit flags (not LOCUS's)
  std::vector<float> quality;
  std::vector<std::array<int, 3>> faces;
};

inline MeshLabScan
makeMeshLabScan(int side, double radius, const Eigen::Vector3d& centre)
{
  MeshLabScan s;
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j) {
      const double u = -0.5 + i / double(side - 1), v = -0.5 + j / double(side - 1);
      const double w = std::sqrt(radius * radius - u * u - v * v);
      s.xyz.push_back(centre + Eigen::Vector3d(u, v, w));
      s.flags.push_back((i * side + j) % 7 == 0 ? 0x20 : 0); // "selected"
      s.quality.push_back(0.25f * static_cast<float>(i * side + j));
    }
  for (int i = 0; i + 1 < side; ++i)
    for (int j = 0; j + 1 < side; ++j) {
      const int a = i * side + j, b = a + 1, c = a + side, d = c + 1;
      s.faces.push_back({a, b, d});
      s.faces.push_back({a, d, c});
    }
  return s;
}

/// The PLY text of a MeshLab scan: "ascii", "binary_little_endian" or
/// "binary_big_endian"; `double_xyz` writes x y z as double (far coordinates).
inline std::string
meshLabPly(const MeshLabScan& s, const std::string& format, bool double_xyz = false)
{
  static const char* kCamera[23] = {
      "view_px",   "view_py", "view_pz", "x_axisx", "x_axisy", "x_axisz",
      "y_axisx",   "y_axisy", "y_axisz", "z_axisx", "z_axisy", "z_axisz",
      "focal",     "scalex",  "scaley",  "centerx", "centery", "viewportx",
      "viewporty", "k1",      "k2",      "k3",      "k4"};
  std::ostringstream h;
  h << "ply\nformat " << format << " 1.0\ncomment VCGLIB generated\n"
    << "element camera 1\n";
  for (int k = 0; k < 23; ++k)
    h << "property " << (k == 17 || k == 18 ? "int " : "float ") << kCamera[k] << "\n";
  const char* t = double_xyz ? "double" : "float";
  h << "element vertex " << s.xyz.size() << "\nproperty " << t << " x\nproperty " << t
    << " y\nproperty " << t << " z\nproperty int flags\nproperty float quality\n"
    << "element face " << s.faces.size()
    << "\nproperty int flags\nproperty list uchar int vertex_indices\nend_header\n";
  std::string out = h.str();
  // Camera: at (1, 2, 3), identity axes, focal 500, k1..k4 distortion.
  const float cam[23] = {1,   2, 3, 1,   0,   0,   0,   1,    0,     0, 0, 1,
                         500, 1, 1, 320, 240, 640, 480, 0.1f, -0.2f, 0, 0};
  if (format == "ascii") {
    std::ostringstream a;
    a.precision(17);
    for (int k = 0; k < 23; ++k)
      a << (k == 17 || k == 18 ? static_cast<int>(cam[k]) : cam[k])
        << (k < 22 ? " " : "\n");
    for (std::size_t i = 0; i < s.xyz.size(); ++i) {
      if (double_xyz)
        a << s.xyz[i].x() << " " << s.xyz[i].y() << " " << s.xyz[i].z();
      else
        a << float(s.xyz[i].x()) << " " << float(s.xyz[i].y()) << " "
          << float(s.xyz[i].z());
      a << " " << s.flags[i] << " " << s.quality[i] << "\n";
    }
    for (const auto& f : s.faces)
      a << "0 3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
    return out + a.str();
  }
  const bool big = format == "binary_big_endian";
  for (int k = 0; k < 23; ++k) {
    if (k == 17 || k == 18)
      putBytes(out, static_cast<std::int32_t>(cam[k]), big);
    else
      putBytes(out, cam[k], big);
  }
  for (std::size_t i = 0; i < s.xyz.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (double_xyz)
        putBytes(out, s.xyz[i][k], big);
      else
        putBytes(out, static_cast<float>(s.xyz[i][k]), big);
    }
    putBytes(out, s.flags[i], big);
    putBytes(out, s.quality[i], big);
  }
  for (const auto& f : s.faces) {
    putBytes(out, std::int32_t{0}, big);
    putBytes(out, std::uint8_t{3}, big);
    for (int k = 0; k < 3; ++k)
      putBytes(out, static_cast<std::int32_t>(f[k]), big);
  }
  return out;
}

/// One LAS point as a writer holds it.
struct LasPoint
{
  double x, y, z;
  std::uint16_t intensity;
  int return_number, number_of_returns, classification;
  double gps_time;
  std::uint16_t rgb[3];
};

/// LAS points of a small sloped terrain at UTM-like coordinates.
inline std::vector<LasPoint>
makeLasPoints(std::size_t n)
{
  std::vector<LasPoint> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double u = double(i % 10), v = double(i / 10);
    p[i].x = 512345.678 + 0.5 * u;
    p[i].y = 5412345.125 + 0.5 * v;
    p[i].z = 231.5 + 0.01 * u + 0.02 * v;
    p[i].intensity = static_cast<std::uint16_t>(100 + 7 * i);
    p[i].number_of_returns = 1 + static_cast<int>(i % 3);
    p[i].return_number = 1 + static_cast<int>(i % p[i].number_of_returns);
    p[i].classification = i % 4 == 0 ? 6 : 2; // building, ground
    p[i].gps_time = 345678.5 + 0.001 * double(i);
    p[i].rgb[0] = static_cast<std::uint16_t>(256 * (i % 200));
    p[i].rgb[1] = 1000;
    p[i].rgb[2] = 65535;
  }
  return p;
}

/// A LAS 1.`minor` file of point format `format` (0-10) with one VLR, scale
/// 0.001 and offset (500000, 5400000, 0). `claimed` overrides the point count
/// of the header (a header that lies); `record_extra` adds bytes per record.
inline std::string
makeLas(const std::vector<LasPoint>& pts,
        int minor,
        int format,
        long long claimed = -1,
        int record_extra = 0)
{
  static const int kLength[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  const bool extended = format >= 6;
  const int gps = format == 0 || format == 2 ? -1 : extended ? 22 : 20;
  const int rgb = format == 2                                    ? 20
                  : (format == 3 || format == 5)                 ? 28
                  : (format == 7 || format == 8 || format == 10) ? 30
                                                                 : -1;
  const std::uint16_t header_size = minor >= 4 ? 375 : minor == 3 ? 235 : 227;
  const std::size_t vlr = 54 + 10;
  const auto length = static_cast<std::uint16_t>(kLength[format] + record_extra);
  const std::uint64_t count = claimed >= 0 ? std::uint64_t(claimed) : pts.size();
  std::string h(header_size, '\0');
  auto at = [&h](std::size_t offset, auto v) {
    std::memcpy(&h[offset], &v, sizeof(v));
  };
  std::memcpy(&h[0], "LASF", 4);
  h[24] = 1;
  h[25] = static_cast<char>(minor);
  std::memcpy(&h[26], "LOCUS test", 10);
  at(94, header_size);
  at(96, static_cast<std::uint32_t>(header_size + vlr));
  at(100, std::uint32_t{1});
  at(104, static_cast<std::uint8_t>(format));
  at(105, length);
  at(107, static_cast<std::uint32_t>(extended ? 0 : count));
  const double scale[3] = {0.001, 0.001, 0.001}, offset[3] = {500000, 5400000, 0};
  for (int k = 0; k < 3; ++k) {
    at(131 + 8 * k, scale[k]);
    at(155 + 8 * k, offset[k]);
  }
  if (minor >= 4)
    at(247, count);
  std::string out = h;
  std::string v(vlr, '\0'); // a VLR the reader must step over
  std::memcpy(&v[2], "LASF_Projection", 15);
  const std::uint16_t payload = 10;
  std::memcpy(&v[20], &payload, 2);
  out += v;
  for (const auto& p : pts) {
    std::string r(length, '\0');
    auto put = [&r](std::size_t offset, auto value) {
      std::memcpy(&r[offset], &value, sizeof(value));
    };
    put(0, static_cast<std::int32_t>(std::llround((p.x - offset[0]) / scale[0])));
    put(4, static_cast<std::int32_t>(std::llround((p.y - offset[1]) / scale[1])));
    put(8, static_cast<std::int32_t>(std::llround((p.z - offset[2]) / scale[2])));
    put(12, p.intensity);
    if (extended) {
      put(14, static_cast<std::uint8_t>(p.return_number | (p.number_of_returns << 4)));
      put(16, static_cast<std::uint8_t>(p.classification));
    } else {
      put(14, static_cast<std::uint8_t>(p.return_number | (p.number_of_returns << 3)));
      // bit 7 "withheld" set on some points: not part of the class
      put(15,
          static_cast<std::uint8_t>(p.classification | (p.intensity % 2 ? 0x80 : 0)));
    }
    if (gps >= 0)
      put(static_cast<std::size_t>(gps), p.gps_time);
    if (rgb >= 0)
      for (int c = 0; c < 3; ++c)
        put(static_cast<std::size_t>(rgb + 2 * c), p.rgb[c]);
    out += r;
  }
  return out;
}

/// Writes bytes to a file.
inline void
writeBytes(const std::string& path, const std::string& bytes)
{
  std::ofstream(path, std::ios::binary) << bytes;
}

} // namespace locus_test
