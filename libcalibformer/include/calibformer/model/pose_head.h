#pragma once
/// @file FFN heads that regress the deviation T_pred = (t, q).
#include <cstdint>

#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"

namespace calibformer::model {

/// The predicted deviation T_pred (paper Eq. 9).
struct PoseOutput {
  torch::Tensor translation;  ///< [B, 3] t_pred [m]
  torch::Tensor rotation;     ///< [B, 4] q_pred (w, x, y, z), unit norm, w >= 0
  /// [B, heads * D * D, H, W] the correlation volume F_corr (CalibNet fills it; the auxiliary
  /// matching loss reads it).
  torch::Tensor correlation;
};

/// fc_t: Linear-ReLU-Linear -> t (3); fc_q: Linear-ReLU-Linear -> q (4), normalised, sign w >= 0.
/// The last layers start with biases t = 0, q = (1, 0, 0, 0) and weights scaled by 1e-2, so the
/// initial output is the identity up to ~1e-2 while every parameter still gets a gradient.
class PoseHeadImpl : public torch::nn::Module {
 public:
  PoseHeadImpl(const config::HeadConfig& cfg, int64_t in_dim);
  /// x: [B, in_dim] -> PoseOutput
  PoseOutput forward(const torch::Tensor& x);

 private:
  torch::nn::Linear t1_{nullptr}, t2_{nullptr}, q1_{nullptr}, q2_{nullptr};
};
TORCH_MODULE(PoseHead);

/// [B, 4] quaternion -> unit norm with w >= 0 (safe at zero norm).
torch::Tensor canonical_unit_quaternion(const torch::Tensor& q);

}  // namespace calibformer::model
