#pragma once
/// @file Forward FLOP counting for model-info and the benchmark. FLOPs = 2 x multiply-accumulates
/// of convolutions, linear layers and matrix products (a DCN counts as its equivalent conv).
/// Modules route those ops through the counted_* helpers; counting is off unless a FlopCounter
/// is alive on the calling thread.
#include <cstdint>
#include <map>
#include <string>

#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>

namespace calibformer::model {

/// While alive, collects the FLOPs of counted ops run on this thread, per stage.
class FlopCounter {
 public:
  FlopCounter();
  ~FlopCounter();
  FlopCounter(const FlopCounter&) = delete;
  FlopCounter& operator=(const FlopCounter&) = delete;
  int64_t total() const;
  /// FLOPs per stage label (FlopStage); ops outside any stage go to "other".
  const std::map<std::string, int64_t>& by_stage() const { return by_stage_; }
  void add(const std::string& stage, int64_t flops) { by_stage_[stage] += flops; }

 private:
  std::map<std::string, int64_t> by_stage_;
  FlopCounter* previous_;
};

/// Labels the FLOPs counted while alive (e.g. "backbones"); the outermost label wins.
class FlopStage {
 public:
  explicit FlopStage(const std::string& name);
  ~FlopStage();
  FlopStage(const FlopStage&) = delete;
  FlopStage& operator=(const FlopStage&) = delete;

 private:
  bool active_;
};

/// Adds FLOPs to the active counter (no-op without one).
void count_flops(int64_t flops);

/// conv(x), counting 2 * B * Cout * Ho * Wo * Cin / groups * kh * kw.
torch::Tensor counted_conv(torch::nn::Conv2d& conv, const torch::Tensor& x);
/// Transposed conv, counting 2 * B * Cin * Hin * Win * Cout / groups * kh * kw.
torch::Tensor counted_conv_transpose(torch::nn::ConvTranspose2d& conv, const torch::Tensor& x);
/// linear(x), counting 2 * rows * in * out.
torch::Tensor counted_linear(torch::nn::Linear& linear, const torch::Tensor& x);
/// torch::matmul(a, b) for [..., n, k] x [..., k, m], counting 2 * batch * n * k * m.
torch::Tensor counted_matmul(const torch::Tensor& a, const torch::Tensor& b);

}  // namespace calibformer::model
