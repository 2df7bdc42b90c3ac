#pragma once
/// @file Densely connected convolutions (Huang et al. 2017) that lift F_corr to d_model.
#include <cstdint>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"

namespace calibformer::model {

/// layers.i = conv3x3-BN-ReLU over the concatenation of the input and all earlier outputs
/// (growth_rate channels each); `proj` = 1x1 conv of the final concatenation to d_model.
class DenseBlockImpl : public torch::nn::Module {
 public:
  DenseBlockImpl(const config::DenseConfig& cfg, int64_t in_channels, int64_t out_channels);
  /// x: [B, in_channels, H, W] -> [B, out_channels, H, W]
  torch::Tensor forward(const torch::Tensor& x);

 private:
  std::vector<torch::nn::Conv2d> convs_;
  std::vector<torch::nn::BatchNorm2d> bns_;
  torch::nn::Conv2d proj_{nullptr};
};
TORCH_MODULE(DenseBlock);

}  // namespace calibformer::model
