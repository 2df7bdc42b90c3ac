#include <cmath>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/io/kitti_calib.h"

#include "io/calib_samples.h"
#include "io/thrown_message.h"
#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;
using testutil::IsNearPose;
using testutil::IsNearQuaternion;
using testutil::thrown_message;

void expect_same_camera(const io::KittiCalib& read, const io::KittiCalib& expected) {
  EXPECT_LT((read.K - expected.K).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THAT(read.T_cam_lidar, IsNearPose(expected.T_cam_lidar, 1e-9));
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_LT((read.P[i] - expected.P[i]).cwiseAbs().maxCoeff(), 1e-9) << "P" << i;
  }
}

TEST(CalibWriterTest, OdometryRoundTrip) {
  const auto calib = testutil::sample_calib();
  const auto path = testutil::temp_dir() / "out" / "calib.txt";
  io::write_calib(path, calib, "odometry");
  const auto read = io::read_kitti_calib(path);
  EXPECT_EQ(read.format, io::CalibFormat::kOdometry);
  expect_same_camera(read, calib);
}

TEST(CalibWriterTest, ObjectRoundTripFoldsRectification) {
  const auto calib = testutil::sample_calib();
  const auto path = testutil::temp_dir() / "object.txt";
  io::write_calib(path, calib, "object");
  const auto read = io::read_kitti_calib(path);
  EXPECT_EQ(read.format, io::CalibFormat::kObject);
  EXPECT_LT((read.R0_rect - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
  expect_same_camera(read, calib);
}

TEST(CalibWriterTest, WithExtrinsicIsWhatEveryWriterEmits) {
  const auto calib = testutil::sample_calib();  // non-trivial R0_rect and baseline
  const geometry::Pose T =
      geometry::pose_from_rt(geometry::rotation_from_euler({-1.6, 0.01, -1.55}), {0.3, -0.1, -0.2});
  const auto moved = io::with_extrinsic(calib, T);
  EXPECT_THAT(moved.T_cam_lidar, IsNearPose(T, 1e-12));
  for (const char* format : {"odometry", "object"}) {
    const auto path = testutil::temp_dir() / (std::string(format) + "_moved.txt");
    io::write_calib(path, moved, format);
    const auto read = io::read_kitti_calib(path);
    EXPECT_THAT(read.T_cam_lidar, IsNearPose(T, 1e-9)) << format;
    EXPECT_LT((read.K - calib.K).cwiseAbs().maxCoeff(), 1e-9) << format;
  }
}

TEST(CalibWriterTest, TextFormatsPrintTwelveDigits) {
  const std::string text = io::format_kitti_odometry_calib(testutil::sample_calib());
  EXPECT_THAT(text, HasSubstr("P0: 7.000000000000e+02 0.000000000000e+00 6.000000000000e+02"));
  EXPECT_THAT(text, HasSubstr("\nTr: "));
  EXPECT_THAT(io::format_kitti_object_calib(testutil::sample_calib()),
              HasSubstr("\nR0_rect: 1.000000000000e+00 0.000000000000e+00"));
}

TEST(CalibWriterTest, JsonRoundTripAndFields) {
  const auto calib = testutil::sample_calib();
  const auto path = testutil::temp_dir() / "calib.json";
  io::write_calib(path, calib, "json");
  EXPECT_THAT(io::read_pose_json(path), IsNearPose(calib.T_cam_lidar, 1e-12));

  const auto j = nlohmann::json::parse(core::read_file(path));
  EXPECT_EQ(j["frames"]["target"], "camera_2_rectified");
  EXPECT_EQ(j["frames"]["source"], "lidar");
  EXPECT_DOUBLE_EQ(j["K"][1][1].get<double>(), 710.0);
  const auto& t = calib.T_cam_lidar;
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(j["translation_m"][i].get<double>(), t.translation()[i]);
  }
  const Eigen::Vector4d q(j["quaternion_wxyz"][0], j["quaternion_wxyz"][1], j["quaternion_wxyz"][2],
                          j["quaternion_wxyz"][3]);
  EXPECT_THAT(q, IsNearQuaternion(geometry::quaternion_from_rotation(t.linear()), 1e-12));
  const Eigen::Vector3d euler_rad =
      Eigen::Vector3d(j["euler_deg"]["rx"], j["euler_deg"]["ry"], j["euler_deg"]["rz"]) *
      (M_PI / 180.0);
  EXPECT_LT((geometry::rotation_from_euler(euler_rad) - t.linear()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(j["euler_convention"], "R = Rz(rz) * Ry(ry) * Rx(rx)");
}

TEST(CalibWriterTest, RejectsUnknownFormat) {
  const auto path = testutil::temp_dir() / "calib.yaml";
  const auto msg =
      thrown_message<ConfigError>([&] { io::write_calib(path, testutil::sample_calib(), "yaml"); });
  EXPECT_THAT(msg, HasSubstr("'yaml'"));
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(PoseJsonTest, RejectsMissingFile) {
  const auto path = testutil::temp_dir() / "missing.json";
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_pose_json(path); }), HasSubstr(path.string()));
}

TEST(PoseJsonTest, RejectsInvalidJson) {
  const auto path = testutil::write_temp_file("broken.json", "{\"T_cam_lidar\": [[1, 0");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("invalid JSON"));
}

TEST(PoseJsonTest, RejectsMissingField) {
  const auto path = testutil::write_temp_file("nofield.json", "{\"K\": []}");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("missing field 'T_cam_lidar'"));
}

TEST(PoseJsonTest, RejectsWrongShape) {
  const auto path = testutil::write_temp_file(
      "shape.json", R"({"T_cam_lidar": [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ": field 'T_cam_lidar': row 1"));
  EXPECT_THAT(msg, HasSubstr("expected 4 numbers"));
}

TEST(PoseJsonTest, ADeeplyNestedOrLongValueIsDescribedNotPrinted) {
  // 100000 nested arrays: printing them would recurse 100000 deep and overflow the stack.
  const int depth = 100000;
  const auto deep = testutil::write_temp_file(
      "deep.json", "{\"T_cam_lidar\": " + std::string(depth, '[') + std::string(depth, ']') + "}");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(deep); });
  EXPECT_THAT(msg, HasSubstr(deep.string() + ": field 'T_cam_lidar': found an array of 1 "
                                             "elements nested more than 4 deep"));
  std::string row = "[1";
  for (int i = 0; i < 1000; ++i) row += ", 0";
  const auto wide =
      testutil::write_temp_file("wide.json", "{\"T_cam_lidar\": [" + row + "], [], [], []]}");
  const auto cut = thrown_message<FormatError>([&] { io::read_pose_json(wide); });
  EXPECT_THAT(cut, HasSubstr("row 0 is [1,0,0"));
  EXPECT_THAT(cut, HasSubstr("... (2003 characters), expected 4 numbers"));
  EXPECT_LT(cut.size(), 400u);
}

TEST(PoseJsonTest, RejectsNonNumber) {
  const auto path = testutil::write_temp_file(
      "string.json",
      R"({"T_cam_lidar": [[1, 0, 0, "x"], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ": field 'T_cam_lidar': row 0 column 3"));
}

TEST(PoseJsonTest, RejectsBadLastRow) {
  const auto path = testutil::write_temp_file(
      "lastrow.json",
      R"({"T_cam_lidar": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]})");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ": field 'T_cam_lidar'"));
  EXPECT_THAT(msg, HasSubstr("expected (0, 0, 0, 1)"));
}

TEST(PoseJsonTest, RejectsNonOrthonormalRotation) {
  const auto path = testutil::write_temp_file(
      "scaled.json",
      R"({"T_cam_lidar": [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  const auto msg = thrown_message<FormatError>([&] { io::read_pose_json(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ": field 'T_cam_lidar'"));
  EXPECT_THAT(msg, HasSubstr("not orthonormal"));
}

}  // namespace
}  // namespace calibformer
