#pragma once
/// @file Training loss of the paper (Eq. 5-8): L = lambda_t L_t + lambda_r L_r + lambda_p L_p.
#include <torch/types.h>

#include "calibformer/config/calib_config.h"

namespace calibformer::train {

/// The loss and its weighted-before terms (all scalars).
struct LossTerms {
  torch::Tensor total;        ///< lambda_t L_t + lambda_r L_r + lambda_p L_p
  torch::Tensor translation;  ///< L_t, SmoothL1 [m], mean over batch and x, y, z
  torch::Tensor rotation;     ///< L_r, mean D_a [rad]
  torch::Tensor points;       ///< L_p, mean point displacement [m]
};

/// Eq. (7) geodesic distance D_a = 2 atan2(||Im(q_gt q_pred*)||, |Re(q_gt q_pred*)|) [rad], in
/// [0, pi]. Both inputs are normalised here. atan2 with |Re| (instead of the paper's
/// arctan(||Im|| / Re)) stays correct for Re < 0 (q and -q are the same rotation), and the norm is
/// clamped so that its gradient at zero error is finite.
/// @param q_gt, q_pred [..., 4] (w, x, y, z) @return [...]
torch::Tensor quaternion_angular_distance(const torch::Tensor& q_gt, const torch::Tensor& q_pred);

/// Eq. (8) L_p = mean_i ||T_gt^-1 T_pred p_i - p_i|| over a batch.
/// @param T_gt, T_pred [B, 4, 4] @param points [B, N, 3] (camera frame) @return scalar
torch::Tensor point_distance_loss(const torch::Tensor& T_gt,
                                  const torch::Tensor& T_pred,
                                  const torch::Tensor& points);

/// The full loss for predictions t_pred [B, 3], q_pred [B, 4] against t_gt [B, 3], q_gt [B, 4]
/// (the ground-truth deviation Delta T, T_init = Delta T * T_camera_lidar) and points [B, N, 3].
LossTerms calib_loss(const config::LossConfig& cfg,
                     const torch::Tensor& t_pred,
                     const torch::Tensor& q_pred,
                     const torch::Tensor& t_gt,
                     const torch::Tensor& q_gt,
                     const torch::Tensor& points);

}  // namespace calibformer::train
