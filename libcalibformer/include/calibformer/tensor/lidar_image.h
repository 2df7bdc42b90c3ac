#pragma once
/// @file The LiDAR image and the calibration flow on tensors (geometry/lidar_image.h has the
/// pixel rules and the CPU loop these wrap).
#include <cstdint>

#include <torch/types.h>

#include "calibformer/geometry/lidar_image.h"

namespace calibformer::tensor {

using geometry::LidarImageSpec;
using geometry::Pose;

/// Same on tensors: points [N, 4] float32 (any device) -> [2, H, W] float32 on that device.
torch::Tensor project_lidar_image(const torch::Tensor& points,
                                  const Pose& T_cam_lidar,
                                  const LidarImageSpec& spec);

/// Tensor z-buffer implementation (used on CUDA; tested equal to the CPU loop).
torch::Tensor project_lidar_image_tensor(const torch::Tensor& points,
                                         const Pose& T_cam_lidar,
                                         const LidarImageSpec& spec);

/// The calibration flow on the grid of a feature map of stride `stride` (the target of the
/// auxiliary matching loss, docs/training.md): a point that lands in LiDAR-image pixel p under
/// `T_init` belongs to cell floor(p / stride); its flow is where it lands under `T_cam_lidar`
/// minus where it lands under `T_init`, in cells (continuous projections, before any z-buffer).
/// Points kept as project_lidar_image keeps them under T_init, with depth > 0 under T_cam_lidar.
/// @param points [N, 4] float32 (LiDAR frame) on the CPU
/// @return [3, ceil(H / stride), ceil(W / stride)] float32: mean flow x, mean flow y [cells], and
///         the number of points in the cell (0: no flow).
torch::Tensor calibration_flow(const torch::Tensor& points,
                               const Pose& T_init,
                               const Pose& T_cam_lidar,
                               const LidarImageSpec& spec,
                               int64_t stride);

}  // namespace calibformer::tensor
