#pragma once
// Templated form of refine::apply_update for Ceres' automatic differentiation.
#include <Eigen/Core>
#include <ceres/rotation.h>

namespace calibformer::refine::detail {

/// exp(xi) * q for points q already in the camera frame of T_start (xi = rho, phi; update.h).
/// The rotation matrix is computed once, so that each point costs nine products of a Jet with a
/// double, not a Rodrigues rotation in Jets.
template <typename T>
class PointUpdate {
 public:
  explicit PointUpdate(const T* xi) : t_{xi[0], xi[1], xi[2]} {
    ceres::AngleAxisToRotationMatrix(xi + 3, ceres::RowMajorAdapter3x3(R_));
  }

  Eigen::Matrix<T, 3, 1> operator()(const Eigen::Vector3d& q) const {
    return {R_[0] * q.x() + R_[1] * q.y() + R_[2] * q.z() + t_[0],
            R_[3] * q.x() + R_[4] * q.y() + R_[5] * q.z() + t_[1],
            R_[6] * q.x() + R_[7] * q.y() + R_[8] * q.z() + t_[2]};
  }

 private:
  T R_[9];  ///< row-major
  T t_[3];
};

}  // namespace calibformer::refine::detail
