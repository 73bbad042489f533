#include <locus/common/local_frame.h>

#include <cmath>

namespace locus {
namespace detail {

void
tangentBasis(const Eigen::Vector3d& w, Eigen::Vector3d& u, Eigen::Vector3d& v)
{
  // The axis least aligned with w, projected: deterministic and well conditioned.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  if (std::abs(w.y()) < std::abs(w.x()) && std::abs(w.y()) <= std::abs(w.z()))
    axis = Eigen::Vector3d::UnitY();
  else if (std::abs(w.z()) < std::abs(w.x()) && std::abs(w.z()) < std::abs(w.y()))
    axis = Eigen::Vector3d::UnitZ();
  u = (axis - axis.dot(w) * w).normalized();
  v = w.cross(u);
}

} // namespace detail
} // namespace locus
