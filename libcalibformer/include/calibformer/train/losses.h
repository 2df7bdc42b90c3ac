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
  torch::Tensor match;        ///< L_match (correlation_match_loss), 0 when lambda_match = 0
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

/// Auxiliary matching loss (not in the paper; docs/training.md): every correlation window is read
/// as a distribution over its D x D displacements (softmax per head), and the cross-entropy is
/// taken against the calibration flow, spread bilinearly over the four nearest displacements.
/// Mean over heads and over the cells that have a flow inside the window.
/// @param correlation [B, heads * D * D, H, W], D = 2 d + 1, channel (head, dy + d, dx + d)
///        comparing LiDAR cell (y, x) with camera cell (y + dy, x + dx)
/// @param flow [B, 3, H, W] tensor::calibration_flow (x, y in cells, point count)
/// @return scalar (0 when no cell has a flow in the window)
torch::Tensor correlation_match_loss(const torch::Tensor& correlation,
                                     int64_t num_heads,
                                     int64_t max_displacement,
                                     const torch::Tensor& flow);

}  // namespace calibformer::train
