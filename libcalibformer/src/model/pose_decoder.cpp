#include "calibformer/model/pose_decoder.h"

#include <cmath>

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/modulelist.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {

MultiHeadAttentionImpl::MultiHeadAttentionImpl(int64_t dim, int64_t num_heads)
    : num_heads_(num_heads) {
  q_proj_ = register_module("q_proj", torch::nn::Linear(dim, dim));
  k_proj_ = register_module("k_proj", torch::nn::Linear(dim, dim));
  v_proj_ = register_module("v_proj", torch::nn::Linear(dim, dim));
  out_proj_ = register_module("out_proj", torch::nn::Linear(dim, dim));
}

torch::Tensor MultiHeadAttentionImpl::forward(const torch::Tensor& query,
                                              const torch::Tensor& key,
                                              const torch::Tensor& value) {
  const int64_t B = query.size(0), Nq = query.size(1), Nk = key.size(1), C = query.size(2);
  const int64_t hd = C / num_heads_;
  const auto split = [&](const torch::Tensor& t, int64_t n) {
    return t.view({B, n, num_heads_, hd}).transpose(1, 2);  // [B, heads, n, hd]
  };
  const auto q = split(counted_linear(q_proj_, query), Nq) / std::sqrt(static_cast<double>(hd));
  const auto k = split(counted_linear(k_proj_, key), Nk);
  const auto v = split(counted_linear(v_proj_, value), Nk);
  const auto attn = counted_matmul(q, k.transpose(-2, -1)).softmax(-1);  // [B, heads, Nq, Nk]
  return counted_linear(out_proj_, counted_matmul(attn, v).transpose(1, 2).reshape({B, Nq, C}));
}

DecoderLayerImpl::DecoderLayerImpl(int64_t dim, const config::DecoderConfig& cfg) {
  self_attn_ = register_module("self_attn", MultiHeadAttention(dim, cfg.num_heads));
  multihead_attn_ = register_module("multihead_attn", MultiHeadAttention(dim, cfg.num_heads));
  linear1_ = register_module("linear1", torch::nn::Linear(dim, cfg.ffn_dim));
  linear2_ = register_module("linear2", torch::nn::Linear(cfg.ffn_dim, dim));
  const auto ln = torch::nn::LayerNormOptions({dim});
  norm1_ = register_module("norm1", torch::nn::LayerNorm(ln));
  norm2_ = register_module("norm2", torch::nn::LayerNorm(ln));
  norm3_ = register_module("norm3", torch::nn::LayerNorm(ln));
}

torch::Tensor DecoderLayerImpl::forward(const torch::Tensor& tgt,
                                        const torch::Tensor& memory,
                                        const torch::Tensor& memory_pos) {
  auto x = norm1_(tgt + self_attn_(tgt, tgt, tgt));
  x = norm2_(x + multihead_attn_(x, memory + memory_pos, memory));
  return norm3_(x + counted_linear(linear2_, torch::relu(counted_linear(linear1_, x))));
}

torch::Tensor token_positions(int64_t height, int64_t width, const torch::TensorOptions& options) {
  const auto ys = (torch::arange(height, options) + 0.5) * (2.0 / static_cast<double>(height)) - 1;
  const auto xs = (torch::arange(width, options) + 0.5) * (2.0 / static_cast<double>(width)) - 1;
  return torch::stack({xs.view({1, width}).expand({height, width}),
                       ys.view({height, 1}).expand({height, width})},
                      -1)
      .view({height * width, 2});
}

PoseDecoderImpl::PoseDecoderImpl(const config::DecoderConfig& cfg, int64_t dim) {
  cfg.validate();
  pos_fc1_ = torch::nn::Linear(2, cfg.pos_hidden);
  pos_fc2_ = torch::nn::Linear(cfg.pos_hidden, dim);
  register_module("pos_mlp", torch::nn::Sequential(pos_fc1_, torch::nn::ReLU(), pos_fc2_));
  torch::nn::ModuleList layers;
  for (int64_t i = 0; i < cfg.num_layers; ++i) {
    layers_.emplace_back(dim, cfg);
    layers->push_back(layers_.back());
  }
  register_module("layers", layers);
}

torch::Tensor PoseDecoderImpl::forward(const torch::Tensor& query,
                                       const torch::Tensor& memory,
                                       int64_t height,
                                       int64_t width) {
  TORCH_CHECK(memory.dim() == 3 && memory.size(1) == height * width && query.dim() == 3 &&
                  query.size(2) == memory.size(2),
              "PoseDecoder: expected query [B, Nq, C] and memory [B, ", height * width,
              ", C], got ", query.sizes(), " and ", memory.sizes());
  const auto pos = counted_linear(
      pos_fc2_,
      torch::relu(counted_linear(pos_fc1_, token_positions(height, width, memory.options()))));
  auto x = query;
  for (auto& layer : layers_) x = layer(x, memory, pos.unsqueeze(0));
  return x;
}

}  // namespace calibformer::model
