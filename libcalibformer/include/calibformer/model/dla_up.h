#pragma once
/// @file Enhanced deep layer aggregation of CenterTrack (Zhou et al. 2020, `dla.py`): DLAUp +
/// IDAUp with DCNv2 nodes and depthwise bilinear transposed-conv upsampling. Registered names
/// mirror CenterTrack's (ida_0.proj_1.conv.weight, ...).
#include <cstdint>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"
#include "calibformer/model/deform_conv.h"

namespace calibformer::model {

/// Depthwise ConvTranspose2d(C, C, 2f, stride f, padding f/2, groups C, no bias) of x
/// [B, C, H, W] -> [B, C, fH, fW], computed as 4 per-channel multiply-adds per output phase
/// (LibTorch's CPU depthwise transposed conv loops over the channels). f even.
torch::Tensor upsample_depthwise(const torch::Tensor& x, const torch::Tensor& weight, int64_t f);

/// CenterTrack's `DeformConv`: 3x3 DCNv2 (`conv`), then BN + ReLU (`actf`).
class DeformConvBlockImpl : public torch::nn::Module {
 public:
  DeformConvBlockImpl(int64_t in_channels, int64_t out_channels, int64_t deformable_groups);
  /// x: [B, in, H, W] -> [B, out, H, W]
  torch::Tensor forward(const torch::Tensor& x);

 private:
  DeformConv2d conv_{nullptr};
  torch::nn::Sequential actf_{nullptr};
};
TORCH_MODULE(DeformConvBlock);

/// Iterative deep aggregation: layers[i] = node_i(up_i(proj_i(layers[i])) + layers[i-1]).
/// Extension: when channels[0] != out_channels, `proj_0` projects layers[startp] first.
class IDAUpImpl : public torch::nn::Module {
 public:
  /// @param up_factors upsampling factor of each level relative to level 0 (1, 2, 4, ...)
  IDAUpImpl(int64_t out_channels,
            const std::vector<int64_t>& channels,
            const std::vector<int64_t>& up_factors,
            int64_t deformable_groups);
  /// Aggregates layers[startp..endp) in place; layers[endp-1] holds the result.
  void forward(std::vector<torch::Tensor>& layers, int64_t startp, int64_t endp);

 private:
  std::vector<DeformConvBlock> proj_, node_;
  std::vector<torch::nn::ConvTranspose2d> up_;  // holds the weights; run by upsample_depthwise
  std::vector<int64_t> up_factors_;
  DeformConvBlock proj0_{nullptr};
};
TORCH_MODULE(IDAUp);

/// DLAUp: a chain of IDAUps from the coarsest level down, each adding skip connections to all
/// finer levels. Returns the aggregated maps, finest first.
class DLAUpImpl : public torch::nn::Module {
 public:
  DLAUpImpl(const std::vector<int64_t>& channels, int64_t deformable_groups);
  std::vector<torch::Tensor> forward(std::vector<torch::Tensor> layers);

 private:
  std::vector<IDAUp> ida_;
};
TORCH_MODULE(DLAUp);

/// The upsampling neck of one branch: DLAUp over the backbone stages with stride >= 32 / rate,
/// then IDAUp over all but the coarsest of its outputs (CenterTrack's DLASeg, last_level).
class DlaNeckImpl : public torch::nn::Module {
 public:
  DlaNeckImpl(const config::DlaConfig& cfg, const std::vector<int64_t>& stage_widths);
  /// stages: the 4 ResNet stage maps (strides 4..32) -> [B, out_channels, H/s, W/s], s = 32/rate
  torch::Tensor forward(const std::vector<torch::Tensor>& stages);

 private:
  int64_t num_levels_;
  DLAUp dla_up_{nullptr};
  IDAUp ida_up_{nullptr};
};
TORCH_MODULE(DlaNeck);

}  // namespace calibformer::model
