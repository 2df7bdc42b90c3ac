#include "calibformer/train/losses.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/model/calib_net.h"
#include "calibformer/tensor/se3.h"

#include "testutil/tensor_matchers.h"

namespace calibformer::train {
namespace {

using testutil::IsCloseTensor;
const auto kF64 = torch::TensorOptions().dtype(torch::kFloat64);

/// Quaternion (w, x, y, z) of a rotation by `angle` about a unit axis.
torch::Tensor axis_quat(double angle, double ax, double ay, double az) {
  const double n = std::sqrt(ax * ax + ay * ay + az * az), s = std::sin(angle / 2) / n;
  return torch::tensor({std::cos(angle / 2), ax * s, ay * s, az * s}, kF64);
}

TEST(LossTest, PerfectPredictionRecoversExtrinsicExactly) {
  const auto T_cam_lidar = tensor::se3_from_tq(torch::tensor({{0.27, -0.08, -0.12}}, kF64),
                                               axis_quat(1.2, 0.3, -1.0, 0.2).unsqueeze(0));
  const auto T_delta = tensor::se3_from_tq(torch::tensor({{0.4, -0.3, 0.2}}, kF64),
                                           axis_quat(0.08, 1.0, 0.5, -0.3).unsqueeze(0));
  const auto T_init = tensor::se3_compose(T_delta, T_cam_lidar);
  const auto T_pred = T_delta;  // the network predicts the ground-truth deviation
  EXPECT_THAT(model::correct_extrinsic(T_pred, T_init), IsCloseTensor(T_cam_lidar, 0.0, 1e-12));
}

TEST(LossTest, AngularDistanceIsSignAgnosticAndCorrectForNegativeRealPart) {
  const auto q = axis_quat(0.7, 1.0, 2.0, -0.5);
  EXPECT_NEAR(quaternion_angular_distance(q, q).item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(quaternion_angular_distance(q, -q).item<double>(), 0.0, 1e-6);
  const auto id = axis_quat(0.0, 1.0, 0.0, 0.0);
  for (double angle : {0.3, 2.5, M_PI - 1e-3}) {
    SCOPED_TRACE(angle);
    const auto r = axis_quat(angle, 0.0, 1.0, 1.0);
    EXPECT_NEAR(quaternion_angular_distance(id, r).item<double>(), angle, 1e-6);
    // -r has Re < 0: the paper's arctan(||Im|| / Re) would be negative here.
    EXPECT_NEAR(quaternion_angular_distance(id, -r).item<double>(), angle, 1e-6);
  }
  // A rotation by 3*pi/2 is one by pi/2 the other way.
  EXPECT_NEAR(quaternion_angular_distance(id, axis_quat(1.5 * M_PI, 1, 0, 0)).item<double>(),
              M_PI / 2, 1e-6);
  // Unnormalised inputs are normalised first.
  EXPECT_NEAR(quaternion_angular_distance(3.0 * id, 0.5 * axis_quat(0.3, 0, 0, 1)).item<double>(),
              0.3, 1e-6);
}

TEST(LossTest, AngularDistanceHasFiniteGradientAtZero) {
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    const auto q_gt = torch::tensor({{1.0, 0.0, 0.0, 0.0}}, torch::TensorOptions().dtype(dtype));
    const auto q_pred = q_gt.clone().requires_grad_();
    quaternion_angular_distance(q_gt, q_pred).sum().backward();
    EXPECT_TRUE(torch::isfinite(q_pred.grad()).all().item<bool>()) << q_pred.grad();
  }
}

TEST(LossTest, PointDistanceIsTranslationForPureTranslationError) {
  const auto I = torch::eye(4, kF64).unsqueeze(0);
  auto T_pred = I.clone();
  T_pred[0][0][3] = 0.1;
  T_pred[0][2][3] = -0.2;
  const auto points = torch::randn({1, 50, 3}, kF64) * 10;
  EXPECT_NEAR(point_distance_loss(I, T_pred, points).item<double>(), std::sqrt(0.05), 1e-9);
  EXPECT_NEAR(point_distance_loss(T_pred, T_pred, points).item<double>(), 0.0, 1e-9);
}

TEST(LossTest, TotalIsWeightedSumOfTerms) {
  config::LossConfig cfg;
  const auto t_pred = torch::tensor({{0.1, 0.2, -0.3}, {2.0, 0.0, 0.0}}, kF64);
  const auto t_gt = torch::zeros({2, 3}, kF64);
  const auto q_gt = torch::stack({axis_quat(0.1, 1, 0, 0), axis_quat(0.0, 1, 0, 0)});
  const auto q_pred = torch::stack({axis_quat(0.0, 1, 0, 0), axis_quat(0.2, 0, 1, 0)});
  const auto points = torch::randn({2, 32, 3}, kF64);
  const auto terms = calib_loss(cfg, t_pred, q_pred, t_gt, q_gt, points);
  // SmoothL1 (beta 1) by hand: 0.5 * (0.01 + 0.04 + 0.09) and 2 - 0.5, over 6 elements.
  EXPECT_NEAR(terms.translation.item<double>(), (0.5 * 0.14 + 1.5) / 6, 1e-12);
  EXPECT_NEAR(terms.rotation.item<double>(), 0.15, 1e-9);
  EXPECT_NEAR(terms.total.item<double>(),
              2.0 * terms.translation.item<double>() + terms.rotation.item<double>() +
                  0.5 * terms.points.item<double>(),
              1e-12);
  EXPECT_THROW(calib_loss(cfg, t_pred, q_pred.narrow(1, 0, 3), t_gt, q_gt, points), c10::Error);
}

/// A flow map [1, 3, H, W] with one flow (fx, fy) in cell (y, x) and nothing elsewhere.
torch::Tensor one_flow(int64_t H, int64_t W, int64_t y, int64_t x, double fx, double fy) {
  auto flow = torch::zeros({1, 3, H, W});
  flow[0][0][y][x] = fx;
  flow[0][1][y][x] = fy;
  flow[0][2][y][x] = 3;  // three points
  return flow;
}

TEST(MatchLossTest, BilinearCrossEntropyByHand) {
  const int64_t d = 2, D = 5, heads = 2, H = 3, W = 4;
  torch::manual_seed(5);
  const auto corr = torch::randn({1, heads * D * D, H, W});
  // flow (0.5, -0.25) in cell (1, 2): bins bx = 2.5, by = 1.75 -> corners (1, 2), (1, 3), (2, 2),
  // (2, 3) (row by, column bx) with weights 0.25*0.5, 0.25*0.5, 0.75*0.5, 0.75*0.5.
  const auto flow = one_flow(H, W, 1, 2, 0.5, -0.25);
  const auto logp = torch::log_softmax(corr.view({heads, D * D, H, W}), 1);
  double expected = 0;
  for (int64_t h = 0; h < heads; ++h) {
    const auto lp = [&](int64_t by, int64_t bx) {
      return logp[h][by * D + bx][1][2].item<double>();
    };
    expected -= (0.125 * lp(1, 2) + 0.125 * lp(1, 3) + 0.375 * lp(2, 2) + 0.375 * lp(2, 3)) / heads;
  }
  EXPECT_NEAR(correlation_match_loss(corr, heads, d, flow).item<double>(), expected, 1e-5);
  // A flow on the window's edge (+2 = bin 4) puts all its weight on the last bin.
  const auto edge = one_flow(H, W, 0, 0, 2.0, -2.0);
  double expected_edge = 0;
  for (int64_t h = 0; h < heads; ++h)
    expected_edge -= logp[h][0 * D + 4][0][0].item<double>() / heads;
  EXPECT_NEAR(correlation_match_loss(corr, heads, d, edge).item<double>(), expected_edge, 1e-5);
}

TEST(MatchLossTest, IgnoresCellsWithoutFlowOrOutsideTheWindow) {
  const int64_t d = 2, D = 5, H = 3, W = 4;
  torch::manual_seed(6);
  const auto corr = torch::randn({1, D * D, H, W}, torch::requires_grad());
  auto flow = one_flow(H, W, 1, 1, 1.0, 0.0);
  const double alone = correlation_match_loss(corr, 1, d, flow).item<double>();
  flow[0][0][2][3] = 2.5;  // outside the window: ignored
  flow[0][2][2][3] = 1;
  EXPECT_NEAR(correlation_match_loss(corr, 1, d, flow).item<double>(), alone, 1e-6);
  // Uniform logits: the cross-entropy of any distribution is log(D^2).
  EXPECT_NEAR(correlation_match_loss(torch::zeros({1, D * D, H, W}), 1, d, flow).item<double>(),
              std::log(25.0), 1e-5);
  // No flow at all: 0 with a zero gradient, never NaN.
  const auto none = correlation_match_loss(corr, 1, d, torch::zeros({1, 3, H, W}));
  none.backward();
  EXPECT_EQ(none.item<double>(), 0.0);
  EXPECT_EQ(corr.grad().abs().sum().item<double>(), 0.0);
  EXPECT_THROW(correlation_match_loss(corr, 2, d, flow), c10::Error);  // 25 channels != 2 heads
}

TEST(MatchLossTest, RewardsTheDisplacementTheCorrelationMeasures) {
  // The sign convention shared by the correlation and the flow: LiDAR cell (y, x) whose feature
  // equals the camera's at (y + 1, x - 2) has flow (-2, +1) and a low loss; the opposite sign a
  // high one.
  const int64_t d = 3, H = 12, W = 14;
  torch::manual_seed(7);
  const auto cam = torch::randn({1, 64, H, W}) * 2;
  const auto lidar = torch::roll(cam, {-1, 2}, {2, 3});  // lidar(y, x) = cam(y + 1, x - 2)
  const auto corr = model::windowed_correlation(lidar, cam, 1, d);
  auto flow = torch::zeros({1, 3, H, W});
  flow.narrow(2, 1, H - 2).narrow(3, 2, W - 4)[0][0].fill_(-2.0);
  flow.narrow(2, 1, H - 2).narrow(3, 2, W - 4)[0][1].fill_(1.0);
  flow.narrow(2, 1, H - 2).narrow(3, 2, W - 4)[0][2].fill_(1.0);
  auto wrong = flow.clone();
  wrong.narrow(1, 0, 2).neg_();
  const double right_loss = correlation_match_loss(corr, 1, d, flow).item<double>();
  EXPECT_LT(right_loss, 0.05);
  EXPECT_GT(correlation_match_loss(corr, 1, d, wrong).item<double>(), 10 * right_loss + 1.0);
}

}  // namespace
}  // namespace calibformer::train
