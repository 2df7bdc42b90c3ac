#pragma once
/// @file Transformer decoder of the pose query over the encoder tokens (Vaswani et al., post-norm).
/// The keys get an MLP position encoding of the normalised token positions; values and queries do
/// not. Written out (matmul + softmax) because LibTorch 1.13 has neither batch_first attention nor
/// scaled_dot_product_attention. Names follow torch.nn.TransformerDecoderLayer where they exist
/// (self_attn, multihead_attn, linear1, linear2, norm1..3); projections are split (q/k/v_proj).
#include <cstdint>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"

namespace calibformer::model {

class MultiHeadAttentionImpl : public torch::nn::Module {
 public:
  MultiHeadAttentionImpl(int64_t dim, int64_t num_heads);
  /// query [B, Nq, C], key and value [B, Nk, C] -> [B, Nq, C]
  torch::Tensor forward(const torch::Tensor& query,
                        const torch::Tensor& key,
                        const torch::Tensor& value);

 private:
  int64_t num_heads_;
  torch::nn::Linear q_proj_{nullptr}, k_proj_{nullptr}, v_proj_{nullptr}, out_proj_{nullptr};
};
TORCH_MODULE(MultiHeadAttention);

class DecoderLayerImpl : public torch::nn::Module {
 public:
  DecoderLayerImpl(int64_t dim, const config::DecoderConfig& cfg);
  /// tgt [B, Nq, C], memory and memory_pos [B, Nk, C] -> [B, Nq, C]
  torch::Tensor forward(const torch::Tensor& tgt,
                        const torch::Tensor& memory,
                        const torch::Tensor& memory_pos);

 private:
  MultiHeadAttention self_attn_{nullptr}, multihead_attn_{nullptr};
  torch::nn::Linear linear1_{nullptr}, linear2_{nullptr};
  torch::nn::LayerNorm norm1_{nullptr}, norm2_{nullptr}, norm3_{nullptr};
};
TORCH_MODULE(DecoderLayer);

/// Normalised (x, y) centre of every cell of an H x W map in [-1, 1], row-major: [H*W, 2].
torch::Tensor token_positions(int64_t height, int64_t width, const torch::TensorOptions& options);

class PoseDecoderImpl : public torch::nn::Module {
 public:
  PoseDecoderImpl(const config::DecoderConfig& cfg, int64_t dim);
  /// query [B, Nq, C], memory [B, H*W, C] (row-major tokens of an H x W map) -> [B, Nq, C]
  torch::Tensor forward(const torch::Tensor& query,
                        const torch::Tensor& memory,
                        int64_t height,
                        int64_t width);

 private:
  torch::nn::Linear pos_fc1_{nullptr}, pos_fc2_{nullptr};  // pos_mlp.0, pos_mlp.2
  std::vector<DecoderLayer> layers_;
};
TORCH_MODULE(PoseDecoder);

}  // namespace calibformer::model
