// Data tests on real KITTI files (../shared/realdata, never copied into the repository) and on
// the odometry fixture made from them by scripts/make_odometry_calib_fixture.py.
#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"

#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using testutil::IsNearPose;

std::filesystem::path raw_folder() { return testutil::realdata("kitti_raw_2011_09_26_000000"); }
std::filesystem::path object_000001() {
  return testutil::realdata("kitti_object_000001") / "000001.txt";
}
std::filesystem::path odometry_fixture() {
  return testutil::source_dir() / "tests/fixtures/kitti_odometry_2011_09_26/calib.txt";
}

/// LiDAR points in front of the camera (x forward, y left, z up), homogeneous.
std::vector<Eigen::Vector4d> lidar_points() {
  return {{5, 0, 0, 1}, {10, 2, -1, 1}, {20, -5, 0.5, 1}, {40, 8, 2, 1}, {7.5, -1, -1.5, 1}};
}

Eigen::Vector2d dehomogenise(const Eigen::Vector3d& p) { return p.head<2>() / p.z(); }

TEST(KittiRealDataTest, OdometryObjectAndRawReadersAgree) {
  const auto raw = io::read_kitti_raw_calib(raw_folder());
  const std::vector<std::filesystem::path> files = {
      odometry_fixture(), object_000001(), raw_folder() / "calib_kitti_object_format_derived.txt",
      raw_folder() / "calib_cam_to_cam.txt", raw_folder()};
  for (const auto& path : files) {
    SCOPED_TRACE(path.string());
    const auto calib = io::read_kitti_calib(path);
    EXPECT_LT((calib.K - raw.K).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_THAT(calib.T_cam_lidar, IsNearPose(raw.T_cam_lidar, 1e-9));
  }
  EXPECT_EQ(io::read_kitti_calib(odometry_fixture()).format, io::CalibFormat::kOdometry);
  EXPECT_EQ(io::read_kitti_calib(object_000001()).format, io::CalibFormat::kObject);
  EXPECT_EQ(io::read_kitti_calib(raw_folder()).format, io::CalibFormat::kRaw);
}

TEST(KittiRealDataTest, ProjectionMatchesP2R0RectTr) {
  for (const auto& path : {odometry_fixture(), object_000001(), raw_folder()}) {
    SCOPED_TRACE(path.string());
    const auto calib = io::read_kitti_calib(path);
    Eigen::Matrix4d rect = Eigen::Matrix4d::Identity();
    rect.topLeftCorner<3, 3>() = calib.R0_rect;
    for (const auto& x : lidar_points()) {
      const Eigen::Vector3d cam = (calib.T_cam_lidar * x).head<3>();
      ASSERT_GT(cam.z(), 1.0);
      const Eigen::Vector2d ours = dehomogenise(calib.K * cam);
      const Eigen::Vector2d kitti =
          dehomogenise(calib.P[2] * rect * calib.Tr_velo_to_cam.matrix() * x);
      EXPECT_LT((ours - kitti).cwiseAbs().maxCoeff(), 1e-6);
    }
  }
}

TEST(KittiRealDataTest, ProjectionMatchesDevkitWithFileMatrices) {
  // 000001.txt as printed (7 digits, orthonormal only to ~1e-7): the KITTI devkit projection.
  io::Matrix34d p2, tr;
  p2 << 7.215377e+02, 0, 6.095593e+02, 4.485728e+01, 0, 7.215377e+02, 1.728540e+02, 2.163791e-01, 0,
      0, 1, 2.745884e-03;
  tr << 7.533745e-03, -9.999714e-01, -6.166020e-04, -4.069766e-03, 1.480249e-02, 7.280733e-04,
      -9.998902e-01, -7.631618e-02, 9.998621e-01, 7.523790e-03, 1.480755e-02, -2.717806e-01;
  Eigen::Matrix4d rect = Eigen::Matrix4d::Identity(), tr4 = Eigen::Matrix4d::Identity();
  rect.topLeftCorner<3, 3>() << 9.999239e-01, 9.837760e-03, -7.445048e-03, -9.869795e-03,
      9.999421e-01, -4.278459e-03, 7.402527e-03, 4.351614e-03, 9.999631e-01;
  tr4.topRows<3>() = tr;
  const auto calib = io::read_kitti_calib(object_000001());
  for (const auto& x : lidar_points()) {
    const Eigen::Vector2d ours = dehomogenise(calib.K * (calib.T_cam_lidar * x).head<3>());
    const Eigen::Vector2d devkit = dehomogenise(p2 * rect * tr4 * x);
    // Re-orthonormalising the 7-digit rotations moves a pixel by well under 1e-3 px.
    EXPECT_LT((ours - devkit).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(KittiRealDataTest, BaselineIsKInverseTimesP2Column3) {
  const auto calib = io::read_kitti_raw_calib(raw_folder());
  geometry::Pose rect = geometry::Pose::Identity();
  rect.linear() = calib.R0_rect;
  const Eigen::Vector3d baseline =
      (calib.T_cam_lidar * (rect * calib.Tr_velo_to_cam).inverse()).translation();
  // K^-1 (44.85728, 0.2163791, 0.002745884) for fx = 721.5377, cx = 609.5593, cy = 172.854.
  const Eigen::Vector3d expected((44.85728 - 609.5593 * 2.745884e-3) / 721.5377,
                                 (0.2163791 - 172.854 * 2.745884e-3) / 721.5377, 2.745884e-3);
  EXPECT_LT((baseline - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((baseline - Eigen::Vector3d(0.0599, -0.0004, 0.0027)).cwiseAbs().maxCoeff(), 1e-4);
  // The naive P2[0, 3] / fx = 0.0622 m is 2.3 mm off.
  EXPECT_GT(std::abs(44.85728 / 721.5377 - baseline.x()), 2e-3);
}

TEST(KittiRealDataTest, WritersRoundTripThroughReaders) {
  const auto calib = io::read_kitti_raw_calib(raw_folder());
  for (const std::string format : {"odometry", "object"}) {
    SCOPED_TRACE(format);
    const auto path = testutil::temp_dir() / (format + ".txt");
    io::write_calib(path, calib, format);
    const auto read = io::read_kitti_calib(path);
    EXPECT_LT((read.K - calib.K).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_THAT(read.T_cam_lidar, IsNearPose(calib.T_cam_lidar, 1e-9));
  }
  const auto json = testutil::temp_dir() / "calib.json";
  io::write_calib(json, calib, "json");
  EXPECT_THAT(io::read_pose_json(json), IsNearPose(calib.T_cam_lidar, 1e-9));
}

TEST(KittiRealDataTest, ReadsVelodyneScanAndItProjectsIntoTheImage) {
  const auto points =
      io::read_velodyne_bin(testutil::realdata("kitti_object_000001") / "000001.bin");
  ASSERT_EQ(points.size(), 120268);
  const auto calib = io::read_kitti_calib(object_000001());
  const auto size = io::read_png_size(testutil::realdata("kitti_object_000001") / "000001.png");
  const float* acc = points.data();
  int64_t in_image = 0;
  for (int64_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d cam =
        calib.T_cam_lidar * Eigen::Vector3d(acc[4 * i], acc[4 * i + 1], acc[4 * i + 2]);
    if (cam.z() < 0.5) continue;
    const Eigen::Vector2d uv = dehomogenise(calib.K * cam);
    in_image += uv.x() >= 0 && uv.y() >= 0 && uv.x() < size.width && uv.y() < size.height;
  }
  // A 64-beam scan puts roughly a sixth of its points into the front camera's field of view.
  EXPECT_GT(in_image, 10000);
  EXPECT_LT(in_image, 40000);
}

TEST(KittiRealDataTest, ReadsImageAndPngSizeAgrees) {
  const auto path = testutil::realdata("kitti_object_000001") / "000001.png";
  const cv::Mat rgb = io::read_image_rgb(path);
  EXPECT_EQ(rgb.type(), CV_8UC3);
  EXPECT_EQ(rgb.size(), cv::Size(1242, 375));
  EXPECT_EQ(io::read_png_size(path), rgb.size());
}

}  // namespace
}  // namespace calibformer
