#include "calibformer/geometry/pose_error.h"

#include <cmath>

#include <gtest/gtest.h>

#include "calibformer/core/units.h"

namespace calibformer::geometry {
namespace {

Pose kitti_like_gt() {
  // A LiDAR->camera mount: camera z forward = LiDAR x, plus a few degrees and centimetres.
  Eigen::Matrix3d axes;
  axes << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return pose_from_rt(rotation_from_euler({0.02, -0.01, 0.03}) * axes, {0.06, -0.08, -0.27});
}
}  // namespace

TEST(PoseErrorTest, ResidualSideAndEulerOrderArePinned) {
  // E = T_est * T_gt^-1 is exactly the applied left deviation: 7 deg roll, -9 deg yaw, and a
  // translation in the camera frame. With T_gt^-1 * T_est the numbers would differ.
  const Pose gt = kitti_like_gt();
  const Pose delta =
      pose_from_rt(rotation_from_euler({7 * kDegToRad, 0, -9 * kDegToRad}), {0.03, -0.02, 0.05});
  const PoseError err = pose_error(delta * gt, gt);
  EXPECT_NEAR(err.translation_cm.x(), 3.0, 1e-9);
  EXPECT_NEAR(err.translation_cm.y(), 2.0, 1e-9);
  EXPECT_NEAR(err.translation_cm.z(), 5.0, 1e-9);
  EXPECT_NEAR(err.rotation_deg.x(), 7.0, 1e-9);
  EXPECT_NEAR(err.rotation_deg.y(), 0.0, 1e-9);
  EXPECT_NEAR(err.rotation_deg.z(), 9.0, 1e-9);
  EXPECT_NEAR(err.translation_l2_cm, std::sqrt(9.0 + 4.0 + 25.0), 1e-9);
  // Geodesic angle of Rz(-9) Rx(7), by hand: cos(theta) = (trace - 1) / 2.
  const double cx = std::cos(7 * kDegToRad), cz = std::cos(9 * kDegToRad);
  const double trace = cz + cz * cx + cx;
  EXPECT_NEAR(err.geodesic_deg, std::acos((trace - 1) / 2) / kDegToRad, 1e-9);
  // The other side gives other translations: the test would catch a swapped residual.
  const Pose wrong = gt.inverse() * (delta * gt);
  EXPECT_GT((wrong.translation().cwiseAbs() * 100 - err.translation_cm).norm(), 1.0);
}

TEST(PoseErrorTest, PaperMeanIsMeanOfAxisMeans) {
  const Pose gt = kitti_like_gt();
  const Pose d1 = pose_from_rt(rotation_from_euler({5 * kDegToRad, 6 * kDegToRad, -8 * kDegToRad}),
                               {0.01, 0, 0});
  const Pose d2 =
      pose_from_rt(rotation_from_euler({-1 * kDegToRad, 0, 2 * kDegToRad}), {0, -0.04, 0.02});
  const ErrorSummary s = summarize_errors({pose_error(d1 * gt, gt), pose_error(d2 * gt, gt)});
  EXPECT_EQ(s.frames, 2u);
  EXPECT_NEAR(s.translation_cm.x(), 0.5, 1e-9);
  EXPECT_NEAR(s.translation_cm.y(), 2.0, 1e-9);
  EXPECT_NEAR(s.translation_cm.z(), 1.0, 1e-9);
  EXPECT_NEAR(s.translation_mean_cm, 3.5 / 3, 1e-9);
  EXPECT_NEAR(s.rotation_deg.x(), 3.0, 1e-9);
  EXPECT_NEAR(s.rotation_deg.y(), 3.0, 1e-9);
  EXPECT_NEAR(s.rotation_deg.z(), 5.0, 1e-9);
  EXPECT_NEAR(s.rotation_mean_deg, 11.0 / 3, 1e-9);
  EXPECT_NEAR(s.translation_l2_median_cm, (1.0 + std::sqrt(20.0)) / 2, 1e-9);
}

TEST(PoseErrorTest, SuccessRateAndEmptyInput) {
  const Pose gt = kitti_like_gt();
  std::vector<PoseError> errs;
  errs.push_back(pose_error(gt, gt));
  errs.push_back(pose_error(pose_from_rt(Eigen::Matrix3d::Identity(), {0.03, 0, 0}) * gt, gt));
  EXPECT_DOUBLE_EQ(success_rate(errs, 1.0, 0.1), 0.5);
  EXPECT_DOUBLE_EQ(success_rate(errs, 5.0, 0.5), 1.0);
  EXPECT_EQ(summarize_errors({}).frames, 0u);
}

}  // namespace calibformer::geometry
