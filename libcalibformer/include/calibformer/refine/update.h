#pragma once
/// @file The unknown of the geometric refinement: a bounded update of the starting extrinsic.
/// xi = (rho, phi) in R^6 and T_cam_lidar = exp(xi) * T_start, with exp on SO(3) x R^3:
/// exp(xi) = [R(phi) | rho], R(phi) the Rodrigues rotation of the axis-angle vector phi [rad] and
/// rho [m], both in the camera frame. So rho is exactly the translation and phi the rotation of
/// the deviation T * T_start^-1, and a per-axis bound on xi is a per-axis bound on the deviation.
#include <Eigen/Core>

#include "calibformer/geometry/pose.h"

namespace calibformer::refine {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// exp(xi) * T_start.
geometry::Pose apply_update(const Vector6d& xi, const geometry::Pose& T_start);

/// The xi with apply_update(xi, T_start) == T (phi of angle <= pi).
Vector6d update_between(const geometry::Pose& T, const geometry::Pose& T_start);

}  // namespace calibformer::refine
