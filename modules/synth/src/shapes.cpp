/// \file shapes.cpp
/// \brief Analytic test surfaces: sampling, exact geometry, closest points.
/// \details Conventions (docs/algorithm.md): outward unit normal n, shape
/// operator S with dN = S dp (sphere of radius r: k1 = k2 = +1/r), k1 >= k2,
/// d1 the direction of k1, d2 = n x d1.
///
/// Umbilic convention: where k1 = k2 (sphere, plane, cube faces, ellipsoid
/// umbilics, flat points) d1 is the reference tangent of the normal: the unit
/// projection of +z onto the tangent plane, or of +x where the normal is
/// (within 1e-9) parallel to z. The plane and the cube faces use the fixed
/// edge directions documented on their classes instead.
/// \ingroup synth
#include <locus/synth/shapes.h>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace locus {
namespace synth {

// ---------------------------------------------------------------------------
// Random
// ---------------------------------------------------------------------------

Random::Random(std::uint64_t seed) : engine_(seed) {}

double
Random::uniform()
{
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double
Random::uniform(double lo, double hi)
{
  return lo + (hi - lo) * uniform();
}

double
Random::gaussian()
{
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Box-Muller; 1 - u is in (0, 1], so the logarithm is finite.
  const double u1 = 1.0 - uniform();
  const double u2 = uniform();
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 6.283185307179586476925 * u2;
  spare_ = radius * std::sin(angle);
  has_spare_ = true;
  return radius * std::cos(angle);
}

std::uint64_t
Random::index(std::uint64_t n)
{
  if (n <= 1)
    return 0;
  // Reject the lowest 2^64 mod n values: the rest is a multiple of n long.
  const std::uint64_t threshold = (std::uint64_t{0} - n) % n;
  for (;;) {
    const std::uint64_t x = engine_();
    if (x >= threshold)
      return x % n;
  }
}

Eigen::Vector3d
Random::unitVector()
{
  for (;;) {
    const double x = gaussian();
    const double y = gaussian();
    const double z = gaussian();
    const Eigen::Vector3d v(x, y, z);
    const double norm = v.norm();
    if (norm > 1e-12)
      return v / norm;
  }
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// \brief The documented umbilic tangent: unit projection of +z onto the
/// tangent plane of `n`, or of +x where n is parallel to z.
Eigen::Vector3d
referenceTangent(const Eigen::Vector3d& n)
{
  Eigen::Vector3d t = Eigen::Vector3d::UnitZ() - n.z() * n;
  if (t.norm() < 1e-9)
    t = Eigen::Vector3d::UnitX() - n.x() * n;
  return t.normalized();
}

/// Builds a SurfacePoint, ordering the curvatures so that k1 >= k2.
SurfacePoint
makeSurfacePoint(const Eigen::Vector3d& p,
                 const Eigen::Vector3d& n,
                 double ka,
                 const Eigen::Vector3d& da,
                 double kb)
{
  SurfacePoint sp;
  sp.position = p;
  sp.normal = n;
  if (ka >= kb) {
    sp.k1 = ka;
    sp.k2 = kb;
    sp.d1 = da;
  } else {
    sp.k1 = kb;
    sp.k2 = ka;
    sp.d1 = n.cross(da);
  }
  sp.d2 = sp.normal.cross(sp.d1);
  return sp;
}

/// \brief Geometry at `p` of an implicit surface from the gradient `g` and
/// Hessian `h` of F there: S = P H P / |g|, eigen-decomposed in the tangent
/// plane (closed form for the symmetric 2x2 matrix).
SurfacePoint
geometryFromDerivatives(const Eigen::Vector3d& p,
                        const Eigen::Vector3d& g,
                        const Eigen::Matrix3d& h)
{
  const double gn = g.norm();
  if (!(gn > 0.0) || !std::isfinite(gn)) {
    SurfacePoint sp;
    sp.position = p;
    sp.normal.setConstant(kNaN);
    sp.k1 = sp.k2 = kNaN;
    sp.d1.setConstant(kNaN);
    sp.d2.setConstant(kNaN);
    return sp;
  }
  const Eigen::Vector3d n = g / gn;
  const Eigen::Vector3d t1 = referenceTangent(n);
  const Eigen::Vector3d t2 = n.cross(t1);
  // In the tangent frame P t_i = t_i, so t_i^T (P H P) t_j = t_i^T H t_j.
  const double a = t1.dot(h * t1) / gn;
  const double b = 0.5 * (t1.dot(h * t2) + t2.dot(h * t1)) / gn;
  const double c = t2.dot(h * t2) / gn;
  const double mean = 0.5 * (a + c);
  const double radius = std::hypot(0.5 * (a - c), b);
  double theta = 0.0;
  // Umbilic (to rounding): keep the reference tangent as d1.
  if (radius > 1e-12 * std::max({std::abs(a), std::abs(c), 1e-300}))
    theta = 0.5 * std::atan2(2.0 * b, a - c);
  const Eigen::Vector3d d1 = std::cos(theta) * t1 + std::sin(theta) * t2;
  return makeSurfacePoint(p, n, mean + radius, d1, mean - radius);
}

/// Composite 5-point Gauss-Legendre over [x0, x1] x [y0, y1], n x n cells.
template <typename Function>
double
integrate2D(const Function& f, double x0, double x1, double y0, double y1, int n)
{
  static const double nodes[5] = {-0.9061798459386640,
                                  -0.5384693101056831,
                                  0.0,
                                  0.5384693101056831,
                                  0.9061798459386640};
  static const double weights[5] = {0.2369268850561891,
                                    0.4786286704993665,
                                    0.5688888888888889,
                                    0.4786286704993665,
                                    0.2369268850561891};
  const double hx = (x1 - x0) / n;
  const double hy = (y1 - y0) / n;
  double sum = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double cx = x0 + (i + 0.5) * hx;
      const double cy = y0 + (j + 0.5) * hy;
      for (int a = 0; a < 5; ++a)
        for (int b = 0; b < 5; ++b)
          sum += weights[a] * weights[b] *
                 f(cx + 0.5 * hx * nodes[a], cy + 0.5 * hy * nodes[b]);
    }
  return sum * 0.25 * hx * hy;
}

// ---------------------------------------------------------------------------
// Plane
// ---------------------------------------------------------------------------

/// \brief Square z = 0, |x|, |y| <= size/2; normal +z, d1 = +x, d2 = +y.
/// \details `boundary` within `band` of the square's edge.
class PlaneShape final : public Shape
{
public:
  PlaneShape(double size, double band) : size_(size), band_(band) {}
  std::string name() const override { return "plane"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"size", size_}, {"band", band_}};
  }
  double area() const override { return size_ * size_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double h = 0.5 * size_;
    const double x = rng.uniform(-h, h);
    const double y = rng.uniform(-h, h);
    return at(x, y);
  }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    const double h = 0.5 * size_;
    return at(std::clamp(p.x(), -h, h), std::clamp(p.y(), -h, h));
  }
  Eigen::AlignedBox3d boundingBox() const override
  {
    const double h = 0.5 * size_;
    return {Eigen::Vector3d(-h, -h, 0.0), Eigen::Vector3d(h, h, 0.0)};
  }

private:
  SurfacePoint at(double x, double y) const
  {
    SurfacePoint sp = makeSurfacePoint(Eigen::Vector3d(x, y, 0.0),
                                       Eigen::Vector3d::UnitZ(),
                                       0.0,
                                       Eigen::Vector3d::UnitX(),
                                       0.0);
    sp.boundary = 0.5 * size_ - std::max(std::abs(x), std::abs(y)) < band_;
    return sp;
  }
  double size_;
  double band_;
};

// ---------------------------------------------------------------------------
// Sphere
// ---------------------------------------------------------------------------

/// \brief Sphere of radius r about the origin; umbilic everywhere, d1 the
/// reference tangent (towards +z along the meridian; +x-projection at the
/// poles).
class SphereShape final : public Shape
{
public:
  explicit SphereShape(double r) : r_(r) {}
  std::string name() const override { return "sphere"; }
  std::map<std::string, double> parameters() const override { return {{"r", r_}}; }
  double area() const override { return 4.0 * kPi * r_ * r_; }
  SurfacePoint sample(Random& rng) const override { return at(rng.unitVector()); }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    const double norm = p.norm();
    if (!(norm > 0.0))
      return at(Eigen::Vector3d::UnitZ());
    return at(p / norm);
  }
  Eigen::AlignedBox3d boundingBox() const override
  {
    return {Eigen::Vector3d::Constant(-r_), Eigen::Vector3d::Constant(r_)};
  }

private:
  SurfacePoint at(const Eigen::Vector3d& n) const
  {
    return makeSurfacePoint(r_ * n, n, 1.0 / r_, referenceTangent(n), 1.0 / r_);
  }
  double r_;
};

// ---------------------------------------------------------------------------
// Cylinder
// ---------------------------------------------------------------------------

/// \brief Open cylinder of radius r about the z axis, z in [-height/2,
/// height/2]. k1 = 1/r with d1 around the circumference, k2 = 0 with d2 = +z.
/// `boundary` within `band` of a rim.
class CylinderShape final : public Shape
{
public:
  CylinderShape(double r, double height, double band) : r_(r), h_(height), band_(band)
  {}
  std::string name() const override { return "cylinder"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"r", r_}, {"height", h_}, {"band", band_}};
  }
  double area() const override { return kTwoPi * r_ * h_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double u = rng.uniform(0.0, kTwoPi);
    const double z = rng.uniform(-0.5 * h_, 0.5 * h_);
    return at(u, z);
  }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    return at(std::atan2(p.y(), p.x()), std::clamp(p.z(), -0.5 * h_, 0.5 * h_));
  }
  Eigen::AlignedBox3d boundingBox() const override
  {
    return {Eigen::Vector3d(-r_, -r_, -0.5 * h_), Eigen::Vector3d(r_, r_, 0.5 * h_)};
  }

private:
  SurfacePoint at(double u, double z) const
  {
    const double cu = std::cos(u);
    const double su = std::sin(u);
    SurfacePoint sp = makeSurfacePoint(Eigen::Vector3d(r_ * cu, r_ * su, z),
                                       Eigen::Vector3d(cu, su, 0.0),
                                       1.0 / r_,
                                       Eigen::Vector3d(-su, cu, 0.0),
                                       0.0);
    sp.boundary = 0.5 * h_ - std::abs(z) < band_;
    return sp;
  }
  double r_;
  double h_;
  double band_;
};

// ---------------------------------------------------------------------------
// Torus
// ---------------------------------------------------------------------------

/// \brief Torus about the z axis, p = ((R + r cos v) cos u, (R + r cos v)
/// sin u, r sin v), outward normal (away from the tube's centre circle).
/// \details k1 = 1/r along the meridian (d1 = dp/dv normalised), k2 =
/// cos v / (R + r cos v) along the parallel; d2 = n x d1 = (sin u, -cos u, 0).
/// Area-uniform: u uniform, v by rejection with acceptance
/// (R + r cos v) / (R + r).
class TorusShape final : public Shape
{
public:
  TorusShape(double R, double r) : R_(R), r_(r) {}
  std::string name() const override { return "torus"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"R", R_}, {"r", r_}};
  }
  double area() const override { return 4.0 * kPi * kPi * R_ * r_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double u = rng.uniform(0.0, kTwoPi);
    for (;;) {
      const double v = rng.uniform(0.0, kTwoPi);
      if (rng.uniform() * (R_ + r_) < R_ + r_ * std::cos(v))
        return at(u, v);
    }
  }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    // On the axis every u is equally close: atan2(0, 0) = 0 picks u = 0.
    const double u = std::atan2(p.y(), p.x());
    const double rho = std::hypot(p.x(), p.y());
    // Closest point of the centre circle, then radially out to the tube.
    const double v = std::atan2(p.z(), rho - R_);
    return at(u, v);
  }
  Eigen::AlignedBox3d boundingBox() const override
  {
    const double e = R_ + r_;
    return {Eigen::Vector3d(-e, -e, -r_), Eigen::Vector3d(e, e, r_)};
  }

private:
  SurfacePoint at(double u, double v) const
  {
    const double cu = std::cos(u), su = std::sin(u);
    const double cv = std::cos(v), sv = std::sin(v);
    const double rho = R_ + r_ * cv;
    return makeSurfacePoint(Eigen::Vector3d(rho * cu, rho * su, r_ * sv),
                            Eigen::Vector3d(cv * cu, cv * su, sv),
                            1.0 / r_,
                            Eigen::Vector3d(-sv * cu, -sv * su, cv),
                            cv / rho);
  }
  double R_;
  double r_;
};

// ---------------------------------------------------------------------------
// Cube
// ---------------------------------------------------------------------------

/// \brief Surface of [-side/2, side/2]^3.
/// \details Faces (patch): 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z. On the face of
/// axis a, d1 = the unit vector of axis (a + 1) mod 3 (an edge direction),
/// d2 = n x d1; k1 = k2 = 0. `near_edge` within `band` of an edge of the
/// face. Points on an edge or corner get the face of the first axis with
/// the largest coordinate magnitude.
class CubeShape final : public Shape
{
public:
  CubeShape(double side, double band) : s_(side), band_(band) {}
  std::string name() const override { return "cube"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"side", s_}, {"band", band_}};
  }
  double area() const override { return 6.0 * s_ * s_; }
  SurfacePoint sample(Random& rng) const override
  {
    const int face = static_cast<int>(rng.index(6));
    const int axis = face / 2;
    const double h = 0.5 * s_;
    Eigen::Vector3d p;
    p[axis] = (face % 2 == 0) ? h : -h;
    p[(axis + 1) % 3] = rng.uniform(-h, h);
    p[(axis + 2) % 3] = rng.uniform(-h, h);
    return at(p, face);
  }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    const double h = 0.5 * s_;
    const Eigen::Vector3d excess = p.cwiseAbs() - Eigen::Vector3d::Constant(h);
    int axis = 0;
    excess.maxCoeff(&axis); // first axis of the largest excess
    Eigen::Vector3d q;
    if (excess[axis] > 0.0) {
      // Outside: clamping gives the closest point.
      for (int i = 0; i < 3; ++i)
        q[i] = std::clamp(p[i], -h, h);
    } else {
      // Inside: push out to the nearest face.
      q = p;
      q[axis] = p[axis] >= 0.0 ? h : -h;
    }
    const int face = 2 * axis + (q[axis] > 0.0 ? 0 : 1);
    return at(q, face);
  }
  Eigen::AlignedBox3d boundingBox() const override
  {
    const double h = 0.5 * s_;
    return {Eigen::Vector3d::Constant(-h), Eigen::Vector3d::Constant(h)};
  }

private:
  SurfacePoint at(const Eigen::Vector3d& p, int face) const
  {
    const int axis = face / 2;
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    n[axis] = (face % 2 == 0) ? 1.0 : -1.0;
    Eigen::Vector3d d1 = Eigen::Vector3d::Zero();
    d1[(axis + 1) % 3] = 1.0;
    SurfacePoint sp = makeSurfacePoint(p, n, 0.0, d1, 0.0);
    sp.patch = face;
    const double h = 0.5 * s_;
    const double a = std::abs(p[(axis + 1) % 3]);
    const double b = std::abs(p[(axis + 2) % 3]);
    sp.near_edge = h - std::max(a, b) < band_;
    return sp;
  }
  double s_;
  double band_;
};

// ---------------------------------------------------------------------------
// Ellipsoid
// ---------------------------------------------------------------------------

double
ellipseRoot(double r0, double z0, double z1, double g)
{
  const double n0 = r0 * z0;
  double s0 = z1 - 1.0;
  double s1 = (g < 0.0 ? 0.0 : std::hypot(n0, z1) - 1.0);
  double s = 0.0;
  for (int i = 0; i < 2200; ++i) {
    s = 0.5 * (s0 + s1);
    if (s == s0 || s == s1)
      break;
    const double ratio0 = n0 / (s + r0);
    const double ratio1 = z1 / (s + 1.0);
    g = ratio0 * ratio0 + ratio1 * ratio1 - 1.0;
    if (g > 0.0)
      s0 = s;
    else if (g < 0.0)
      s1 = s;
    else
      break;
  }
  return s;
}

double
ellipsoidRoot(double r0, double r1, double z0, double z1, double z2, double g)
{
  const double n0 = r0 * z0;
  const double n1 = r1 * z1;
  double s0 = z2 - 1.0;
  double s1 = (g < 0.0 ? 0.0 : Eigen::Vector3d(n0, n1, z2).stableNorm() - 1.0);
  double s = 0.0;
  for (int i = 0; i < 2200; ++i) {
    s = 0.5 * (s0 + s1);
    if (s == s0 || s == s1)
      break;
    const double ratio0 = n0 / (s + r0);
    const double ratio1 = n1 / (s + r1);
    const double ratio2 = z2 / (s + 1.0);
    g = ratio0 * ratio0 + ratio1 * ratio1 + ratio2 * ratio2 - 1.0;
    if (g > 0.0)
      s0 = s;
    else if (g < 0.0)
      s1 = s;
    else
      break;
  }
  return s;
}

/// Closest point of the ellipse (e0 >= e1 > 0) to (y0, y1) >= 0 (Eberly).
void
closestOnEllipse(double e0, double e1, double y0, double y1, double& x0, double& x1)
{
  if (y1 > 0.0) {
    if (y0 > 0.0) {
      const double z0 = y0 / e0;
      const double z1 = y1 / e1;
      const double g = z0 * z0 + z1 * z1 - 1.0;
      if (g != 0.0) {
        const double r0 = (e0 / e1) * (e0 / e1);
        const double s = ellipseRoot(r0, z0, z1, g);
        x0 = r0 * y0 / (s + r0);
        x1 = y1 / (s + 1.0);
      } else {
        x0 = y0;
        x1 = y1;
      }
    } else {
      x0 = 0.0;
      x1 = e1;
    }
  } else {
    const double numer0 = e0 * y0;
    const double denom0 = e0 * e0 - e1 * e1;
    if (numer0 < denom0) {
      const double xde0 = numer0 / denom0;
      x0 = e0 * xde0;
      x1 = e1 * std::sqrt(std::max(0.0, 1.0 - xde0 * xde0));
    } else {
      x0 = e0;
      x1 = 0.0;
    }
  }
}

/// \brief Closest point of the ellipsoid (e0 >= e1 >= e2 > 0) to y >= 0, by
/// D. Eberly, "Distance from a point to an ellipse, an ellipsoid, or a
/// hyperellipsoid" (bisection on the Lagrange multiplier: global and exact to
/// rounding).
Eigen::Vector3d
closestOnEllipsoid(const Eigen::Vector3d& e, const Eigen::Vector3d& y)
{
  Eigen::Vector3d x;
  if (y[2] > 0.0) {
    if (y[1] > 0.0) {
      if (y[0] > 0.0) {
        const double z0 = y[0] / e[0], z1 = y[1] / e[1], z2 = y[2] / e[2];
        const double g = z0 * z0 + z1 * z1 + z2 * z2 - 1.0;
        if (g != 0.0) {
          const double r0 = (e[0] / e[2]) * (e[0] / e[2]);
          const double r1 = (e[1] / e[2]) * (e[1] / e[2]);
          const double s = ellipsoidRoot(r0, r1, z0, z1, z2, g);
          x[0] = r0 * y[0] / (s + r0);
          x[1] = r1 * y[1] / (s + r1);
          x[2] = y[2] / (s + 1.0);
        } else
          x = y;
      } else {
        x[0] = 0.0;
        closestOnEllipse(e[1], e[2], y[1], y[2], x[1], x[2]);
      }
    } else {
      x[1] = 0.0;
      if (y[0] > 0.0)
        closestOnEllipse(e[0], e[2], y[0], y[2], x[0], x[2]);
      else {
        x[0] = 0.0;
        x[2] = e[2];
      }
    }
  } else {
    const double denom0 = e[0] * e[0] - e[2] * e[2];
    const double denom1 = e[1] * e[1] - e[2] * e[2];
    const double numer0 = e[0] * y[0];
    const double numer1 = e[1] * y[1];
    bool computed = false;
    if (numer0 < denom0 && numer1 < denom1) {
      const double xde0 = numer0 / denom0;
      const double xde1 = numer1 / denom1;
      const double discr = 1.0 - xde0 * xde0 - xde1 * xde1;
      if (discr > 0.0) {
        x[0] = e[0] * xde0;
        x[1] = e[1] * xde1;
        x[2] = e[2] * std::sqrt(discr);
        computed = true;
      }
    }
    if (!computed) {
      x[2] = 0.0;
      closestOnEllipse(e[0], e[1], y[0], y[1], x[0], x[1]);
    }
  }
  return x;
}

/// \brief Ellipsoid x^2/a^2 + y^2/b^2 + z^2/c^2 = 1, outward normal.
/// \details Geometry from the implicit form (four umbilics for a > b > c,
/// where d1 is the reference tangent). Sampling: a uniform direction d is
/// mapped to (a dx, b dy, c dz) and accepted with probability
/// min(a, b, c) |(dx/a, dy/b, dz/c)|, the area ratio of that linear map over
/// its maximum. Closest point: Eberly's bisection (global).
class EllipsoidShape final : public Shape
{
public:
  EllipsoidShape(double a, double b, double c) : axes_(a, b, c)
  {
    const Eigen::Vector3d inv2 = axes_.cwiseInverse().cwiseAbs2();
    area_ = integrate2D(
        [&](double t, double phi) {
          const double s2 = 1.0 - t * t;
          const double q = s2 * (std::cos(phi) * std::cos(phi) * inv2[0] +
                                 std::sin(phi) * std::sin(phi) * inv2[1]) +
                           t * t * inv2[2];
          return std::sqrt(q);
        },
        -1.0,
        1.0,
        0.0,
        kTwoPi,
        24);
    area_ *= axes_.prod();
    // Axis order by decreasing semi-axis, for Eberly's algorithm.
    order_ = {0, 1, 2};
    std::stable_sort(order_.begin(), order_.end(), [&](int i, int j) {
      return axes_[i] > axes_[j];
    });
  }
  std::string name() const override { return "ellipsoid"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"a", axes_[0]}, {"b", axes_[1]}, {"c", axes_[2]}};
  }
  double area() const override { return area_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double min_axis = axes_.minCoeff();
    for (;;) {
      const Eigen::Vector3d d = rng.unitVector();
      const double accept = min_axis * d.cwiseQuotient(axes_).norm();
      if (rng.uniform() < accept)
        return at(d.cwiseProduct(axes_));
    }
  }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    Eigen::Vector3d e, y;
    for (int i = 0; i < 3; ++i) {
      e[i] = axes_[order_[i]];
      y[i] = std::abs(p[order_[i]]);
    }
    const Eigen::Vector3d x = closestOnEllipsoid(e, y);
    Eigen::Vector3d q;
    for (int i = 0; i < 3; ++i)
      q[order_[i]] = std::copysign(x[i], p[order_[i]]);
    return at(q);
  }
  Eigen::AlignedBox3d boundingBox() const override { return {-axes_, axes_}; }

private:
  SurfacePoint at(const Eigen::Vector3d& p) const
  {
    const Eigen::Vector3d inv2 = axes_.cwiseInverse().cwiseAbs2();
    return geometryFromDerivatives(
        p, 2.0 * p.cwiseProduct(inv2), Eigen::Matrix3d(2.0 * inv2.asDiagonal()));
  }
  Eigen::Vector3d axes_;
  double area_{0.0};
  std::array<int, 3> order_{};
};

// ---------------------------------------------------------------------------
// Parametric patches (saddle, monkey saddle, helicoid)
// ---------------------------------------------------------------------------

/// Derivatives of a parametrisation x(u, v).
struct PatchDerivatives
{
  Eigen::Vector3d x, xu, xv, xuu, xuv, xvv;
};

/// \brief A surface x(u, v) over a parameter rectangle.
/// \details closestPoint: the three nearest points of a precomputed
/// parameter grid start a projected Newton iteration on |x(u, v) - p|^2 with
/// the rectangle as box constraints (active set on the bounds, Gauss-Newton
/// where the Hessian is not positive definite, backtracking line search,
/// at most 60 iterations each); the best result wins.
class PatchShape : public Shape
{
public:
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    // The three grid points closest to p.
    std::array<std::pair<double, std::size_t>, 3> best;
    best.fill({std::numeric_limits<double>::infinity(), 0});
    for (std::size_t i = 0; i < grid_x_.size(); ++i) {
      const double d = (grid_x_[i] - p).squaredNorm();
      if (d < best[2].first) {
        best[2] = {d, i};
        for (int k = 2; k > 0 && best[k].first < best[k - 1].first; --k)
          std::swap(best[k], best[k - 1]);
      }
    }
    Eigen::Vector2d best_uv = grid_uv_[best[0].second];
    double best_d = std::numeric_limits<double>::infinity();
    for (const auto& start : best) {
      if (!std::isfinite(start.first))
        continue;
      const Eigen::Vector2d uv = refine(p, grid_uv_[start.second]);
      const double d = (evaluate(uv).x - p).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best_uv = uv;
      }
    }
    return geometryAt(best_uv);
  }

protected:
  /// Position and derivatives at (u, v).
  virtual PatchDerivatives evaluate(const Eigen::Vector2d& uv) const = 0;
  /// Exact geometry at (u, v), with the boundary flag.
  virtual SurfacePoint geometryAt(const Eigen::Vector2d& uv) const = 0;

  /// Sets the parameter rectangle and the nu x nv start grid.
  void setDomain(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, int nu, int nv)
  {
    lo_ = lo;
    hi_ = hi;
    grid_uv_.clear();
    grid_x_.clear();
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j) {
        const Eigen::Vector2d uv(lo[0] + (hi[0] - lo[0]) * i / (nu - 1),
                                 lo[1] + (hi[1] - lo[1]) * j / (nv - 1));
        grid_uv_.push_back(uv);
        grid_x_.push_back(evaluate(uv).x);
      }
  }

  Eigen::Vector2d lo_{Eigen::Vector2d::Zero()};
  Eigen::Vector2d hi_{Eigen::Vector2d::Ones()};

private:
  Eigen::Vector2d clampToDomain(const Eigen::Vector2d& uv) const
  {
    return uv.cwiseMax(lo_).cwiseMin(hi_);
  }

  Eigen::Vector2d refine(const Eigen::Vector3d& p, Eigen::Vector2d uv) const
  {
    const double scale = (hi_ - lo_).norm();
    PatchDerivatives e = evaluate(uv);
    double d = (e.x - p).squaredNorm();
    for (int iteration = 0; iteration < 60; ++iteration) {
      const Eigen::Vector3d r = e.x - p;
      const Eigen::Vector2d g(e.xu.dot(r), e.xv.dot(r));
      Eigen::Matrix2d jtj;
      jtj << e.xu.dot(e.xu), e.xu.dot(e.xv), e.xu.dot(e.xv), e.xv.dot(e.xv);
      Eigen::Matrix2d hess = jtj;
      hess(0, 0) += e.xuu.dot(r);
      hess(0, 1) += e.xuv.dot(r);
      hess(1, 0) += e.xuv.dot(r);
      hess(1, 1) += e.xvv.dot(r);
      // Active bounds: at a bound with the descent direction pointing out.
      bool fixed[2];
      for (int i = 0; i < 2; ++i)
        fixed[i] = (uv[i] <= lo_[i] && g[i] > 0.0) || (uv[i] >= hi_[i] && g[i] < 0.0);
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      bool newton = false;
      if (fixed[0] && fixed[1])
        break;
      if (!fixed[0] && !fixed[1]) {
        if (hess(0, 0) > 0.0 && hess.determinant() > 0.0) {
          step = -hess.inverse() * g;
          newton = true;
        } else
          step = -jtj.inverse() * g;
      } else {
        const int i = fixed[0] ? 1 : 0;
        if (hess(i, i) > 0.0) {
          step[i] = -g[i] / hess(i, i);
          newton = true;
        } else
          step[i] = -g[i] / jtj(i, i);
      }
      if (!step.allFinite())
        break;
      // Close to the solution a Newton step is taken as is: the decrease of
      // |r|^2 is then below rounding when p is far off the surface.
      const bool quadratic = newton && step.norm() < 1e-6 * scale;
      double t = 1.0;
      bool moved = false;
      Eigen::Vector2d candidate = uv;
      PatchDerivatives ce;
      for (int search = 0; search < 40; ++search) {
        candidate = clampToDomain(uv + t * step);
        ce = evaluate(candidate);
        const double dc = (ce.x - p).squaredNorm();
        if (dc <= d || quadratic) {
          d = std::min(d, dc);
          moved = true;
          break;
        }
        t *= 0.5;
      }
      if (!moved)
        break;
      const double change = (candidate - uv).norm();
      uv = candidate;
      e = ce;
      if (change <= 1e-15 * scale)
        break;
    }
    return uv;
  }

  std::vector<Eigen::Vector2d> grid_uv_;
  std::vector<Eigen::Vector3d> grid_x_;
};

/// \brief Graph z = f(x, y) over |x|, |y| <= size/2, normal with a +z
/// component: saddle f = a (x^2 - y^2) / 2 and monkey saddle
/// f = a (x^3 - 3 x y^2).
/// \details Geometry from F = z - f (grad F = (-fx, -fy, 1)). Sampling: (x, y)
/// uniform, accepted with probability sqrt(1 + |grad f|^2) over its maximum
/// (at the corners for both graphs, |grad f| grows with x^2 + y^2). The
/// boundary band is measured in the (x, y) domain.
class GraphShape final : public PatchShape
{
public:
  enum class Kind
  {
    Saddle,
    Monkey
  };
  GraphShape(Kind kind, double a, double size, double band) :
      kind_(kind), a_(a), size_(size), band_(band)
  {
    const double h = 0.5 * size_;
    setDomain(Eigen::Vector2d(-h, -h), Eigen::Vector2d(h, h), 17, 17);
    max_element_ = areaElement(h, h);
    area_ = integrate2D(
        [&](double x, double y) { return areaElement(x, y); }, -h, h, -h, h, 16);
  }
  std::string name() const override
  {
    return kind_ == Kind::Saddle ? "saddle" : "monkey_saddle";
  }
  std::map<std::string, double> parameters() const override
  {
    return {{"a", a_}, {"size", size_}, {"band", band_}};
  }
  double area() const override { return area_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double h = 0.5 * size_;
    for (;;) {
      const double x = rng.uniform(-h, h);
      const double y = rng.uniform(-h, h);
      if (rng.uniform() * max_element_ < areaElement(x, y))
        return geometryAt(Eigen::Vector2d(x, y));
    }
  }
  Eigen::AlignedBox3d boundingBox() const override
  {
    const double h = 0.5 * size_;
    // Extremes of f on the square: saddle at the edge midpoints
    // (|a| h^2 / 2), monkey saddle at the corners (2 |a| h^3).
    const double z = kind_ == Kind::Saddle ? 0.5 * std::abs(a_) * h * h
                                           : 2.0 * std::abs(a_) * h * h * h;
    return {Eigen::Vector3d(-h, -h, -z), Eigen::Vector3d(h, h, z)};
  }

protected:
  PatchDerivatives evaluate(const Eigen::Vector2d& uv) const override
  {
    const double x = uv[0], y = uv[1];
    PatchDerivatives e;
    double f, fx, fy, fxx, fxy, fyy;
    derivatives(x, y, f, fx, fy, fxx, fxy, fyy);
    e.x = Eigen::Vector3d(x, y, f);
    e.xu = Eigen::Vector3d(1.0, 0.0, fx);
    e.xv = Eigen::Vector3d(0.0, 1.0, fy);
    e.xuu = Eigen::Vector3d(0.0, 0.0, fxx);
    e.xuv = Eigen::Vector3d(0.0, 0.0, fxy);
    e.xvv = Eigen::Vector3d(0.0, 0.0, fyy);
    return e;
  }
  SurfacePoint geometryAt(const Eigen::Vector2d& uv) const override
  {
    double f, fx, fy, fxx, fxy, fyy;
    derivatives(uv[0], uv[1], f, fx, fy, fxx, fxy, fyy);
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    h(0, 0) = -fxx;
    h(0, 1) = h(1, 0) = -fxy;
    h(1, 1) = -fyy;
    SurfacePoint sp = geometryFromDerivatives(
        Eigen::Vector3d(uv[0], uv[1], f), Eigen::Vector3d(-fx, -fy, 1.0), h);
    sp.boundary = 0.5 * size_ - std::max(std::abs(uv[0]), std::abs(uv[1])) < band_;
    return sp;
  }

private:
  void derivatives(double x,
                   double y,
                   double& f,
                   double& fx,
                   double& fy,
                   double& fxx,
                   double& fxy,
                   double& fyy) const
  {
    if (kind_ == Kind::Saddle) {
      f = 0.5 * a_ * (x * x - y * y);
      fx = a_ * x;
      fy = -a_ * y;
      fxx = a_;
      fxy = 0.0;
      fyy = -a_;
    } else {
      f = a_ * (x * x * x - 3.0 * x * y * y);
      fx = 3.0 * a_ * (x * x - y * y);
      fy = -6.0 * a_ * x * y;
      fxx = 6.0 * a_ * x;
      fxy = -6.0 * a_ * y;
      fyy = -6.0 * a_ * x;
    }
  }
  double areaElement(double x, double y) const
  {
    double f, fx, fy, fxx, fxy, fyy;
    derivatives(x, y, f, fx, fy, fxx, fxy, fyy);
    return std::sqrt(1.0 + fx * fx + fy * fy);
  }

  Kind kind_;
  double a_;
  double size_;
  double band_;
  double max_element_{1.0};
  double area_{0.0};
};

/// \brief Helicoid (u cos v, u sin v, c v), u in [-umax, umax], v in
/// [0, vmax]; minimal, k1 = -k2 = c / (c^2 + u^2).
/// \details Normal along x_u x x_v = c (sin v, -cos v, u / c), geometry from
/// the implicit form F = x sin(z/c) - y cos(z/c). Sampling: v uniform, u by
/// rejection with acceptance sqrt(c^2 + u^2) / sqrt(c^2 + umax^2).
/// `boundary` within `band` of the rims (distances along the surface:
/// umax - |u| across u, sqrt(c^2 + u^2) times the angle to the v ends).
class HelicoidShape final : public PatchShape
{
public:
  HelicoidShape(double c, double umax, double vmax, double band) :
      c_(c), umax_(umax), vmax_(vmax), band_(band)
  {
    const int nv = std::max(16, static_cast<int>(std::ceil(48.0 * vmax_ / kTwoPi)));
    setDomain(Eigen::Vector2d(-umax_, 0.0), Eigen::Vector2d(umax_, vmax_), 17, nv);
    const double w = std::sqrt(c_ * c_ + umax_ * umax_);
    area_ = vmax_ * (umax_ * w + c_ * c_ * std::asinh(umax_ / c_));
    // Bounding box: |x| <= umax (v = 0 is in range); |y| <= umax max |sin v|
    // over [0, vmax]; z in [0, c vmax].
    const double ms = vmax_ >= 0.5 * kPi ? 1.0 : std::sin(vmax_);
    box_ = Eigen::AlignedBox3d(Eigen::Vector3d(-umax_, -umax_ * ms, 0.0),
                               Eigen::Vector3d(umax_, umax_ * ms, c_ * vmax_));
  }
  std::string name() const override { return "helicoid"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"c", c_}, {"umax", umax_}, {"vmax", vmax_}, {"band", band_}};
  }
  double area() const override { return area_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double v = rng.uniform(0.0, vmax_);
    const double w = std::sqrt(c_ * c_ + umax_ * umax_);
    for (;;) {
      const double u = rng.uniform(-umax_, umax_);
      if (rng.uniform() * w < std::sqrt(c_ * c_ + u * u))
        return geometryAt(Eigen::Vector2d(u, v));
    }
  }
  Eigen::AlignedBox3d boundingBox() const override { return box_; }

protected:
  PatchDerivatives evaluate(const Eigen::Vector2d& uv) const override
  {
    const double u = uv[0];
    const double cv = std::cos(uv[1]), sv = std::sin(uv[1]);
    PatchDerivatives e;
    e.x = Eigen::Vector3d(u * cv, u * sv, c_ * uv[1]);
    e.xu = Eigen::Vector3d(cv, sv, 0.0);
    e.xv = Eigen::Vector3d(-u * sv, u * cv, c_);
    e.xuu = Eigen::Vector3d::Zero();
    e.xuv = Eigen::Vector3d(-sv, cv, 0.0);
    e.xvv = Eigen::Vector3d(-u * cv, -u * sv, 0.0);
    return e;
  }
  SurfacePoint geometryAt(const Eigen::Vector2d& uv) const override
  {
    const double u = uv[0], v = uv[1];
    const double cv = std::cos(v), sv = std::sin(v);
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    h(0, 2) = h(2, 0) = cv / c_;
    h(1, 2) = h(2, 1) = sv / c_;
    SurfacePoint sp = geometryFromDerivatives(
        Eigen::Vector3d(u * cv, u * sv, c_ * v), Eigen::Vector3d(sv, -cv, u / c_), h);
    const double along = std::min(v, vmax_ - v) * std::sqrt(c_ * c_ + u * u);
    sp.boundary = (umax_ - std::abs(u) < band_) || along < band_;
    return sp;
  }

private:
  double c_;
  double umax_;
  double vmax_;
  double band_;
  double area_{0.0};
  Eigen::AlignedBox3d box_;
};

// ---------------------------------------------------------------------------
// Implicit shapes
// ---------------------------------------------------------------------------

/// \brief F = 0 inside a box.
/// \details Sampling (exact area-uniform rejection over line crossings):
/// choose an axis k with probability proportional to the area A_k of the box
/// faces normal to it and a uniform line parallel to k through the box; find
/// every crossing of F = 0 on it (sign changes over 128 steps, then
/// bisection to rounding). A line crosses a surface element dA with
/// probability sum_k |n_k| dA / sum_k A_k. One of M slots is drawn uniformly
/// (M = the most crossings seen on the construction grid of lines); an
/// occupied slot j gives crossing j, accepted with probability 1 / |n|_1.
/// The result is uniform in area (tangential crossings, of measure zero,
/// and lines with more than M crossings are missed).
/// The area is the Crofton estimate of a 40 x 40 grid of lines per axis;
/// the crossings of that grid (a k-d tree) start the closest-point search:
/// from the four nearest, alternate a Newton projection onto F = 0 along the
/// gradient and a Newton step in the tangent plane with Hessian I + s S
/// (s the signed offset along n), with backtracking, at most 60 iterations;
/// the nearest result wins. The bounding box is that of the grid crossings
/// and of the closest points to six far points along +-x, +-y, +-z (the
/// surface's extreme points), within the given box.
/// Intended for closed surfaces inside the box: the box does not cut rims.
class ImplicitShape final : public Shape
{
public:
  ImplicitShape(std::string name, ImplicitFunctions f, const Eigen::AlignedBox3d& box) :
      name_(std::move(name)), f_(std::move(f)), box_(box)
  {
    const Eigen::Vector3d extent = box_.sizes();
    for (int k = 0; k < 3; ++k)
      face_area_[k] = extent[(k + 1) % 3] * extent[(k + 2) % 3];
    scale_ = extent.norm();
    constexpr int kGrid = 40;
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<Eigen::Vector3d> crossings;
    double area = 0.0;
    Eigen::AlignedBox3d tight;
    for (int k = 0; k < 3; ++k) {
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j) {
          Eigen::Vector3d foot = box_.min();
          foot[k1] += extent[k1] * (i + 0.5) / kGrid;
          foot[k2] += extent[k2] * (j + 0.5) / kGrid;
          lineCrossings(k, foot, crossings);
          max_crossings_ = std::max<std::size_t>(max_crossings_, crossings.size());
          for (const Eigen::Vector3d& x : crossings) {
            const Eigen::Vector3d g = f_.gradient(x);
            const double l1 = g.cwiseAbs().sum();
            if (l1 > 0.0)
              area += face_area_[k] / (kGrid * kGrid) * g.norm() / l1;
            pool_.push_back(x);
            tight.extend(x);
            cloud->push_back(pcl::PointXYZ(static_cast<float>(x.x()),
                                           static_cast<float>(x.y()),
                                           static_cast<float>(x.z())));
          }
        }
    }
    area_ = area;
    if (cloud->empty())
      return;
    tree_.setInputCloud(cloud);
    // The extreme points of the surface along +-x, +-y, +-z: closest points to
    // far points (10^4 box diagonals) beyond the most extreme crossings.
    for (int k = 0; k < 3; ++k)
      for (const double side : {-1.0, 1.0}) {
        const Eigen::Vector3d corner = side > 0.0 ? tight.max() : tight.min();
        Eigen::Vector3d far = tight.center();
        far[k] = corner[k] + side * 1e4 * scale_;
        tight.extend(closestPoint(far).position);
      }
    tight_box_ = tight.intersection(box_);
  }

  bool valid() const { return !pool_.empty(); }
  std::string name() const override { return name_; }
  std::map<std::string, double> parameters() const override
  {
    return {{"xmin", box_.min().x()},
            {"ymin", box_.min().y()},
            {"zmin", box_.min().z()},
            {"xmax", box_.max().x()},
            {"ymax", box_.max().y()},
            {"zmax", box_.max().z()}};
  }
  double area() const override { return area_; }
  SurfacePoint sample(Random& rng) const override
  {
    const double total = face_area_.sum();
    const Eigen::Vector3d extent = box_.sizes();
    std::vector<Eigen::Vector3d> crossings;
    // Bounded: a surface inside the box is hit far sooner than this.
    for (int attempt = 0; attempt < 10000000; ++attempt) {
      const double pick = rng.uniform() * total;
      const int k =
          pick < face_area_[0] ? 0 : (pick < face_area_[0] + face_area_[1] ? 1 : 2);
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      Eigen::Vector3d foot = box_.min();
      foot[k1] += extent[k1] * rng.uniform();
      foot[k2] += extent[k2] * rng.uniform();
      lineCrossings(k, foot, crossings);
      const std::uint64_t slot = rng.index(max_crossings_);
      if (slot >= crossings.size())
        continue;
      const Eigen::Vector3d& x = crossings[slot];
      const Eigen::Vector3d g = f_.gradient(x);
      const double l1 = g.cwiseAbs().sum();
      if (!(l1 > 0.0))
        continue;
      if (rng.uniform() * l1 < g.norm())
        return implicitGeometry(f_, x);
    }
    throw std::runtime_error("[locus::synth::ImplicitShape::sample] no surface in box");
  }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    constexpr int kStarts = 4;
    std::vector<int> indices(kStarts);
    std::vector<float> distances(kStarts);
    const pcl::PointXYZ query(static_cast<float>(p.x()),
                              static_cast<float>(p.y()),
                              static_cast<float>(p.z()));
    const int found = tree_.nearestKSearch(query, kStarts, indices, distances);
    Eigen::Vector3d best = pool_.front();
    double best_d = std::numeric_limits<double>::infinity();
    for (int i = 0; i < found; ++i) {
      Eigen::Vector3d x = pool_[indices[i]];
      if (!refine(p, x))
        x = pool_[indices[i]];
      const double d = (x - p).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = x;
      }
    }
    return implicitGeometry(f_, best);
  }
  Eigen::AlignedBox3d boundingBox() const override { return tight_box_; }

private:
  /// Crossings of F = 0 on the line parallel to axis k through `foot`.
  void
  lineCrossings(int k, Eigen::Vector3d foot, std::vector<Eigen::Vector3d>& out) const
  {
    constexpr int kSteps = 128;
    out.clear();
    const double lo = box_.min()[k];
    const double length = box_.max()[k] - lo;
    foot[k] = lo;
    double t0 = 0.0;
    double f0 = f_.value(foot);
    for (int s = 1; s <= kSteps; ++s) {
      const double t1 = length * s / kSteps;
      Eigen::Vector3d x = foot;
      x[k] = lo + t1;
      const double f1 = f_.value(x);
      if (f0 == 0.0) {
        Eigen::Vector3d root = foot;
        root[k] = lo + t0;
        out.push_back(root);
      } else if ((f0 < 0.0 && f1 > 0.0) || (f0 > 0.0 && f1 < 0.0)) {
        // Bisection to rounding.
        double a = t0, b = t1, fa = f0;
        for (int it = 0; it < 200; ++it) {
          const double m = 0.5 * (a + b);
          if (m <= a || m >= b)
            break;
          x[k] = lo + m;
          const double fm = f_.value(x);
          if (fm == 0.0) {
            a = b = m;
            break;
          }
          if ((fm < 0.0) == (fa < 0.0)) {
            a = m;
            fa = fm;
          } else
            b = m;
        }
        x[k] = lo + 0.5 * (a + b);
        out.push_back(x);
      }
      t0 = t1;
      f0 = f1;
    }
  }

  /// Newton projection onto F = 0 along the gradient; false if it fails.
  bool project(Eigen::Vector3d& x) const
  {
    for (int it = 0; it < 50; ++it) {
      const double value = f_.value(x);
      const Eigen::Vector3d g = f_.gradient(x);
      const double gg = g.squaredNorm();
      if (!(gg > 0.0) || !std::isfinite(value))
        return false;
      Eigen::Vector3d step = (value / gg) * g;
      const double length = step.norm();
      if (length > 0.25 * scale_)
        step *= 0.25 * scale_ / length;
      x -= step;
      if (length <= 1e-16 * scale_)
        break;
    }
    return x.allFinite() &&
           std::abs(f_.value(x)) / f_.gradient(x).norm() < 1e-9 * scale_;
  }

  /// Local closest point to p from the surface point x; false if it fails.
  bool refine(const Eigen::Vector3d& p, Eigen::Vector3d& x) const
  {
    if (!project(x))
      return false;
    double d = (x - p).norm();
    for (int it = 0; it < 60; ++it) {
      const SurfacePoint sp = implicitGeometry(f_, x);
      const Eigen::Vector3d r = p - x;
      const double s = r.dot(sp.normal);
      const Eigen::Vector2d t(r.dot(sp.d1), r.dot(sp.d2));
      if (t.norm() <= 1e-15 * (scale_ + r.norm()))
        break;
      // Hessian of |x - p|^2 / 2 in the principal frame: I + s S.
      const Eigen::Vector2d m(1.0 + s * sp.k1, 1.0 + s * sp.k2);
      Eigen::Vector2d delta = t;
      bool newton = false;
      if (m[0] > 0.0 && m[1] > 0.0) {
        delta = t.cwiseQuotient(m);
        newton = true;
      }
      const double length = delta.norm();
      if (length > 0.25 * scale_)
        delta *= 0.25 * scale_ / length;
      const bool quadratic = newton && length < 1e-6 * scale_;
      bool moved = false;
      for (int search = 0; search < 40; ++search) {
        Eigen::Vector3d candidate = x + delta[0] * sp.d1 + delta[1] * sp.d2;
        if (project(candidate)) {
          const double dc = (candidate - p).norm();
          if (dc <= d || quadratic) {
            moved = true;
            x = candidate;
            d = std::min(d, dc);
            break;
          }
        }
        delta *= 0.5;
      }
      if (!moved || delta.norm() <= 1e-15 * scale_)
        break;
    }
    return true;
  }

  std::string name_;
  ImplicitFunctions f_;
  Eigen::AlignedBox3d box_;
  Eigen::AlignedBox3d tight_box_;
  Eigen::Vector3d face_area_{Eigen::Vector3d::Zero()};
  double scale_{1.0};
  double area_{0.0};
  std::size_t max_crossings_{1};
  std::vector<Eigen::Vector3d> pool_;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree_;
};

/// \brief A sphere with bumps that grow from the south pole to the north:
/// `|p| = r + A e(z) sin(w x) sin(w y) sin(w z)`, `e(z) = ((1 + z / r) / 2)^2`
/// (F = |p| - r - A e S, an implicit shape with exact curvature). Bumps half
/// a wavelength (`pi / w`) wide whose curvature swings through about
/// `+-A w^2` near the north pole, a plain sphere near the south: a
/// fine-detail test where a fixed operating region is biased on the bumps
/// and too small between them (defaults A = 0.03, w = 25: bumps 0.126 wide,
/// |k| up to about 19, `max|k| h` about 0.25 at 20k points). Named and
/// parametrised as makeShape builds it.
class BumpySphereShape final : public Shape
{
public:
  BumpySphereShape(double r, double amplitude, double frequency) :
      r_(r), a_(amplitude), w_(frequency)
  {
    // g = e(z) S(p): F = |p| - r - A g.
    struct Bumps
    {
      double r, a, w;
      double e(double z) const { return 0.25 * (1.0 + z / r) * (1.0 + z / r); }
      double de(double z) const { return 0.5 * (1.0 + z / r) / r; }
      double dde() const { return 0.5 / (r * r); }
    };
    const Bumps b{r, amplitude, frequency};
    ImplicitFunctions f;
    f.value = [b](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = b.w * p;
      return p.norm() - b.r -
             b.a * b.e(p.z()) * std::sin(q.x()) * std::sin(q.y()) * std::sin(q.z());
    };
    f.gradient = [b](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = b.w * p;
      const double sx = std::sin(q.x()), sy = std::sin(q.y()), sz = std::sin(q.z());
      const double cx = std::cos(q.x()), cy = std::cos(q.y()), cz = std::cos(q.z());
      const double len = p.norm();
      const Eigen::Vector3d radial =
          len > 0.0 ? Eigen::Vector3d(p / len) : Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d dS =
          b.w * Eigen::Vector3d(cx * sy * sz, sx * cy * sz, sx * sy * cz);
      Eigen::Vector3d dg = b.e(p.z()) * dS;
      dg.z() += b.de(p.z()) * sx * sy * sz;
      return Eigen::Vector3d(radial - b.a * dg);
    };
    f.hessian = [b](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = b.w * p;
      const double sx = std::sin(q.x()), sy = std::sin(q.y()), sz = std::sin(q.z());
      const double cx = std::cos(q.x()), cy = std::cos(q.y()), cz = std::cos(q.z());
      const double len = std::max(p.norm(), 1e-300);
      const Eigen::Vector3d n = p / len;
      const double S = sx * sy * sz;
      const Eigen::Vector3d dS =
          b.w * Eigen::Vector3d(cx * sy * sz, sx * cy * sz, sx * sy * cz);
      Eigen::Matrix3d HS;
      HS << -S, cx * cy * sz, cx * sy * cz, cx * cy * sz, -S, sx * cy * cz,
          cx * sy * cz, sx * cy * cz, -S;
      HS *= b.w * b.w;
      const Eigen::Vector3d de(0.0, 0.0, b.de(p.z()));
      Eigen::Matrix3d Hg = b.e(p.z()) * HS + de * dS.transpose() + dS * de.transpose();
      Hg(2, 2) += b.dde() * S;
      return Eigen::Matrix3d((Eigen::Matrix3d::Identity() - n * n.transpose()) / len -
                             b.a * Hg);
    };
    const double e = r + std::abs(amplitude) + 0.05 * r;
    inner_ = makeImplicitShape("bumpy_sphere",
                               f,
                               Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-e),
                                                   Eigen::Vector3d::Constant(e)));
  }
  bool valid() const { return inner_ != nullptr; }
  std::string name() const override { return "bumpy_sphere"; }
  std::map<std::string, double> parameters() const override
  {
    return {{"r", r_}, {"amplitude", a_}, {"frequency", w_}};
  }
  double area() const override { return inner_->area(); }
  SurfacePoint sample(Random& rng) const override { return inner_->sample(rng); }
  SurfacePoint closestPoint(const Eigen::Vector3d& p) const override
  {
    return inner_->closestPoint(p);
  }
  Eigen::AlignedBox3d boundingBox() const override { return inner_->boundingBox(); }

private:
  double r_, a_, w_;
  Shape::Ptr inner_;
};

// ---------------------------------------------------------------------------
// Factory
// ---------------------------------------------------------------------------

const std::map<std::string, std::map<std::string, double>>&
shapeDefaults()
{
  static const std::map<std::string, std::map<std::string, double>> defaults = {
      {"plane", {{"size", 1.0}, {"band", 0.02}}},
      {"sphere", {{"r", 1.0}}},
      {"cylinder", {{"r", 0.5}, {"height", 2.0}, {"band", 0.02}}},
      {"torus", {{"R", 1.0}, {"r", 0.4}}},
      {"saddle", {{"a", 1.0}, {"size", 1.0}, {"band", 0.02}}},
      {"monkey_saddle", {{"a", 1.0}, {"size", 1.0}, {"band", 0.02}}},
      {"ellipsoid", {{"a", 1.0}, {"b", 0.8}, {"c", 0.6}}},
      {"helicoid", {{"c", 0.2}, {"umax", 1.0}, {"vmax", kTwoPi}, {"band", 0.02}}},
      {"cube", {{"side", 1.0}, {"band", 0.02}}},
      {"bumpy_sphere", {{"r", 1.0}, {"amplitude", 0.03}, {"frequency", 25.0}}}};
  return defaults;
}

} // namespace

SurfacePoint
implicitGeometry(const ImplicitFunctions& f, const Eigen::Vector3d& p)
{
  return geometryFromDerivatives(p, f.gradient(p), f.hessian(p));
}

Shape::Ptr
makeImplicitShape(const std::string& name,
                  const ImplicitFunctions& f,
                  const Eigen::AlignedBox3d& box)
{
  if (!f.value || !f.gradient || !f.hessian || box.isEmpty() ||
      !(box.sizes().minCoeff() > 0.0))
    return nullptr;
  auto shape = std::make_shared<ImplicitShape>(name, f, box);
  if (!shape->valid())
    return nullptr;
  return shape;
}

std::vector<std::string>
shapeNames()
{
  return {"plane",
          "sphere",
          "cylinder",
          "torus",
          "saddle",
          "monkey_saddle",
          "ellipsoid",
          "helicoid",
          "cube",
          "bumpy_sphere"};
}

Shape::Ptr
makeShape(const std::string& name,
          const std::map<std::string, double>& parameters,
          std::string* error)
{
  std::string message;
  auto fail = [&](const std::string& text) -> Shape::Ptr {
    if (error)
      *error = "[locus::synth::makeShape] " + text;
    return nullptr;
  };
  const auto& all = shapeDefaults();
  const auto spec = all.find(name);
  if (spec == all.end()) {
    std::ostringstream out;
    out << "unknown shape '" << name << "' (known:";
    for (const std::string& known : shapeNames())
      out << ' ' << known;
    out << ')';
    return fail(out.str());
  }
  std::map<std::string, double> v = spec->second;
  for (const auto& [key, value] : parameters) {
    if (v.find(key) == v.end()) {
      std::ostringstream out;
      out << "unknown parameter '" << key << "' for shape '" << name << "' (accepted:";
      for (const auto& known : spec->second)
        out << ' ' << known.first;
      out << ')';
      return fail(out.str());
    }
    if (!std::isfinite(value))
      return fail("parameter '" + key + "' of shape '" + name + "' is not finite");
    v[key] = value;
  }
  for (const char* key : {"r", "R", "size", "height", "side", "umax", "vmax"}) {
    const auto it = v.find(key);
    if (it != v.end() && !(it->second > 0.0))
      return fail("parameter '" + std::string(key) + "' of shape '" + name +
                  "' must be positive");
  }
  const auto band = v.find("band");
  if (band != v.end() && band->second < 0.0)
    return fail("parameter 'band' of shape '" + name + "' must not be negative");
  if (error)
    error->clear();
  if (name == "plane")
    return std::make_shared<PlaneShape>(v["size"], v["band"]);
  if (name == "sphere")
    return std::make_shared<SphereShape>(v["r"]);
  if (name == "cylinder")
    return std::make_shared<CylinderShape>(v["r"], v["height"], v["band"]);
  if (name == "torus") {
    if (!(v["R"] > v["r"]))
      return fail("torus needs R > r (got R = " + std::to_string(v["R"]) +
                  ", r = " + std::to_string(v["r"]) + ")");
    return std::make_shared<TorusShape>(v["R"], v["r"]);
  }
  if (name == "saddle" || name == "monkey_saddle")
    return std::make_shared<GraphShape>(name == "saddle" ? GraphShape::Kind::Saddle
                                                         : GraphShape::Kind::Monkey,
                                        v["a"],
                                        v["size"],
                                        v["band"]);
  if (name == "ellipsoid") {
    for (const char* key : {"a", "b", "c"})
      if (!(v[key] > 0.0))
        return fail("ellipsoid semi-axis '" + std::string(key) + "' must be positive");
    return std::make_shared<EllipsoidShape>(v["a"], v["b"], v["c"]);
  }
  if (name == "helicoid") {
    if (!(v["c"] > 0.0))
      return fail("helicoid pitch 'c' must be positive");
    return std::make_shared<HelicoidShape>(v["c"], v["umax"], v["vmax"], v["band"]);
  }
  if (name == "cube")
    return std::make_shared<CubeShape>(v["side"], v["band"]);
  if (name == "bumpy_sphere") {
    // |A| (w + 1 / r) < 1 keeps F monotone along every ray from the centre:
    // one star-shaped surface, no folds or bubbles.
    if (!(v["frequency"] > 0.0) ||
        !(std::abs(v["amplitude"]) * (v["frequency"] + 1.0 / v["r"]) < 1.0))
      return fail(
          "bumpy_sphere needs frequency > 0 and |amplitude| (frequency + 1 / r) "
          "< 1 (one star-shaped surface)");
    auto shape =
        std::make_shared<BumpySphereShape>(v["r"], v["amplitude"], v["frequency"]);
    if (!shape->valid())
      return fail("bumpy_sphere: no surface found");
    return shape;
  }
  return fail("unhandled shape '" + name + "'");
}

Shape::Ptr
makePatch(const std::string& surface, double r, double half_width)
{
  const double L = half_width;
  if (!(L > 0.0) || !std::isfinite(L) || !(r > 0.0) || !std::isfinite(r))
    return nullptr;
  const double pad = 0.05 * L;
  ImplicitFunctions f;
  Eigen::AlignedBox3d box;
  if (surface == "plane") {
    f.value = [](const Eigen::Vector3d& p) { return p.z(); };
    f.gradient = [](const Eigen::Vector3d&) { return Eigen::Vector3d(0.0, 0.0, 1.0); };
    f.hessian = [](const Eigen::Vector3d&) { return Eigen::Matrix3d::Zero().eval(); };
    box =
        Eigen::AlignedBox3d(Eigen::Vector3d(-L, -L, -pad), Eigen::Vector3d(L, L, pad));
  } else if (surface == "sphere" || surface == "cylinder") {
    const bool sphere = surface == "sphere";
    if (!(sphere ? std::sqrt(2.0) * L < r : L < r))
      return nullptr;
    // F = |q|^2 - r^2 with q = p + r e_z (the y part dropped for the cylinder).
    const double cy = sphere ? 1.0 : 0.0;
    f.value = [r, cy](const Eigen::Vector3d& p) {
      return p.x() * p.x() + cy * p.y() * p.y() + (p.z() + r) * (p.z() + r) - r * r;
    };
    f.gradient = [r, cy](const Eigen::Vector3d& p) {
      return Eigen::Vector3d(2.0 * p.x(), 2.0 * cy * p.y(), 2.0 * (p.z() + r));
    };
    f.hessian = [cy](const Eigen::Vector3d&) {
      return Eigen::Vector3d(2.0, 2.0 * cy, 2.0).asDiagonal().toDenseMatrix();
    };
    box = Eigen::AlignedBox3d(Eigen::Vector3d(-L, -L, -r), Eigen::Vector3d(L, L, pad));
  } else if (surface == "paraboloid") {
    f.value = [r](const Eigen::Vector3d& p) {
      return p.z() + p.x() * p.x() / (2.0 * r);
    };
    f.gradient = [r](const Eigen::Vector3d& p) {
      return Eigen::Vector3d(p.x() / r, 0.0, 1.0);
    };
    f.hessian = [r](const Eigen::Vector3d&) {
      return Eigen::Vector3d(1.0 / r, 0.0, 0.0).asDiagonal().toDenseMatrix();
    };
    box = Eigen::AlignedBox3d(Eigen::Vector3d(-L, -L, -L * L / (2.0 * r) - pad),
                              Eigen::Vector3d(L, L, pad));
  } else {
    return nullptr;
  }
  return makeImplicitShape(surface + "_patch", f, box);
}

} // namespace synth
} // namespace locus
