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
