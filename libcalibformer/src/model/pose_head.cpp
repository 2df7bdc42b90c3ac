#include "calibformer/model/pose_head.h"

#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/sequential.h>

#include "calibformer/model/flops.h"

namespace calibformer::model {

torch::Tensor canonical_unit_quaternion(const torch::Tensor& q) {
  const auto unit = q / q.pow(2).sum(-1, true).clamp_min(1e-24).sqrt();
  const auto sign =
      torch::where(unit.narrow(-1, 0, 1) < 0, -torch::ones_like(unit.narrow(-1, 0, 1)),
                   torch::ones_like(unit.narrow(-1, 0, 1)));
  return unit * sign;
}

PoseHeadImpl::PoseHeadImpl(const config::HeadConfig& cfg, int64_t in_dim) {
  cfg.validate();
  t1_ = torch::nn::Linear(in_dim, cfg.hidden_dim);
  t2_ = torch::nn::Linear(cfg.hidden_dim, 3);
  q1_ = torch::nn::Linear(in_dim, cfg.hidden_dim);
  q2_ = torch::nn::Linear(cfg.hidden_dim, 4);
  register_module("fc_t", torch::nn::Sequential(t1_, torch::nn::ReLU(), t2_));
  register_module("fc_q", torch::nn::Sequential(q1_, torch::nn::ReLU(), q2_));
  torch::NoGradGuard no_grad;
  t2_->weight.mul_(1e-2);
  t2_->bias.zero_();
  q2_->weight.mul_(1e-2);
  q2_->bias.copy_(torch::tensor({1.0f, 0.0f, 0.0f, 0.0f}));
}

PoseOutput PoseHeadImpl::forward(const torch::Tensor& x) {
  PoseOutput out;
  out.translation = counted_linear(t2_, torch::relu(counted_linear(t1_, x)));
  out.rotation =
      canonical_unit_quaternion(counted_linear(q2_, torch::relu(counted_linear(q1_, x))));
  return out;
}

}  // namespace calibformer::model
