#include "calibformer/model/swin.h"

#include <cmath>
#include <limits>

#include <c10/util/StringUtil.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/dropout.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {
namespace {

/// Region label of each row (or column) of the shifted map: Swin's slices (0, -w), (-w, -s), (-s,
/// end).
torch::Tensor region_labels(int64_t n, int64_t window, int64_t shift) {
  auto labels = torch::zeros({n}, torch::kLong);
  if (shift > 0) {
    labels.narrow(0, n - window, window - shift).fill_(1);
    labels.narrow(0, n - shift, shift).fill_(2);
  }
  return labels;
}

/// Swin's relative_position_index [w*w, w*w] into the (2w-1)^2 bias table.
torch::Tensor relative_position_index(int64_t w) {
  const auto coords = torch::arange(w * w, torch::kLong);
  const auto ry = coords.div(w, "floor"), rx = coords.remainder(w);
  const auto dy = ry.unsqueeze(1) - ry.unsqueeze(0) + (w - 1);
  const auto dx = rx.unsqueeze(1) - rx.unsqueeze(0) + (w - 1);
  return dy * (2 * w - 1) + dx;
}

}  // namespace

torch::Tensor shifted_window_mask(int64_t height,
                                  int64_t width,
                                  int64_t window,
                                  int64_t shift_h,
                                  int64_t shift_w,
                                  const torch::TensorOptions& options) {
  const auto labels = (region_labels(height, window, shift_h).view({height, 1}) * 3 +
                       region_labels(width, window, shift_w).view({1, width}));
  const auto win = window_partition(labels.view({1, height, width, 1}), window).squeeze(-1);
  const auto differ = win.unsqueeze(2) != win.unsqueeze(1);  // [nW, N, N]
  return torch::zeros(differ.sizes(), options)
      .masked_fill(differ.to(options.device()), -std::numeric_limits<double>::infinity());
}

torch::Tensor window_partition(const torch::Tensor& x, int64_t w) {
  const int64_t B = x.size(0), H = x.size(1), W = x.size(2), C = x.size(3);
  return x.view({B, H / w, w, W / w, w, C}).permute({0, 1, 3, 2, 4, 5}).reshape({-1, w * w, C});
}

torch::Tensor window_reverse(const torch::Tensor& windows, int64_t w, int64_t H, int64_t W) {
  const int64_t C = windows.size(2);
  return windows.view({-1, H / w, W / w, w, w, C})
      .permute({0, 1, 3, 2, 4, 5})
      .reshape({-1, H, W, C});
}

WindowAttentionImpl::WindowAttentionImpl(int64_t dim, int64_t window, int64_t num_heads)
    : num_heads_(num_heads), window_(window) {
  qkv_ = register_module("qkv", torch::nn::Linear(dim, 3 * dim));
  proj_ = register_module("proj", torch::nn::Linear(dim, dim));
  relative_position_bias_table_ = register_parameter(
      "relative_position_bias_table", torch::randn({(2 * window - 1) * (2 * window - 1), num_heads})
                                          .mul_(0.02)
                                          .clamp_(-0.04, 0.04));
  relative_position_index_ =
      register_buffer("relative_position_index", relative_position_index(window).view({-1}));
}

torch::Tensor WindowAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& mask) {
  const int64_t Bw = x.size(0), N = x.size(1), C = x.size(2), hd = C / num_heads_;
  const auto qkv =
      counted_linear(qkv_, x).view({Bw, N, 3, num_heads_, hd}).permute({2, 0, 3, 1, 4});
  const auto q = qkv[0] / std::sqrt(static_cast<double>(hd)), k = qkv[1], v = qkv[2];
  auto attn = counted_matmul(q, k.transpose(-2, -1));  // [Bw, heads, N, N]
  const auto bias = relative_position_bias_table_.index_select(0, relative_position_index_)
                        .view({N, N, num_heads_})
                        .permute({2, 0, 1});
  attn = attn + bias.unsqueeze(0);
  if (mask.defined()) {
    const int64_t nW = mask.size(0);
    attn = (attn.view({Bw / nW, nW, num_heads_, N, N}) + mask.view({1, nW, 1, N, N}))
               .view({Bw, num_heads_, N, N});
  }
  const auto out = counted_matmul(attn.softmax(-1), v).transpose(1, 2).reshape({Bw, N, C});
  return counted_linear(proj_, out);
}

SwinBlockImpl::SwinBlockImpl(int64_t dim, const config::SwinConfig& cfg, int64_t shift)
    : window_(cfg.window_size), shift_(shift) {
  norm1_ = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  attn_ = register_module("attn", WindowAttention(dim, cfg.window_size, cfg.num_heads));
  norm2_ = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  const auto hidden = static_cast<int64_t>(std::lround(cfg.mlp_ratio * static_cast<double>(dim)));
  fc1_ = torch::nn::Linear(dim, hidden);
  fc2_ = torch::nn::Linear(hidden, dim);
  // torchvision's MLP: 0 Linear, 1 GELU, 2 Dropout, 3 Linear, 4 Dropout (dropout 0 here).
  register_module("mlp", torch::nn::Sequential(fc1_, torch::nn::GELU(), torch::nn::Dropout(0.0),
                                               fc2_, torch::nn::Dropout(0.0)));
}

torch::Tensor SwinBlockImpl::forward(const torch::Tensor& x) {
  const int64_t H = x.size(1), W = x.size(2);
  const int64_t sh = window_ >= H ? 0 : shift_, sw = window_ >= W ? 0 : shift_;
  auto y = norm1_(x);
  if (sh > 0 || sw > 0) y = torch::roll(y, {-sh, -sw}, {1, 2});
  const auto mask = (sh > 0 || sw > 0) ? shifted_window_mask(H, W, window_, sh, sw, x.options())
                                       : torch::Tensor();
  y = window_reverse(attn_(window_partition(y, window_), mask), window_, H, W);
  if (sh > 0 || sw > 0) y = torch::roll(y, {sh, sw}, {1, 2});
  const auto z = x + y;
  return z + counted_linear(fc2_, torch::gelu(counted_linear(fc1_, norm2_(z))));
}

SwinEncoderImpl::SwinEncoderImpl(const config::SwinConfig& cfg, int64_t dim) : cfg_(cfg) {
  cfg.validate();
  torch::nn::ModuleList blocks;
  for (int64_t i = 0; i < cfg.depth; ++i) {
    blocks_.emplace_back(dim, cfg, i % 2 == 0 ? 0 : cfg.window_size / 2);
    blocks->push_back(blocks_.back());
  }
  register_module("layers", blocks);
  norm_ = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
}

torch::Tensor SwinEncoderImpl::forward(const torch::Tensor& x) {
  const int64_t w = cfg_.window_size;
  TORCH_CHECK(x.dim() == 4 && x.size(2) % w == 0 && x.size(3) % w == 0,
              "SwinEncoder: expected [B, C, H, W] with H, W divisible by window ", w, ", got ",
              x.sizes());
  auto y = x.permute({0, 2, 3, 1}).contiguous();  // [B, H, W, C]
  for (auto& block : blocks_) y = block(y);
  return norm_(y).flatten(1, 2);
}

}  // namespace calibformer::model
