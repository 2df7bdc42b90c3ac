#include "calibformer/geometry/lidar_image.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/geometry/input_geometry.h"
#include "calibformer/tensor/lidar_image.h"

#include "testutil/tensor_matchers.h"

namespace calibformer::tensor {
using namespace calibformer::geometry;  // NOLINT(google-build-using-namespace): the tests name both
namespace {
using testutil::IsCloseTensor;

LidarImageSpec small_spec() {
  Eigen::Matrix3d K;
  K << 100, 0, 31.5, 0, 100, 23.5, 0, 0, 1;
  return full_image_spec(K, 64, 48, 80.0);
}

/// Camera looking along LiDAR x: camera x = -lidar y, camera y = -lidar z, camera z = lidar x.
Pose lidar_to_camera() {
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return pose_from_rt(r, {0.0, 0.0, 0.0});
}

torch::Tensor run(const std::vector<float>& pts, const LidarImageSpec& spec) {
  const auto t = torch::from_blob(const_cast<float*>(pts.data()),
                                  {static_cast<int64_t>(pts.size() / 4), 4}, torch::kFloat32)
                     .clone();
  return project_lidar_image(t, lidar_to_camera(), spec);
}
}  // namespace

TEST(LidarImageTest, HandComputedPixelDepthAndIntensity) {
  // LiDAR (10, -1, 0.5) -> camera (1, -0.5, 10) -> u = 100 * 0.1 + 31.5 = 41.5 -> pixel 42
  // (centre-at-integer convention: floor(u + 0.5)); v = 100 * -0.05 + 23.5 = 18.5 -> 19.
  const auto img = run({10.0f, -1.0f, 0.5f, 0.7f}, small_spec());
  ASSERT_EQ(img.sizes(), (std::vector<int64_t>{2, 48, 64}));
  EXPECT_FLOAT_EQ(img[0][19][42].item<float>(), 10.0f / 80.0f);
  EXPECT_FLOAT_EQ(img[1][19][42].item<float>(), 0.7f);
  EXPECT_EQ((img[0] > 0).sum().item<int64_t>(), 1);
}

TEST(LidarImageTest, ZBufferKeepsNearestInBothOrders) {
  // Both points on pixel (42, 19): (10, -1, 0.5) and its double (20, -2, 1).
  const std::vector<float> near = {10.0f, -1.0f, 0.5f, 0.2f}, far = {20.0f, -2.0f, 1.0f, 0.9f};
  std::vector<float> a = near, b = far;
  a.insert(a.end(), far.begin(), far.end());
  b.insert(b.end(), near.begin(), near.end());
  for (const auto& pts : {a, b}) {
    const auto img = run(pts, small_spec());
    EXPECT_FLOAT_EQ(img[0][19][42].item<float>(), 10.0f / 80.0f);
    EXPECT_FLOAT_EQ(img[1][19][42].item<float>(), 0.2f);
    const auto tensor_img = project_lidar_image_tensor(
        torch::from_blob(const_cast<float*>(pts.data()), {2, 4}, torch::kFloat32).clone(),
        lidar_to_camera(), small_spec());
    EXPECT_TRUE(torch::equal(img, tensor_img));
  }
}

TEST(LidarImageTest, DropsNanInfBehindAndFarPoints) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> pts = {
      nan,    -1.0f, 0.5f,  1.0f,  // NaN x
      10.0f,  nan,   0.5f,  1.0f,  // NaN y
      inf,    -1.0f, 0.5f,  1.0f,  // Inf x
      10.0f,  -inf,  0.5f,  1.0f,  // -Inf y
      -10.0f, 1.0f,  -0.5f, 1.0f,  // behind the camera (projects inside if not dropped)
      0.0f,   0.0f,  0.0f,  1.0f,  // depth exactly 0
      90.0f,  -9.0f, 4.5f,  1.0f,  // beyond max depth (80 m), same pixel direction
  };
  const auto img = run(pts, small_spec());
  EXPECT_EQ(img.abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(count_points_in_image(pts.data(), 7, lidar_to_camera(), small_spec()), 0);
  const auto t = torch::from_blob(const_cast<float*>(pts.data()), {7, 4}, torch::kFloat32).clone();
  EXPECT_EQ(
      project_lidar_image_tensor(t, lidar_to_camera(), small_spec()).abs().sum().item<float>(),
      0.0f);
}

TEST(LidarImageTest, BorderPixelsFollowTheCentreConvention) {
  LidarImageSpec spec = small_spec();
  // Camera x / z = (u - 31.5) / 100. u = -0.49 -> pixel 0 (kept); u = -0.51 -> dropped;
  // u = 63.49 -> pixel 63 (kept); u = 63.51 -> dropped.
  const auto lidar_y = [](double u) { return static_cast<float>(-(u - 31.5) / 100.0 * 10.0); };
  const std::vector<float> pts = {10, lidar_y(-0.49), 0, 1, 10, lidar_y(-0.51), 0, 1,
                                  10, lidar_y(63.49), 0, 1, 10, lidar_y(63.51), 0, 1};
  EXPECT_EQ(count_points_in_image(pts.data(), 4, lidar_to_camera(), spec), 2);
  const auto img = run(pts, spec);
  EXPECT_GT(img[0][24][0].item<float>(), 0.0f);
  EXPECT_GT(img[0][24][63].item<float>(), 0.0f);
  // The naive rectangle rule keeps u in [0, 64): only u = 63.49 and 63.51.
  EXPECT_EQ(count_points_in_rectangle(pts.data(), 4, lidar_to_camera(), spec), 2);
  const std::vector<float> inside = {10, lidar_y(0.2), 0, 1};
  EXPECT_EQ(count_points_in_rectangle(inside.data(), 1, lidar_to_camera(), spec), 1);
  // A valid region narrower than the image (padding) drops points beyond it.
  spec.valid_width = 40.0;
  EXPECT_EQ(count_points_in_image(pts.data(), 4, lidar_to_camera(), spec), 1);
}

TEST(LidarImageTest, TensorPathEqualsCpuLoopOnRandomCloudWithCollisions) {
  torch::manual_seed(0);
  auto pts = torch::rand({50000, 4});
  pts.select(1, 0).mul_(60).add_(-5);   // x in [-5, 55): some behind
  pts.select(1, 1).mul_(40).add_(-20);  // y
  pts.select(1, 2).mul_(6).add_(-3);    // z
  // Exact duplicates (same depth, same pixel) test the tie rule: the earlier point wins.
  pts.narrow(0, 1000, 100).copy_(pts.narrow(0, 0, 100));
  pts.narrow(0, 1000, 100).select(1, 3).fill_(0.123f);
  const auto spec = small_spec();
  const auto cpu = project_lidar_image(pts, lidar_to_camera(), spec);
  const auto tensor = project_lidar_image_tensor(pts, lidar_to_camera(), spec);
  EXPECT_THAT(tensor, IsCloseTensor(cpu, 0.0, 1e-7));
  EXPECT_GT((cpu[0] > 0).sum().item<int64_t>(), 1000);
}

TEST(CalibrationFlowTest, HandComputedFlowOfAPureTranslation) {
  // K f = 100, c = (31.5, 23.5), 64x48, stride 8 -> an 8x6 grid. T_init = dT * T_gt with
  // dT = +0.5 m along camera x: under T_init a point at depth z sits 100 * 0.5 / z px further
  // right, so its flow (T_gt minus T_init) is -50 / z px = -6.25 / z cells in x and 0 in y.
  const Pose T_gt = lidar_to_camera();
  const Pose dT = pose_from_rt(Eigen::Matrix3d::Identity(), {0.5, 0.0, 0.0});
  const Pose T_init = dT * T_gt;
  // LiDAR (x, y, z) -> camera (-y, -z, x); shifted pixel = projection + 0.5, cell = floor(/ 8).
  const std::vector<float> pts = {
      10.0f, 0.0f,
      0.0f,  0.1f,  // init u + 0.5 = 37, v + 0.5 = 24: cell (4, 3); flow (32 - 37) / 8
      10.0f, -0.05f,
      0.0f,  0.1f,  // init 37.5, true 32.5: same cell, same flow -0.625
      5.0f,  0.0f,
      0.0f,  0.1f,  // init 42: cell (5, 3); flow (32 - 42) / 8 = -1.25
      -5.0f, 0.0f,
      0.0f,  0.1f,  // behind the camera: dropped
      NAN,   0.0f,
      0.0f,  0.1f,  // NaN: dropped
      10.0f, -30.0f,
      0.0f,  0.1f};  // outside the image under T_init: dropped
  const auto t = torch::from_blob(const_cast<float*>(pts.data()), {6, 4}, torch::kFloat32).clone();
  const auto flow = calibration_flow(t, T_init, T_gt, small_spec(), 8);
  ASSERT_EQ(flow.sizes(), torch::IntArrayRef({3, 6, 8}));
  EXPECT_FLOAT_EQ(flow[2][3][4].item<float>(), 2.0f);
  EXPECT_NEAR(flow[0][3][4].item<float>(), -0.625f, 1e-6);
  EXPECT_NEAR(flow[1][3][4].item<float>(), 0.0f, 1e-6);
  EXPECT_FLOAT_EQ(flow[2][3][5].item<float>(), 1.0f);
  EXPECT_NEAR(flow[0][3][5].item<float>(), -1.25f, 1e-6);
  EXPECT_FLOAT_EQ(flow[2].sum().item<float>(), 3.0f);  // nothing else counted
  EXPECT_FLOAT_EQ(flow[0].abs().sum().item<float>(), 0.625f + 1.25f);
}

TEST(CalibrationFlowTest, ZeroDeviationGivesZeroFlowWhereverPointsLand) {
  torch::manual_seed(3);
  auto pts = torch::rand({500, 4}, torch::kFloat32);
  pts.select(1, 0).mul_(20).add_(2);  // depth 2..22 m
  pts.select(1, 1).sub_(0.5).mul_(8);
  pts.select(1, 2).sub_(0.5).mul_(6);
  const auto flow = calibration_flow(pts, lidar_to_camera(), lidar_to_camera(), small_spec(), 4);
  EXPECT_GT(flow[2].sum().item<float>(), 100.0f);
  EXPECT_EQ(flow[2].sum().item<float>(),
            static_cast<float>(count_points_in_image(pts.data_ptr<float>(), 500, lidar_to_camera(),
                                                     small_spec())));
  EXPECT_LT(flow.narrow(0, 0, 2).abs().max().item<float>(), 1e-6f);
}

TEST(InputGeometryTest, ScaleIntrinsicsUsesPixelCentres) {
  Eigen::Matrix3d K;
  K << 721.5377, 0, 609.5593, 0, 721.5377, 172.854, 0, 0, 1;
  const Eigen::Matrix3d k2 = scale_intrinsics(K, 0.4, 2.0 / 3.0);
  EXPECT_NEAR(k2(0, 0), 0.4 * 721.5377, 1e-12);
  EXPECT_NEAR(k2(0, 2), 0.4 * (609.5593 + 0.5) - 0.5, 1e-12);
  EXPECT_NEAR(k2(1, 2), 2.0 / 3.0 * (172.854 + 0.5) - 0.5, 1e-12);
  // The image's outer edge -0.5 maps to -0.5, and W - 0.5 to s W - 0.5.
  InputGeometry g;
  const auto spec = network_lidar_spec(g, K, 1242, 375);
  EXPECT_EQ(spec.width, 512);
  EXPECT_EQ(spec.height, 256);
  EXPECT_NEAR(spec.valid_width, 1242 * 0.4, 1e-12);
  EXPECT_NEAR(spec.valid_height, 375 * 256.0 / 384.0, 1e-12);
  EXPECT_THROW(network_lidar_spec(g, K, 1300, 375), std::exception);
}

}  // namespace calibformer::tensor
