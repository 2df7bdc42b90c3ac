#pragma once
/// @file Batched SE(3) and rotation operations on tensors (float32 or float64, any device).
/// Shapes: poses [..., 4, 4], rotations [..., 3, 3], quaternions [..., 4] (w, x, y, z),
/// translations / axis-angle / Euler [..., 3]. Leading dimensions broadcast where noted.
#include <torch/types.h>

#include "calibformer/geometry/pose.h"

namespace calibformer::tensor {

using geometry::Pose;

/// a * b for [..., 4, 4] (broadcasting matmul).
torch::Tensor se3_compose(const torch::Tensor& a, const torch::Tensor& b);
/// Inverse [R^T | -R^T t] of [..., 4, 4].
torch::Tensor se3_inverse(const torch::Tensor& t);
/// T * p for T [..., 4, 4] and points [..., N, 3] -> [..., N, 3].
torch::Tensor se3_apply(const torch::Tensor& t, const torch::Tensor& points);
/// [..., 3] translation and [..., 4] quaternion (normalised here) -> [..., 4, 4].
torch::Tensor se3_from_tq(const torch::Tensor& t, const torch::Tensor& q);

/// [..., 4] (w, x, y, z), normalised here -> [..., 3, 3].
torch::Tensor quaternion_to_matrix(const torch::Tensor& q);
/// [..., 3, 3] -> [..., 4] unit quaternion with w >= 0 (Shepperd's method, branch-free select).
torch::Tensor matrix_to_quaternion(const torch::Tensor& r);
/// Hamilton product a * b of [..., 4] quaternions.
torch::Tensor quaternion_multiply(const torch::Tensor& a, const torch::Tensor& b);
/// Conjugate (w, -x, -y, -z).
torch::Tensor quaternion_conjugate(const torch::Tensor& q);
/// Normalises and flips the sign so that w >= 0.
torch::Tensor quaternion_canonical(const torch::Tensor& q);

/// [..., 3] axis * angle -> [..., 3, 3] (Rodrigues; exact at angle 0).
torch::Tensor axis_angle_to_matrix(const torch::Tensor& v);
/// [..., 3, 3] -> [..., 3] axis * angle, angle in [0, pi].
torch::Tensor matrix_to_axis_angle(const torch::Tensor& r);
/// [..., 3] (rx, ry, rz) -> R = Rz Ry Rx [..., 3, 3].
torch::Tensor euler_to_matrix(const torch::Tensor& euler);
/// Exact inverse of euler_to_matrix, [..., 3, 3] -> [..., 3].
torch::Tensor matrix_to_euler(const torch::Tensor& r);
/// Geodesic angle [rad] of [..., 3, 3] rotations -> [...].
torch::Tensor rotation_angle(const torch::Tensor& r);

/// Pose -> [4, 4] tensor of the given dtype (CPU).
torch::Tensor pose_to_tensor(const Pose& pose, torch::Dtype dtype = torch::kFloat64);
/// [4, 4] tensor (any dtype/device) -> Pose.
Pose pose_from_tensor(const torch::Tensor& t);

}  // namespace calibformer::tensor
