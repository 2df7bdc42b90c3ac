#include "calibformer/model/correlation.h"

#include <cmath>

#include <torch/nn/functional/padding.h>
#include <torch/nn/functional/pooling.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {

torch::Tensor windowed_correlation(const torch::Tensor& query,
                                   const torch::Tensor& key,
                                   int64_t num_heads,
                                   int64_t max_displacement) {
  TORCH_CHECK(query.dim() == 4 && key.sizes() == query.sizes(),
              "windowed_correlation: query and key must be equal [B, C, H, W], got ", query.sizes(),
              " and ", key.sizes());
  TORCH_CHECK(num_heads >= 1 && query.size(1) % num_heads == 0, "windowed_correlation: ", num_heads,
              " heads do not divide ", query.size(1), " channels");
  TORCH_CHECK(max_displacement >= 0, "windowed_correlation: max_displacement = ", max_displacement,
              ", expected >= 0");
  const int64_t B = query.size(0), C = query.size(1), H = query.size(2), W = query.size(3);
  const int64_t d = max_displacement, D = 2 * d + 1, dh = C / num_heads;
  // Channels-last, so that every product below reduces over the innermost, contiguous axis.
  const auto q = (query.view({B, num_heads, dh, H, W}).permute({0, 1, 3, 4, 2}) /
                  std::sqrt(static_cast<double>(dh)))
                     .contiguous();  // [B, n, H, W, dh]
  const auto kp = torch::constant_pad_nd(key, {d, d, d, d}, 0.0)
                      .view({B, num_heads, dh, H + 2 * d, W + 2 * d})
                      .permute({0, 1, 3, 4, 2})
                      .contiguous();  // [B, n, H+2d, W+2d, dh]
  // For each vertical displacement, one batched matmul of every query row against the padded key
  // row, [W, dh] x [dh, W+2d], and the band M[x, x + dx], dx in [0, 2d], read as a strided view.
  // The matmul computes W+2d instead of 2d+1 products per query, but in BLAS, which beats an
  // elementwise multiply-and-reduce by far.
  std::vector<torch::Tensor> rows;
  rows.reserve(static_cast<size_t>(D));
  const int64_t Wp = W + 2 * d;
  for (int64_t dy = 0; dy < D; ++dy) {
    const auto m = torch::matmul(q, kp.narrow(2, dy, H).transpose(-1, -2)).contiguous();
    rows.push_back(m.as_strided({B, num_heads, H, W, D},
                                {num_heads * H * W * Wp, H * W * Wp, W * Wp, Wp + 1, 1}));
  }
  count_flops(2 * B * C * H * W * D * D);
  // [B, n, H, W, Dy, Dx] -> [B, n, Dy, Dx, H, W]
  return torch::stack(rows, 4).permute({0, 1, 4, 5, 2, 3}).reshape({B, num_heads * D * D, H, W});
}

torch::Tensor correlation_flow_features(const torch::Tensor& f_corr,
                                        int64_t num_heads,
                                        int64_t max_displacement) {
  const int64_t d = max_displacement, D = 2 * d + 1;
  TORCH_CHECK(d >= 1 && num_heads >= 1 && f_corr.dim() == 4 && f_corr.size(1) == num_heads * D * D,
              "correlation_flow_features: expected F_corr [B, ", num_heads * D * D, ", H, W] (",
              num_heads, " heads, d = ", d, " >= 1), got ", f_corr.sizes());
  const int64_t B = f_corr.size(0), H = f_corr.size(2), W = f_corr.size(3);
  const auto p = torch::softmax(f_corr.view({B, num_heads, D, D, H, W}).flatten(2, 3), 2)
                     .view({B, num_heads, D, D, H, W});
  const auto offsets = torch::arange(-d, d + 1, f_corr.options()) / static_cast<double>(d);
  const auto ex = (p.sum(2) * offsets.view({1, 1, D, 1, 1})).sum(2);  // [B, n, H, W]
  const auto ey = (p.sum(3) * offsets.view({1, 1, D, 1, 1})).sum(2);
  const auto peak = std::get<0>(p.flatten(2, 3).max(2));
  return torch::stack({ex, ey, peak}, 2).view({B, 3 * num_heads, H, W});
}

torch::Tensor correlation_cell_flow(const torch::Tensor& f_corr,
                                    int64_t num_heads,
                                    int64_t max_displacement) {
  const auto g = correlation_flow_features(f_corr, num_heads, max_displacement);
  const int64_t B = g.size(0), H = g.size(2), W = g.size(3);
  const auto per_head = g.view({B, num_heads, 3, H, W});
  const auto peak = per_head.select(2, 2);
  const auto norm = peak.sum(1);  // > 0: every softmax has a positive maximum
  const auto d = static_cast<double>(max_displacement);
  const auto fx = (per_head.select(2, 0) * peak).sum(1) / norm * d;
  const auto fy = (per_head.select(2, 1) * peak).sum(1) / norm * d;
  return torch::stack({fx, fy, norm / static_cast<double>(num_heads)}, 1);
}

torch::Tensor lidar_cell_depth(const torch::Tensor& lidar, int64_t stride) {
  TORCH_CHECK(lidar.dim() == 4 && lidar.size(1) >= 1 && stride >= 1 &&
                  lidar.size(2) % stride == 0 && lidar.size(3) % stride == 0,
              "lidar_cell_depth: expected a LiDAR image [B, C, H, W] with H, W divisible by ",
              stride, ", got ", lidar.sizes());
  namespace F = torch::nn::functional;
  const auto depth = lidar.select(1, 0).unsqueeze(1);
  const auto hit = (depth > 0).to(depth.dtype());
  const auto inverse = torch::clamp_max(1.0 / (64.0 * depth.clamp_min(1e-6)), 1.0) * hit;
  const auto pool = [stride](const torch::Tensor& x) {
    return F::avg_pool2d(x, F::AvgPool2dFuncOptions(stride).stride(stride));
  };
  const auto occupancy = pool(hit);
  const auto count = occupancy.clamp_min(0.5 / static_cast<double>(stride * stride));
  return torch::cat({occupancy, pool(depth * hit) / count, pool(inverse) / count}, 1);
}

CorrelationImpl::CorrelationImpl(const config::CorrelationConfig& cfg, int64_t in_channels)
    : cfg_(cfg) {
  cfg.validate();
  if (cfg.mode == config::CorrelationMode::kMultiHead) {
    const auto opts =
        torch::nn::Conv2dOptions(in_channels, cfg.num_heads * cfg.head_dim, 1).bias(false);
    query_proj_ = register_module("query_proj", torch::nn::Conv2d(opts));
    key_proj_ = register_module("key_proj", torch::nn::Conv2d(opts));
  }
}

torch::Tensor CorrelationImpl::forward(const torch::Tensor& lidar, const torch::Tensor& camera) {
  TORCH_CHECK(lidar.dim() == 4 && camera.sizes() == lidar.sizes(),
              "Correlation: F_lidar and F_cam must be equal [B, C, H, W], got ", lidar.sizes(),
              " and ", camera.sizes());
  if (cfg_.mode == config::CorrelationMode::kDotProduct) {
    return windowed_correlation(lidar, camera, 1, cfg_.max_displacement);
  }
  return windowed_correlation(counted_conv(query_proj_, lidar), counted_conv(key_proj_, camera),
                              cfg_.num_heads, cfg_.max_displacement);
}

}  // namespace calibformer::model
