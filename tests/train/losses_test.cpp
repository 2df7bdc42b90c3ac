#include "calibformer/train/losses.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/geometry/se3.h"
#include "calibformer/model/calib_net.h"
#include "testutil/matchers.h"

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
  const auto T_cam_lidar = geometry::se3_from_tq(torch::tensor({{0.27, -0.08, -0.12}}, kF64),
                                                 axis_quat(1.2, 0.3, -1.0, 0.2).unsqueeze(0));
  const auto T_delta = geometry::se3_from_tq(torch::tensor({{0.4, -0.3, 0.2}}, kF64),
                                             axis_quat(0.08, 1.0, 0.5, -0.3).unsqueeze(0));
  const auto T_init = geometry::se3_compose(T_delta, T_cam_lidar);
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

}  // namespace
}  // namespace calibformer::train
