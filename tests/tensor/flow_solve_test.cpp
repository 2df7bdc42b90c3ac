#include "calibformer/tensor/flow_solve.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/units.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/tensor/lidar_image.h"

namespace calibformer::tensor {
using namespace calibformer::geometry;  // NOLINT(google-build-using-namespace): the tests name both
namespace {
constexpr int64_t kStride = 8;

/// A 256 x 128 network image (KITTI focal length scaled by 0.2).
LidarImageSpec net_spec() {
  LidarImageSpec spec;
  spec.K << 144.3, 0, 121.8, 0, 144.3, 34.5, 0, 0, 1;
  spec.width = 256;
  spec.height = 128;
  spec.valid_width = 248.2;
  spec.valid_height = 75.2;
  spec.max_depth_m = 80.0;
  return spec;
}

/// KITTI-like mount: camera z = LiDAR x, camera x = -LiDAR y, camera y = -LiDAR z.
Pose true_mount() {
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return pose_from_rt(r, {0.02, -0.07, -0.27});
}

Pose deviation(double rx_deg, double ry_deg, double rz_deg, const Eigen::Vector3d& t) {
  return pose_from_rt(
      rotation_from_euler({rx_deg * kDegToRad, ry_deg * kDegToRad, rz_deg * kDegToRad}), t);
}

/// Points of a street-like scene in front of the camera: a ground plane 1.7 m down and boxes at
/// 4-40 m, in the LiDAR frame of `true_mount()`.
torch::Tensor scene_points() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<float> data;
  const Pose lidar_from_camera = true_mount().inverse();
  for (int i = 0; i < 6000; ++i) {
    const double z = 4.0 + 36.0 * u01(rng);
    const double x = (u01(rng) - 0.5) * 1.6 * z;
    // Half on the ground, half on objects of varying height.
    const double y = i % 2 == 0 ? 1.7 : 1.7 - 4.0 * u01(rng);
    const Eigen::Vector3d p = lidar_from_camera * Eigen::Vector3d(x, y, z);
    data.insert(data.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                             static_cast<float>(p.z()), 0.5f});
  }
  return torch::from_blob(data.data(), {static_cast<int64_t>(data.size() / 4), 4}, torch::kFloat32)
      .clone();
}

struct Problem {
  torch::Tensor points, flow, weight;
  Pose T_init;
};

Problem make_problem(const Pose& dT) {
  Problem p;
  p.points = scene_points();
  p.T_init = dT * true_mount();
  const auto truth = calibration_flow(p.points, p.T_init, true_mount(), net_spec(), kStride);
  p.flow = truth.slice(0, 0, 2).clone();
  p.weight = (truth[2] > 0).to(torch::kFloat32);
  return p;
}
}  // namespace

TEST(FlowSolveTest, RecoversTheCalibrationFromItsOwnFlow) {
  const Pose dT = deviation(3.0, -4.0, 2.5, {0.3, -0.2, 0.4});
  const auto p = make_problem(dT);
  const auto r = solve_correction_from_flow(p.points, p.T_init, net_spec(), kStride, p.flow,
                                            p.weight, Pose::Identity(), {});
  EXPECT_GT(r.cells, 50);
  const auto e = pose_error(r.T_corr * p.T_init, true_mount());
  EXPECT_LT(e.translation_l2_cm, 1e-3);
  EXPECT_LT(e.geodesic_deg, 1e-4);
  EXPECT_LT(r.rms_cells, 1e-6);
}

TEST(FlowSolveTest, TranslationOnlyKeepsTheInitialRotation) {
  const Pose dT = deviation(2.0, 1.0, -3.0, {-0.25, 0.1, 0.45});
  const auto p = make_problem(dT);
  // The initial guess has the right rotation and no translation correction.
  Pose initial = dT.inverse();
  initial.translation().setZero();
  FlowSolveOptions o;
  o.solve_rotation = false;
  const auto r = solve_correction_from_flow(p.points, p.T_init, net_spec(), kStride, p.flow,
                                            p.weight, initial, o);
  EXPECT_TRUE(r.T_corr.linear().isApprox(initial.linear(), 1e-15));
  const auto e = pose_error(r.T_corr * p.T_init, true_mount());
  EXPECT_LT(e.translation_l2_cm, 1e-3);
}

TEST(FlowSolveTest, HuberWeightsBoundTheEffectOfWrongCells) {
  const Pose dT = deviation(-2.0, 3.0, 1.0, {0.2, 0.15, -0.3});
  auto p = make_problem(dT);
  // Every 10th cell with points gets a flow 3 cells off.
  const auto idx = p.weight.flatten().nonzero().squeeze(1);
  auto fx = p.flow[0].flatten();
  for (int64_t i = 0; i < idx.size(0); i += 10) fx[idx[i].item<int64_t>()] += 3.0;
  FlowSolveOptions robust, plain;
  plain.huber_cells = 1e6;
  const auto e_robust =
      pose_error(solve_correction_from_flow(p.points, p.T_init, net_spec(), kStride, p.flow,
                                            p.weight, Pose::Identity(), robust)
                         .T_corr *
                     p.T_init,
                 true_mount());
  const auto e_plain =
      pose_error(solve_correction_from_flow(p.points, p.T_init, net_spec(), kStride, p.flow,
                                            p.weight, Pose::Identity(), plain)
                         .T_corr *
                     p.T_init,
                 true_mount());
  EXPECT_LT(e_robust.translation_l2_cm, 0.5 * e_plain.translation_l2_cm);
  EXPECT_LT(e_robust.geodesic_deg, 0.5 * e_plain.geodesic_deg);
  EXPECT_GT(e_plain.geodesic_deg, 0.1);  // the outliers matter without the robust weights
}

TEST(FlowSolveTest, FewerThanThreeWeightedCellsKeepTheInitialGuess) {
  const auto p = make_problem(deviation(1.0, 1.0, 1.0, {0.1, 0.1, 0.1}));
  auto weight = torch::zeros_like(p.weight);
  const auto idx = p.weight.flatten().nonzero().squeeze(1);
  weight.flatten()[idx[0].item<int64_t>()] = 1.0;
  weight.flatten()[idx[1].item<int64_t>()] = 1.0;
  const Pose initial = deviation(0.5, 0, 0, {0.05, 0, 0});
  const auto r = solve_correction_from_flow(p.points, p.T_init, net_spec(), kStride, p.flow, weight,
                                            initial, {});
  EXPECT_EQ(r.cells, 2);
  EXPECT_TRUE(r.T_corr.isApprox(initial, 1e-15));
}

TEST(FlowSolveTest, BadOptionsAndShapesAreErrors) {
  const auto p = make_problem(Pose::Identity());
  FlowSolveOptions o;
  o.iterations = 0;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.huber_cells = 0.0;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.damping = std::nan("");
  EXPECT_THROW(o.validate(), ConfigError);
  EXPECT_THROW(solve_correction_from_flow(p.points, p.T_init, net_spec(), kStride,
                                          p.flow.slice(1, 0, 3), p.weight, Pose::Identity(), {}),
               c10::Error);
  EXPECT_THROW(solve_correction_from_flow(p.points.slice(1, 0, 3), p.T_init, net_spec(), kStride,
                                          p.flow, p.weight, Pose::Identity(), {}),
               c10::Error);
}

}  // namespace calibformer::tensor
