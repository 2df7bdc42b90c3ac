#include "calibformer/model/flops.h"

#include <torch/nn/functional/conv.h>

namespace calibformer::model {
namespace {
thread_local FlopCounter* g_counter = nullptr;
thread_local const std::string* g_stage = nullptr;
const std::string kOther = "other";
}  // namespace

FlopCounter::FlopCounter() : previous_(g_counter) { g_counter = this; }
FlopCounter::~FlopCounter() { g_counter = previous_; }

int64_t FlopCounter::total() const {
  int64_t sum = 0;
  for (const auto& kv : by_stage_) sum += kv.second;
  return sum;
}

FlopStage::FlopStage(const std::string& name) : active_(g_stage == nullptr) {
  if (active_) g_stage = new std::string(name);
}
FlopStage::~FlopStage() {
  if (active_) {
    delete g_stage;
    g_stage = nullptr;
  }
}

void count_flops(int64_t flops) {
  if (g_counter != nullptr) g_counter->add(g_stage != nullptr ? *g_stage : kOther, flops);
}

torch::Tensor counted_conv(torch::nn::Conv2d& conv, const torch::Tensor& x) {
  auto y = conv->forward(x);
  if (g_counter != nullptr) {
    const auto& w = conv->weight;  // [Cout, Cin / groups, kh, kw]
    count_flops(2 * y.numel() * w.size(1) * w.size(2) * w.size(3));
  }
  return y;
}

torch::Tensor counted_conv_transpose(torch::nn::ConvTranspose2d& conv, const torch::Tensor& x) {
  auto y = conv->forward(x);
  if (g_counter != nullptr) {
    const auto& w = conv->weight;  // [Cin, Cout / groups, kh, kw]
    count_flops(2 * x.numel() * w.size(1) * w.size(2) * w.size(3));
  }
  return y;
}

torch::Tensor counted_linear(torch::nn::Linear& linear, const torch::Tensor& x) {
  auto y = linear->forward(x);
  if (g_counter != nullptr) count_flops(2 * y.numel() * linear->weight.size(1));
  return y;
}

torch::Tensor counted_matmul(const torch::Tensor& a, const torch::Tensor& b) {
  auto y = torch::matmul(a, b);
  if (g_counter != nullptr) count_flops(2 * y.numel() * a.size(-1));
  return y;
}

}  // namespace calibformer::model
