#include "calibformer/synth/kitti_rig.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/file_util.h"
#include "calibformer/io/kitti_calib.h"

#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer::synth {
namespace {

using testutil::IsNearPose;

TEST(KittiRigTest, EmbeddedMountEqualsTheReaderOnTheRealFiles) {
  const auto folder = testutil::realdata("kitti_raw_2011_09_26_000000");
  const io::KittiCalib calib = io::read_kitti_calib(folder);
  EXPECT_THAT(kitti_2011_09_26_T_cam_lidar(), IsNearPose(calib.T_cam_lidar, 1e-9));
  const auto P = kitti_2011_09_26_projections();
  for (size_t i = 0; i < 4; ++i) EXPECT_LT((P[i] - calib.P[i]).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(KittiRigTest, ScaledIntrinsicsKeepTheBaseline) {
  const auto P = scaled_projections(kKittiWidth, kKittiHeight);
  EXPECT_EQ(P[2], kitti_2011_09_26_projections()[2]);
  const Eigen::Matrix3d K = scaled_intrinsics(kKittiWidth / 2, kKittiHeight / 2);
  EXPECT_NEAR(K(0, 0), 721.5377 * (620.0 / 1241.0), 1e-9);
  EXPECT_NEAR(K(1, 2), 172.854 * (188.0 / 376.0), 1e-9);
  const Eigen::Vector3d b_full = T_cam2_cam0(kKittiWidth, kKittiHeight).translation();
  const Eigen::Vector3d b_half = T_cam2_cam0(620, 188).translation();
  EXPECT_LT((b_full - b_half).norm(), 1e-12);
  EXPECT_NEAR(b_full.x(), 0.0598, 1e-3);  // p_cam2 = p_cam0 + b: camera 2 is 6 cm left of 0
}

TEST(KittiRigTest, CalibTxtRoundTripGivesTheMount) {
  geometry::Pose mount = kitti_2011_09_26_T_cam_lidar();
  mount.linear() =
      geometry::rotation_from_euler(Eigen::Vector3d(0.03, -0.02, 0.01)) * mount.linear();
  mount.translation() += Eigen::Vector3d(0.04, -0.03, 0.05);
  for (const auto& size : {std::pair<int64_t, int64_t>{1241, 376}, {416, 128}}) {
    const io::KittiCalib calib = make_synth_calib(size.first, size.second, mount);
    EXPECT_THAT(calib.T_cam_lidar, IsNearPose(mount, 1e-12));
    const auto path = testutil::write_temp_file("calib_" + std::to_string(size.first) + ".txt",
                                                io::format_kitti_odometry_calib(calib));
    const io::KittiCalib back = io::read_kitti_calib(path);
    EXPECT_THAT(back.T_cam_lidar, IsNearPose(mount, 1e-9));
    EXPECT_LT((back.K - scaled_intrinsics(size.first, size.second)).cwiseAbs().maxCoeff(), 1e-9);
  }
}

}  // namespace
}  // namespace calibformer::synth
