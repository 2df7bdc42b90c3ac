#include "calibformer/io/kitti_calib.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

#include "io/calib_samples.h"
#include "io/thrown_message.h"
#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;
using testutil::IsNearPose;
using testutil::thrown_message;

const std::string kP0 = "7e2 0 6e2 0 0 7.1e2 1.8e2 0 0 0 1 0";
const std::string kP2 = "7e2 0 6e2 42 0 7.1e2 1.8e2 -0.28 0 0 1 0.0027";
const std::string kIdentity9 = "1 0 0 0 1 0 0 0 1";
const std::string kTr = "0 -1 0 0.1 0 0 -1 0.2 1 0 0 0.3";

std::string odometry_text() {
  return "P0: " + kP0 + "\nP1: " + kP0 + "\nP2: " + kP2 + "\nP3: " + kP0 + "\nTr: " + kTr + "\n";
}

std::string object_text(const std::string& r0_rect) {
  return "P0: " + kP0 + "\nP1: " + kP0 + "\nP2: " + kP2 + "\nP3: " + kP0 + "\nR0_rect: " + r0_rect +
         "\nTr_velo_to_cam: " + kTr + "\nTr_imu_to_velo: 1 0 0 0 0 1 0 0 0 0 1 0\n\n";
}

geometry::Pose expected_pose() {
  // [I | K^-1 P2[:, 3]] * Tr with K^-1 (42, -0.28, 0.0027) = ((42 - 600 * 0.0027) / 700, ...).
  const Eigen::Vector3d b((42 - 600 * 0.0027) / 700, (-0.28 - 180 * 0.0027) / 710, 0.0027);
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return geometry::pose_from_rt(r, Eigen::Vector3d(0.1, 0.2, 0.3) + b);
}

TEST(KittiCalibTest, MakeKittiCalibUsesExactBaseline) {
  const auto calib = testutil::sample_calib();
  EXPECT_LT((calib.K - testutil::sample_k()).cwiseAbs().maxCoeff(), 1e-12);
  // With R0_rect = I and Tr = I only the camera 2 offset is left: b, not P2[0, 3] / fx.
  const auto plain = io::make_kitti_calib(calib.P, Eigen::Matrix3d::Identity(),
                                          geometry::Pose::Identity(), io::CalibFormat::kRaw);
  EXPECT_LT((plain.T_cam_lidar.translation() - Eigen::Vector3d(0.06, -0.0004, 0.0027))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  EXPECT_LT((plain.T_cam_lidar.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            1e-15);
}

TEST(KittiCalibTest, ReadsOdometryCalib) {
  const auto path = testutil::write_temp_file("odometry/calib.txt", odometry_text());
  const auto calib = io::read_kitti_odometry_calib(path);
  EXPECT_EQ(calib.format, io::CalibFormat::kOdometry);
  EXPECT_EQ(calib.R0_rect, Eigen::Matrix3d::Identity());
  EXPECT_DOUBLE_EQ(calib.K(0, 0), 700.0);
  EXPECT_DOUBLE_EQ(calib.K(1, 2), 180.0);
  EXPECT_THAT(calib.T_cam_lidar, IsNearPose(expected_pose(), 1e-12));
}

TEST(KittiCalibTest, ReadsObjectCalibIgnoringOtherKeys) {
  const auto path = testutil::write_temp_file("object.txt", object_text(kIdentity9));
  const auto calib = io::read_kitti_object_calib(path);
  EXPECT_EQ(calib.format, io::CalibFormat::kObject);
  EXPECT_THAT(calib.T_cam_lidar, IsNearPose(expected_pose(), 1e-12));
}

TEST(KittiCalibTest, ReadsTrackingStyleKeysWithoutColon) {
  const std::string text = "P0: " + kP0 + "\nP1: " + kP0 + "\nP2: " + kP2 + "\nP3: " + kP0 +
                           "\nR_rect " + kIdentity9 + "\nTr_velo_cam " + kTr + "\n";
  const auto path = testutil::write_temp_file("tracking.txt", text);
  EXPECT_THAT(io::read_kitti_calib(path).T_cam_lidar, IsNearPose(expected_pose(), 1e-12));
}

TEST(KittiCalibTest, ReadsAFileThatStartsWithAByteOrderMark) {
  const auto path = testutil::write_temp_file("bom.txt", "\xEF\xBB\xBF" + odometry_text());
  const auto calib = io::read_kitti_calib(path);
  EXPECT_EQ(calib.format, io::CalibFormat::kOdometry);
  EXPECT_THAT(calib.T_cam_lidar, IsNearPose(expected_pose(), 1e-12));
}

TEST(KittiCalibTest, ReadsRawCalibFolder) {
  testutil::write_temp_file("raw/calib_cam_to_cam.txt",
                            "calib_time: 09-Jan-2012 13:57:47\ncorner_dist: 9.95e-02\n"
                            "S_00: 1.392e+03 5.12e+02\r\nR_rect_00: " +
                                kIdentity9 + "\r\nP_rect_00: " + kP0 + "\nP_rect_01: " + kP0 +
                                "\nP_rect_02: " + kP2 + "\nP_rect_03: " + kP0 + "\n");
  const auto cam = testutil::write_temp_file(
      "raw/calib_velo_to_cam.txt",
      "calib_time: 15-Mar-2012 11:37:16\nR: 0 -1 0 0 0 -1 1 0 0\nT: 0.1 0.2 0.3\n"
      "delta_f: 0 0\n");
  const auto calib = io::read_kitti_raw_calib(cam.parent_path());
  EXPECT_EQ(calib.format, io::CalibFormat::kRaw);
  EXPECT_THAT(calib.T_cam_lidar, IsNearPose(expected_pose(), 1e-12));
}

TEST(KittiCalibTest, ReadKittiCalibSniffsTheFormat) {
  const auto odometry = testutil::write_temp_file("sniff/calib.txt", odometry_text());
  const auto object = testutil::write_temp_file("sniff/000001.txt", object_text(kIdentity9));
  EXPECT_EQ(io::read_kitti_calib(odometry).format, io::CalibFormat::kOdometry);
  EXPECT_EQ(io::read_kitti_calib(object).format, io::CalibFormat::kObject);
  const auto unknown = testutil::write_temp_file("sniff/other.txt", "P0: " + kP0 + "\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_calib(unknown); });
  EXPECT_THAT(msg, HasSubstr(unknown.string()));
  EXPECT_THAT(msg, HasSubstr("not a KITTI calibration"));
}

TEST(KittiCalibTest, AcceptedRotationIsOrthonormalised) {
  const auto path =
      testutil::write_temp_file("almost.txt", object_text("1 0 0 0 1.000003 0 0 0 1"));
  const auto calib = io::read_kitti_object_calib(path);
  EXPECT_LT(geometry::orthonormality_error(calib.R0_rect), 1e-12);
  EXPECT_LT(geometry::orthonormality_error(calib.T_cam_lidar.linear()), 1e-12);
}

TEST(KittiCalibTest, RejectsMissingFile) {
  const auto path = testutil::temp_dir() / "no_such_calib.txt";
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_kitti_calib(path); }),
              HasSubstr(path.string()));
  const auto folder = testutil::temp_dir() / "no_such_raw";
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_kitti_raw_calib(folder); }),
              HasSubstr(folder.string()));
}

TEST(KittiCalibTest, RejectsMissingKey) {
  const std::string text = "P0: " + kP0 + "\nP1: " + kP0 + "\nP3: " + kP0 + "\nTr: " + kTr + "\n";
  const auto path = testutil::write_temp_file("missing_p2.txt", text);
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_odometry_calib(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("missing key 'P2'"));
}

TEST(KittiCalibTest, RejectsMalformedValueWithLineNumber) {
  const std::string bad_number = "P0: " + kP0 + "\nP1: " + kP0 +
                                 "\nP2: 7e2 0 6e2 42 0 abc 1.8e2 0 0 0 1 0\nP3: " + kP0 +
                                 "\nTr: " + kTr + "\n";
  const auto path = testutil::write_temp_file("bad_value.txt", bad_number);
  auto msg = thrown_message<FormatError>([&] { io::read_kitti_calib(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":3: key 'P2'"));
  EXPECT_THAT(msg, HasSubstr("'abc' is not a number"));
  EXPECT_THAT(msg, HasSubstr("expected 12 numbers"));
  const std::string short_row = "P0: " + kP0 + "\nP1: " + kP0 + "\nP2: " + kP2 + "\nP3: " + kP0 +
                                "\n\nTr: 1 0 0 0 0 1 0 0 0 0 1\n";
  const auto path2 = testutil::write_temp_file("short_value.txt", short_row);
  msg = thrown_message<FormatError>([&] { io::read_kitti_calib(path2); });
  EXPECT_THAT(msg, HasSubstr(path2.string() + ":6: key 'Tr'"));
  EXPECT_THAT(msg, HasSubstr("found 11 numbers, expected 12"));
}

TEST(KittiCalibTest, RejectsNonOrthonormalRotation) {
  const auto path = testutil::write_temp_file("scaled.txt", object_text("1.001 0 0 0 1 0 0 0 1"));
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_calib(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":5: key 'R0_rect'"));
  EXPECT_THAT(msg, HasSubstr("not orthonormal"));
  const auto mirror = testutil::write_temp_file("mirror.txt", object_text("-1 0 0 0 1 0 0 0 1"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_kitti_calib(mirror); }),
              HasSubstr("reflection"));
}

TEST(KittiCalibTest, RejectsNonPinholeP2) {
  const std::string text = "P0: " + kP0 + "\nP1: " + kP0 +
                           "\nP2: -7e2 0 6e2 42 0 7.1e2 1.8e2 0 0 0 1 0\nP3: " + kP0 +
                           "\nTr: " + kTr + "\n";
  const auto path = testutil::write_temp_file("negative_fx.txt", text);
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_calib(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":3: key 'P2'"));
  EXPECT_THAT(msg, HasSubstr("not a pinhole"));
}

TEST(KittiCalibTest, RejectsDuplicateKey) {
  const auto path = testutil::write_temp_file("dup.txt", odometry_text() + "Tr: " + kTr + "\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_calib(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":6: key 'Tr' appears again (first on line 5)"));
}

}  // namespace
}  // namespace calibformer
