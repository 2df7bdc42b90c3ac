#include "calibformer/model/dense_block.h"

#include <c10/util/StringUtil.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/container/modulelist.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {

DenseBlockImpl::DenseBlockImpl(const config::DenseConfig& cfg,
                               int64_t in_channels,
                               int64_t out_channels) {
  cfg.validate();
  torch::nn::ModuleList layers;
  int64_t channels = in_channels;
  for (int64_t i = 0; i < cfg.num_layers; ++i) {
    torch::nn::Conv2d conv(
        torch::nn::Conv2dOptions(channels, cfg.growth_rate, 3).padding(1).bias(false));
    torch::nn::BatchNorm2d bn(cfg.growth_rate);
    // layers.i.0 = conv, layers.i.1 = BN, layers.i.2 = ReLU
    layers->push_back(torch::nn::Sequential(conv, bn, torch::nn::ReLU()));
    convs_.push_back(conv);
    bns_.push_back(bn);
    channels += cfg.growth_rate;
  }
  register_module("layers", layers);
  proj_ = register_module("proj",
                          torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, out_channels, 1)));
}

torch::Tensor DenseBlockImpl::forward(const torch::Tensor& x) {
  std::vector<torch::Tensor> features{x};
  for (size_t i = 0; i < convs_.size(); ++i) {
    const auto input = features.size() == 1 ? x : torch::cat(features, 1);
    features.push_back(torch::relu(bns_[i](counted_conv(convs_[i], input))));
  }
  return counted_conv(proj_, features.size() == 1 ? x : torch::cat(features, 1));
}

}  // namespace calibformer::model
