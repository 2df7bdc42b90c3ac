#pragma once
// Templated form of refine::apply_update for Ceres' automatic differentiation.
#include <Eigen/Core>
#include <ceres/rotation.h>

namespace calibformer::refine::detail {

/// exp(xi) * q for a point q already in the camera frame of T_start (xi = rho, phi; update.h).
template <typename T>
Eigen::Matrix<T, 3, 1> update_point(const T* xi, const Eigen::Vector3d& q) {
  const T q_t[3] = {T(q.x()), T(q.y()), T(q.z())};
  T rotated[3];
  ceres::AngleAxisRotatePoint(xi + 3, q_t, rotated);
  return {rotated[0] + xi[0], rotated[1] + xi[1], rotated[2] + xi[2]};
}

}  // namespace calibformer::refine::detail
