#pragma once
/// @file Pose from a calibration flow (ours, not the paper's; docs/evaluation.md "Flow solve"):
/// the correction `T_corr` (true T_cam_lidar = T_corr * T_init) whose calibration flow, as
/// tensor::calibration_flow defines it, best matches a measured flow per feature cell, by
/// robust Gauss-Newton. Each cell's predicted flow is the mean over the points that land in it
/// under T_init of (pi(T_corr q) - pi(q)) / stride, q = T_init p, so the measured flow may come
/// from any matcher that estimates calibration_flow (here: the correlation windows the matching
/// loss trains, model::correlation_cell_flow).
#include <cstdint>

#include <torch/types.h>

#include "calibformer/geometry/lidar_image.h"

namespace calibformer::tensor {

using geometry::LidarImageSpec;
using geometry::Pose;

struct FlowSolveOptions {
  int64_t iterations = 10;     ///< Gauss-Newton steps
  double huber_cells = 0.5;    ///< Huber threshold on a cell's flow residual [cells]
  double damping = 1e-6;       ///< Levenberg damping, relative to the normal matrix's trace / 6
  bool solve_rotation = true;  ///< false: rotation stays at the initial guess, 3-DoF translation
  /// @throws ConfigError naming the field.
  void validate() const;
};

struct FlowSolveResult {
  Pose T_corr = Pose::Identity();  ///< true T_cam_lidar = T_corr * T_init
  int64_t cells = 0;               ///< cells with points and weight > 0
  double rms_cells = 0.0;          ///< weighted rms flow residual at the end [cells]
};

/// @param points [N, 4] float32 LiDAR frame, CPU (kept as calibration_flow keeps them)
/// @param flow [2, gh, gw] measured flow (x, y) in cells on the grid calibration_flow uses
/// @param weight [gh, gw] >= 0 per-cell weight (0: ignore the cell)
/// @param initial the starting T_corr (e.g. the network's T_pred^-1)
/// With fewer than 3 weighted cells the initial guess is returned unchanged (cells = count).
FlowSolveResult solve_correction_from_flow(const torch::Tensor& points,
                                           const Pose& T_init,
                                           const LidarImageSpec& spec,
                                           int64_t stride,
                                           const torch::Tensor& flow,
                                           const torch::Tensor& weight,
                                           const Pose& initial,
                                           const FlowSolveOptions& options);

}  // namespace calibformer::tensor
