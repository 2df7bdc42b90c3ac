#pragma once
/// @file Multi-head windowed correlation (paper Sec. III-C, Eq. 2-3).
#include <cstdint>

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"

namespace calibformer::model {

/// out[b, h*D^2 + (dy+d)*D + (dx+d), y, x] =
///   <query[b, h, :, y, x], key[b, h, :, y+dy, x+dx]> / sqrt(C / num_heads),
/// D = 2d+1, |dx|, |dy| <= d, zero where (y+dy, x+dx) lies outside the map. No HW x HW matrix:
/// one row of displacements at a time (2d+1 passes over an unfolded view).
/// @param query, key [B, num_heads * d_head, H, W] (query on the LiDAR grid, key from the camera)
/// @return [B, num_heads * D^2, H, W]
torch::Tensor windowed_correlation(const torch::Tensor& query,
                                   const torch::Tensor& key,
                                   int64_t num_heads,
                                   int64_t max_displacement);

/// Geometry features, part 1 (ours, not the paper's; docs/model.md "Geometry features"): each
/// head's window as a distribution (softmax over its D^2 displacements, the distribution the
/// matching loss trains) summarised per cell by its expected displacement and its peak.
/// @param f_corr [B, num_heads * D^2, H, W] as windowed_correlation returns it
/// @return [B, 3 * num_heads, H, W]: per head E[dx] / d, E[dy] / d (in [-1, 1]) and max p
torch::Tensor correlation_flow_features(const torch::Tensor& f_corr,
                                        int64_t num_heads,
                                        int64_t max_displacement);

/// The correlation read as a measured calibration flow (for tensor::solve_correction_from_flow):
/// per cell the heads' expected displacements (correlation_flow_features) averaged with their
/// peaks as weights, in cells, and the mean peak as the cell's confidence.
/// @return [B, 3, H, W]: flow x, flow y [cells], confidence in (0, 1]
torch::Tensor correlation_cell_flow(const torch::Tensor& f_corr,
                                    int64_t num_heads,
                                    int64_t max_displacement);

/// Geometry features, part 2: the LiDAR image's depth per stride x stride cell, so that the
/// regressor can turn a displacement in pixels into a translation in metres (a translation t
/// moves a point at depth z by f * t / z pixels).
/// @param lidar [B, 2, H, W] network LiDAR image (channel 0: depth / max_depth, 0 = no point);
///        H and W divisible by stride
/// @return [B, kLidarCellChannels, H / stride, W / stride]: the fraction of pixels with a point,
///         the mean of depth / max_depth over them, and the mean of min(1, 1 / (64 * depth /
///         max_depth)) over them (the inverse depth in units of 64 / max_depth, 1.25 m at 80 m);
///         0 in cells without points
torch::Tensor lidar_cell_depth(const torch::Tensor& lidar, int64_t stride);

/// kMultiHead: per-head linear projections (1x1 convs `query_proj`, `key_proj`, no bias) of
/// F_lidar (queries) and F_cam (keys) to num_heads * head_dim. kDotProduct: the plain inner
/// product of the features, one head, no parameters.
class CorrelationImpl : public torch::nn::Module {
 public:
  CorrelationImpl(const config::CorrelationConfig& cfg, int64_t in_channels);
  /// lidar, camera: [B, C, H, W] -> F_corr [B, n * (2d+1)^2, H, W]
  torch::Tensor forward(const torch::Tensor& lidar, const torch::Tensor& camera);

 private:
  config::CorrelationConfig cfg_;
  torch::nn::Conv2d query_proj_{nullptr}, key_proj_{nullptr};
};
TORCH_MODULE(Correlation);

}  // namespace calibformer::model
