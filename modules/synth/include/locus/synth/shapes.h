/// \file shapes.h
/// \brief Analytic test surfaces with exact differential geometry.
/// \ingroup synth
#pragma once

#include <locus/common/export.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace locus {
namespace synth {

/// \brief A small, portable, seeded random source.
/// \details Wraps std::mt19937_64 but draws uniforms and Gaussians with its own
/// formulas (53-bit mantissa, Box-Muller), so a seed gives the same cloud with
/// any standard library.
class LOCUS_EXPORTS Random
{
public:
  explicit Random(std::uint64_t seed);
  /// Uniform in [0, 1).
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi);
  /// Standard normal.
  double gaussian();
  /// Uniform integer in [0, n).
  std::uint64_t index(std::uint64_t n);
  /// Uniform unit vector.
  Eigen::Vector3d unitVector();

private:
  std::mt19937_64 engine_;
  bool has_spare_{false};
  double spare_{0.0};
};

/// \brief Exact geometry of one surface point.
/// \details Conventions of docs/algorithm.md: outward unit normal `normal`;
/// shape operator S with dN = S dp (a sphere of radius r has k1 = k2 = +1/r);
/// k1 >= k2 signed; d1 the direction of k1, d2 = normal x d1, both unit and
/// tangent. Where k1 = k2 (umbilic) d1 is a documented consistent choice.
struct SurfacePoint
{
  Eigen::Vector3d position{Eigen::Vector3d::Zero()};
  Eigen::Vector3d normal{Eigen::Vector3d::UnitZ()};
  double k1{0.0};
  double k2{0.0};
  Eigen::Vector3d d1{Eigen::Vector3d::UnitX()};
  Eigen::Vector3d d2{Eigen::Vector3d::UnitY()};
  /// Face or patch index (cube: 0..5); 0 on smooth shapes.
  int patch{0};
  /// Within the shape's near-edge band of a sharp edge (cube).
  bool near_edge{false};
  /// Within the shape's boundary band of an open rim (plane, cylinder, ...).
  bool boundary{false};
};

/// \brief An analytic surface: area-uniform sampling, exact ground truth,
/// closest-point queries.
class LOCUS_EXPORTS Shape
{
public:
  using Ptr = std::shared_ptr<Shape>;
  using ConstPtr = std::shared_ptr<const Shape>;
  virtual ~Shape() = default;

  /// Lower-case name as accepted by makeShape ("torus", ...).
  virtual std::string name() const = 0;
  /// The parameters that rebuild this shape through makeShape.
  virtual std::map<std::string, double> parameters() const = 0;
  /// The file the shape was read from (mesh shapes), else empty.
  virtual std::string source() const { return {}; }
  /// Surface area (for open or unbounded shapes, of the sampled domain).
  virtual double area() const = 0;
  /// One area-uniform sample with its exact geometry.
  virtual SurfacePoint sample(Random& rng) const = 0;
  /// The closest surface point to `p`, with its exact geometry.
  virtual SurfacePoint closestPoint(const Eigen::Vector3d& p) const = 0;
  /// Axis-aligned bounding box of the sampled surface.
  virtual Eigen::AlignedBox3d boundingBox() const = 0;

  /// Unsigned distance from `p` to the surface.
  double distance(const Eigen::Vector3d& p) const
  {
    return (closestPoint(p).position - p).norm();
  }
};

/// \brief Builds a shape by name with parameters (missing ones take the
/// defaults of docs/quality.md: torus R=1 r=0.4, sphere r=1, cylinder r=0.5
/// height=2, cube side=1 band=0.02, ...). Returns nullptr and fills `error`
/// for an unknown name or invalid parameters.
LOCUS_EXPORTS Shape::Ptr makeShape(const std::string& name,
                                   const std::map<std::string, double>& parameters,
                                   std::string* error = nullptr);

/// Names makeShape accepts.
LOCUS_EXPORTS std::vector<std::string> shapeNames();

/// \brief An implicit surface F(x) = 0 given by F, its gradient and Hessian.
/// \details Ground truth from S = P H P / |grad F| with P = I - n n^T and
/// n = grad F / |grad F| (outward where F grows). Sampling is area-uniform by
/// rejection over the bounding box's surface crossings (documented in the .cpp);
/// closest points by projection iterations.
struct ImplicitFunctions
{
  std::function<double(const Eigen::Vector3d&)> value;
  std::function<Eigen::Vector3d(const Eigen::Vector3d&)> gradient;
  std::function<Eigen::Matrix3d(const Eigen::Vector3d&)> hessian;
};

/// Exact geometry of the implicit surface at a point on it.
LOCUS_EXPORTS SurfacePoint implicitGeometry(const ImplicitFunctions& f,
                                            const Eigen::Vector3d& p);

/// \brief A shape from an implicit function inside `box`.
LOCUS_EXPORTS Shape::Ptr makeImplicitShape(const std::string& name,
                                           const ImplicitFunctions& f,
                                           const Eigen::AlignedBox3d& box);

/// \brief A square patch `|x|, |y| <= half_width` of an analytic surface
/// through the origin with normal +z there (an implicit shape: exact ground
/// truth, area-uniform sampling). `surface`: "plane"; "sphere" (radius `r`,
/// centre `(0, 0, -r)`, `k1 = k2 = 1/r`; needs `half_width < r / sqrt(2)`);
/// "cylinder" (radius `r`, axis along y through `(0, 0, -r)`: `k1 = 1/r`,
/// `k2 = 0`; needs `half_width < r`); "paraboloid" (the sheet `z = -x^2 / (2
/// r)`: `|k|` = 1/r at x = 0 falling off with |x|, `k2 = 0`). Returns nullptr
/// for an unknown surface or bad sizes.
LOCUS_EXPORTS Shape::Ptr
makePatch(const std::string& surface, double r, double half_width);

} // namespace synth
} // namespace locus
