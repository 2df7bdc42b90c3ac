#include "calibformer/train/losses.h"

#include "calibformer/tensor/se3.h"

namespace calibformer::train {
namespace {

torch::Tensor safe_normalize(const torch::Tensor& q) {
  return q / q.pow(2).sum(-1, true).clamp_min(1e-24).sqrt();
}

}  // namespace

torch::Tensor quaternion_angular_distance(const torch::Tensor& q_gt, const torch::Tensor& q_pred) {
  TORCH_CHECK(q_gt.size(-1) == 4 && q_pred.size(-1) == 4,
              "quaternion_angular_distance: expected [..., 4] (w, x, y, z), got ", q_gt.sizes(),
              " and ", q_pred.sizes());
  const auto d = tensor::quaternion_multiply(safe_normalize(q_gt),
                                             tensor::quaternion_conjugate(safe_normalize(q_pred)));
  const auto re = d.select(-1, 0).abs();
  const auto im = d.narrow(-1, 1, 3).pow(2).sum(-1).clamp_min(1e-24).sqrt();
  return 2.0 * torch::atan2(im, re);
}

torch::Tensor point_distance_loss(const torch::Tensor& T_gt,
                                  const torch::Tensor& T_pred,
                                  const torch::Tensor& points) {
  TORCH_CHECK(T_gt.dim() == 3 && T_gt.sizes().slice(1) == torch::IntArrayRef({4, 4}) &&
                  T_pred.sizes() == T_gt.sizes(),
              "point_distance_loss: expected T_gt, T_pred [B, 4, 4], got ", T_gt.sizes(), " and ",
              T_pred.sizes());
  TORCH_CHECK(points.dim() == 3 && points.size(0) == T_gt.size(0) && points.size(2) == 3,
              "point_distance_loss: expected points [", T_gt.size(0), ", N, 3], got ",
              points.sizes());
  const auto T = tensor::se3_compose(tensor::se3_inverse(T_gt), T_pred);
  const auto diff = tensor::se3_apply(T, points) - points;
  return diff.pow(2).sum(-1).clamp_min(1e-24).sqrt().mean();
}

LossTerms calib_loss(const config::LossConfig& cfg,
                     const torch::Tensor& t_pred,
                     const torch::Tensor& q_pred,
                     const torch::Tensor& t_gt,
                     const torch::Tensor& q_gt,
                     const torch::Tensor& points) {
  TORCH_CHECK(t_pred.dim() == 2 && t_pred.size(1) == 3 && t_gt.sizes() == t_pred.sizes(),
              "calib_loss: expected t_pred, t_gt [B, 3], got ", t_pred.sizes(), " and ",
              t_gt.sizes());
  TORCH_CHECK(q_pred.dim() == 2 && q_pred.size(1) == 4 && q_gt.sizes() == q_pred.sizes(),
              "calib_loss: expected q_pred, q_gt [B, 4], got ", q_pred.sizes(), " and ",
              q_gt.sizes());
  LossTerms terms;
  // Eq. (6)
  terms.translation = torch::smooth_l1_loss(t_pred, t_gt, at::Reduction::Mean, cfg.smooth_l1_beta);
  // Eq. (7)
  terms.rotation = quaternion_angular_distance(q_gt, q_pred).mean();
  // Eq. (8)
  const auto T_gt = tensor::se3_from_tq(t_gt, q_gt);
  const auto T_pred = tensor::se3_from_tq(t_pred, q_pred);
  terms.points = point_distance_loss(T_gt, T_pred, points);
  terms.match = torch::zeros({}, terms.points.options());
  terms.total = cfg.lambda_t * terms.translation + cfg.lambda_r * terms.rotation +
                cfg.lambda_p * terms.points;
  return terms;
}

torch::Tensor correlation_match_loss(const torch::Tensor& correlation,
                                     int64_t num_heads,
                                     int64_t max_displacement,
                                     const torch::Tensor& flow) {
  const int64_t d = max_displacement, D = 2 * d + 1;
  TORCH_CHECK(d >= 1 && num_heads >= 1,
              "correlation_match_loss: needs max_displacement >= 1 and "
              "num_heads >= 1, got ",
              d, " and ", num_heads);
  TORCH_CHECK(correlation.dim() == 4 && correlation.size(1) == num_heads * D * D,
              "correlation_match_loss: expected correlation [B, ", num_heads * D * D,
              ", H, W], got ", correlation.sizes());
  const int64_t B = correlation.size(0), H = correlation.size(2), W = correlation.size(3);
  TORCH_CHECK(flow.dim() == 4 && flow.size(0) == B && flow.size(1) == 3 && flow.size(2) == H &&
                  flow.size(3) == W,
              "correlation_match_loss: expected flow [", B, ", 3, ", H, ", ", W, "], got ",
              flow.sizes());
  const auto logp =
      torch::log_softmax(correlation.to(torch::kFloat32).view({B, num_heads, D * D, H, W}), 2);
  const auto f = flow.to(correlation.device(), torch::kFloat32);
  const auto fx = f.select(1, 0), fy = f.select(1, 1);
  const auto valid = (f.select(1, 2) > 0) & (fx.abs() <= d) & (fy.abs() <= d);
  // Bin coordinates in [0, 2d]; the lower corner is clamped to 2d - 1 so that both corners exist.
  const auto bx = torch::where(valid, fx + d, torch::zeros_like(fx));
  const auto by = torch::where(valid, fy + d, torch::zeros_like(fy));
  const auto x0 = bx.floor().clamp(0, 2 * d - 1), y0 = by.floor().clamp(0, 2 * d - 1);
  const auto wx1 = bx - x0, wy1 = by - y0;
  const auto wx0 = 1 - wx1, wy0 = 1 - wy1;
  auto target = torch::zeros({B, D * D, H, W}, logp.options());
  const auto add = [&](const torch::Tensor& yi, const torch::Tensor& xi, const torch::Tensor& w) {
    target.scatter_add_(1, (yi * D + xi).to(torch::kLong).unsqueeze(1), w.unsqueeze(1));
  };
  add(y0, x0, wy0 * wx0);
  add(y0, x0 + 1, wy0 * wx1);
  add(y0 + 1, x0, wy1 * wx0);
  add(y0 + 1, x0 + 1, wy1 * wx1);
  const auto ce = -(target.unsqueeze(1) * logp).sum(2).mean(1);  // [B, H, W]
  const auto mask = valid.to(torch::kFloat32);
  return (ce * mask).sum() / mask.sum().clamp_min(1.0);
}

}  // namespace calibformer::train
