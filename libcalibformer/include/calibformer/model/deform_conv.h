#pragma once
/// @file Modulated deformable convolution (DCNv2, Zhu et al. 2019), tensor contract of
/// torchvision.ops.deform_conv2d. On CPU the bilinear sampling is a hand-written kernel with its
/// own backward (an autograd Function); on other devices it is built from ATen ops.
#include <cstdint>

#include <torch/expanding_array.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>

namespace calibformer::model {

/// How the column matrix is built. kAuto: the CPU kernel for float/double CPU tensors, else ATen.
/// kAten / kCpuKernel force one (tests compare them).
enum class DeformBackend { kAuto, kAten, kCpuKernel };

/// out[b, o, y, x] = bias[o] + sum_{c, k} weight[o, c, k] * mask[b, g(c), k, y, x] *
///   bilinear(input[b, c], p_k(y, x) + offset[b, g(c), k]), zero outside the input.
/// The bilinear taps are gathered into a column matrix [B, Ho*Wo, kh*kw*C] and reduced by one
/// matmul with the weights.
/// @param input  [B, C, H, W]
/// @param offset [B, 2*G*kh*kw, Ho, Wo], (dy, dx) interleaved per tap, G offset groups
/// @param weight [Cout, C, kh, kw] (weight groups are not supported)
/// @param bias   [Cout] or undefined
/// @param mask   [B, G*kh*kw, Ho, Wo] or undefined (= 1)
/// @return [B, Cout, Ho, Wo]
torch::Tensor deform_conv2d(const torch::Tensor& input,
                            const torch::Tensor& offset,
                            const torch::Tensor& weight,
                            const torch::Tensor& bias,
                            const torch::Tensor& mask,
                            torch::ExpandingArray<2> stride = 1,
                            torch::ExpandingArray<2> padding = 0,
                            torch::ExpandingArray<2> dilation = 1,
                            DeformBackend backend = DeformBackend::kAuto);

/// Example: DeformConv2d dcn(DeformConv2dOptions(64, 64, 3).padding(1));
struct DeformConv2dOptions {
  DeformConv2dOptions(int64_t in_channels, int64_t out_channels, int64_t kernel_size)
      : in_channels_(in_channels), out_channels_(out_channels), kernel_size_(kernel_size) {}
  TORCH_ARG(int64_t, in_channels);
  TORCH_ARG(int64_t, out_channels);
  TORCH_ARG(int64_t, kernel_size);
  TORCH_ARG(int64_t, stride) = 1;
  TORCH_ARG(int64_t, padding) = 0;
  TORCH_ARG(int64_t, dilation) = 1;
  TORCH_ARG(int64_t, deformable_groups) = 1;
};

/// DCNv2's `DCN` layer: offsets and masks come from a zero-initialised conv `conv_offset_mask`
/// (3*G*kh*kw channels: 2*G*kh*kw offsets, then G*kh*kw masks through a sigmoid), so it starts
/// as a plain conv with mask 0.5. Names: weight, bias, conv_offset_mask.{weight,bias}.
class DeformConv2dImpl : public torch::nn::Module {
 public:
  explicit DeformConv2dImpl(const DeformConv2dOptions& options);
  /// x: [B, in_channels, H, W] -> [B, out_channels, Ho, Wo]
  torch::Tensor forward(const torch::Tensor& x);

  torch::Tensor weight, bias;

 private:
  DeformConv2dOptions options_;
  torch::nn::Conv2d conv_offset_mask_{nullptr};
};
TORCH_MODULE(DeformConv2d);

}  // namespace calibformer::model
