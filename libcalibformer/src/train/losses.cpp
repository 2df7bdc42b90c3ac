#include "calibformer/train/losses.h"

#include "calibformer/geometry/se3.h"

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
  const auto d = geometry::quaternion_multiply(
      safe_normalize(q_gt), geometry::quaternion_conjugate(safe_normalize(q_pred)));
  const auto re = d.select(-1, 0).abs();
  const auto im = d.narrow(-1, 1, 3).pow(2).sum(-1).clamp_min(1e-24).sqrt();
  return 2.0 * torch::atan2(im, re);
}

torch::Tensor point_distance_loss(const torch::Tensor& T_gt, const torch::Tensor& T_pred,
                                  const torch::Tensor& points) {
  TORCH_CHECK(T_gt.dim() == 3 && T_gt.sizes().slice(1) == torch::IntArrayRef({4, 4}) &&
                  T_pred.sizes() == T_gt.sizes(),
              "point_distance_loss: expected T_gt, T_pred [B, 4, 4], got ", T_gt.sizes(), " and ",
              T_pred.sizes());
  TORCH_CHECK(points.dim() == 3 && points.size(0) == T_gt.size(0) && points.size(2) == 3,
              "point_distance_loss: expected points [", T_gt.size(0), ", N, 3], got ",
              points.sizes());
  const auto T = geometry::se3_compose(geometry::se3_inverse(T_gt), T_pred);
  const auto diff = geometry::se3_apply(T, points) - points;
  return diff.pow(2).sum(-1).clamp_min(1e-24).sqrt().mean();
}

LossTerms calib_loss(const config::LossConfig& cfg, const torch::Tensor& t_pred,
                     const torch::Tensor& q_pred, const torch::Tensor& t_gt,
                     const torch::Tensor& q_gt, const torch::Tensor& points) {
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
  const auto T_gt = geometry::se3_from_tq(t_gt, q_gt);
  const auto T_pred = geometry::se3_from_tq(t_pred, q_pred);
  terms.points = point_distance_loss(T_gt, T_pred, points);
  terms.total = cfg.lambda_t * terms.translation + cfg.lambda_r * terms.rotation +
                cfg.lambda_p * terms.points;
  return terms;
}

}  // namespace calibformer::train
