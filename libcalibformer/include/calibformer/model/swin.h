#pragma once
/// @file Swin Transformer encoder (Liu et al.): window attention with relative position bias,
/// shifted windows with the cyclic shift and its attention mask. Names follow torchvision's
/// SwinTransformerBlock (norm1, attn.qkv, attn.proj, attn.relative_position_bias_table, norm2,
/// mlp.0, mlp.3).
#include <cstdint>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"

namespace calibformer::model {

/// Additive attention mask of the shifted windows of an H x W map: [nW, w*w, w*w], 0 where both
/// tokens come from the same region of the cyclically shifted map, -inf otherwise.
/// shift_h / shift_w = 0 gives an all-zero mask.
torch::Tensor shifted_window_mask(int64_t height,
                                  int64_t width,
                                  int64_t window,
                                  int64_t shift_h,
                                  int64_t shift_w,
                                  const torch::TensorOptions& options = {});

/// [B, H, W, C] -> [B * nW, w*w, C] and back.
torch::Tensor window_partition(const torch::Tensor& x, int64_t window);
torch::Tensor window_reverse(const torch::Tensor& windows,
                             int64_t window,
                             int64_t height,
                             int64_t width);

class WindowAttentionImpl : public torch::nn::Module {
 public:
  WindowAttentionImpl(int64_t dim, int64_t window, int64_t num_heads);
  /// x: [B * nW, w*w, C]; mask: [nW, w*w, w*w] or undefined -> [B * nW, w*w, C]
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask);

 private:
  int64_t num_heads_, window_;
  torch::nn::Linear qkv_{nullptr}, proj_{nullptr};
  torch::Tensor relative_position_bias_table_, relative_position_index_;
};
TORCH_MODULE(WindowAttention);

class SwinBlockImpl : public torch::nn::Module {
 public:
  /// shift = 0: W-MSA; shift = window / 2: SW-MSA (per dim 0 where the map is one window).
  SwinBlockImpl(int64_t dim, const config::SwinConfig& cfg, int64_t shift);
  /// x: [B, H, W, C] -> [B, H, W, C]
  torch::Tensor forward(const torch::Tensor& x);

 private:
  int64_t window_, shift_;
  torch::nn::LayerNorm norm1_{nullptr}, norm2_{nullptr};
  WindowAttention attn_{nullptr};
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr};
};
TORCH_MODULE(SwinBlock);

/// depth blocks alternating W-MSA / SW-MSA, then a final LayerNorm (`norm`).
class SwinEncoderImpl : public torch::nn::Module {
 public:
  SwinEncoderImpl(const config::SwinConfig& cfg, int64_t dim);
  /// x: [B, C, H, W] with H, W divisible by the window -> tokens [B, H*W, C] (row-major)
  torch::Tensor forward(const torch::Tensor& x);

 private:
  config::SwinConfig cfg_;
  std::vector<SwinBlock> blocks_;
  torch::nn::LayerNorm norm_{nullptr};
};
TORCH_MODULE(SwinEncoder);

}  // namespace calibformer::model
