#pragma once
/// @file ResNet-18 feature extractor; registered names mirror torchvision's resnet18 (no fc).
#include <cstdint>
#include <filesystem>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

namespace calibformer::model {

struct BasicBlockOptions {
  BasicBlockOptions(int64_t in_planes, int64_t planes) : in_planes_(in_planes), planes_(planes) {}
  TORCH_ARG(int64_t, in_planes);
  TORCH_ARG(int64_t, planes);
  TORCH_ARG(int64_t, stride) = 1;
};

/// ResNet-18 residual block. Sub-module names mirror torchvision's so exported weights load 1:1.
class BasicBlockImpl : public torch::nn::Module {
 public:
  explicit BasicBlockImpl(const BasicBlockOptions& options);
  /// x: [B, in_planes, H, W] -> [B, planes, H / stride, W / stride]
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr}, bn2_{nullptr};
  torch::nn::Conv2d down_conv_{nullptr};     // downsample.0, absent when shapes already match
  torch::nn::BatchNorm2d down_bn_{nullptr};  // downsample.1
};
TORCH_MODULE(BasicBlock);

/// Example: ResNet18 net(ResNet18Options(2));  // LiDAR branch
struct ResNet18Options {
  explicit ResNet18Options(int64_t in_channels = 3) : in_channels_(in_channels) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(std::vector<int64_t>, widths) = std::vector<int64_t>{64, 128, 256, 512};
};

/// The four stage outputs of a ResNet.
struct ResNetFeatures {
  /// layer1..layer4: [B, widths[i], H / 2^(i+2), W / 2^(i+2)] (strides 4, 8, 16, 32)
  std::vector<torch::Tensor> stages;
};

class ResNet18Impl : public torch::nn::Module {
 public:
  explicit ResNet18Impl(const ResNet18Options& options = ResNet18Options());
  /// x: [B, in_channels, H, W], H and W divisible by 32.
  ResNetFeatures forward(const torch::Tensor& x);
  const ResNet18Options& options() const { return options_; }

 private:
  ResNet18Options options_;
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr};
  std::vector<torch::nn::Sequential> layers_;
};
TORCH_MODULE(ResNet18);

/// Loads a torchvision ResNet-18 state_dict saved by scripts/export_resnet18_weights.py
/// (torch.save(dict(model.state_dict()), f)) key-for-key; `fc.*` is ignored.
/// @throws IoError when unreadable; FormatError on a missing/unexpected key or a shape mismatch.
void load_resnet18_weights(ResNet18& net, const std::filesystem::path& path);

}  // namespace calibformer::model
