#include "calibformer/io/kitti_sequence.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"

#include "io/thrown_message.h"
#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;
using testutil::IsNearPose;
using testutil::thrown_message;

const std::string kPose = "1 0 0 0 0 1 0 0 0 0 1 0";

TEST(KittiPosesTest, WriteReadRoundTrip) {
  const std::vector<geometry::Pose> poses = {
      geometry::Pose::Identity(),
      geometry::pose_from_rt(geometry::rotation_from_euler({0.1, -0.2, 0.3}), {1.5, -2.0, 30.25}),
  };
  const auto path = testutil::temp_dir() / "poses" / "05.txt";
  io::write_kitti_poses(path, poses);
  const auto read = io::read_kitti_poses(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_THAT(read[1], IsNearPose(poses[1], 1e-11));
  EXPECT_THAT(core::read_file(path), HasSubstr("1.000000000000e+00 0.000000000000e+00"));
}

TEST(KittiPosesTest, ReadsRowMajorAndIgnoresTrailingBlankLines) {
  const auto path = testutil::write_temp_file("rows.txt", "1 0 0 4 0 1 0 5 0 0 1 6\r\n\n  \n");
  const auto read = io::read_kitti_poses(path);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].translation(), Eigen::Vector3d(4, 5, 6));
}

TEST(KittiPosesTest, RejectsMissingFile) {
  const auto path = testutil::temp_dir() / "missing_poses.txt";
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_kitti_poses(path); }),
              HasSubstr(path.string()));
}

TEST(KittiPosesTest, RejectsMalformedLine) {
  const auto path = testutil::write_temp_file("bad_poses.txt",
                                              kPose + "\n" + kPose + "\n1 0 0 0 0 1 0 0 0 0 1\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_poses(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":3: pose"));
  EXPECT_THAT(msg, HasSubstr("found 11 numbers, expected 12"));
}

TEST(KittiPosesTest, RejectsNanPose) {
  const auto path = testutil::write_temp_file("nan_poses.txt", "1 0 0 0 0 1 0 nan 0 0 1 0\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_poses(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":1: pose"));
  EXPECT_THAT(msg, HasSubstr("not finite"));
}

TEST(KittiPosesTest, RejectsBlankLineBetweenFrames) {
  const auto path = testutil::write_temp_file("gap_poses.txt", kPose + "\n\n" + kPose + "\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_poses(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":2: blank line"));
}

TEST(KittiTimesTest, WriteReadRoundTrip) {
  const std::vector<double> times = {0.0, 0.103741, 1.2e3};
  const auto path = testutil::temp_dir() / "times.txt";
  io::write_kitti_times(path, times);
  EXPECT_EQ(core::read_file(path), "0.000000e+00\n1.037410e-01\n1.200000e+03\n");
  EXPECT_EQ(io::read_kitti_times(path), times);
}

TEST(KittiTimesTest, RejectsMalformedLine) {
  const auto path = testutil::write_temp_file("bad_times.txt", "0.0\n0.1 0.2\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_times(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":2: timestamp"));
  EXPECT_THAT(msg, HasSubstr("found 2 numbers, expected 1"));
}

TEST(KittiTimesTest, RejectsTimesThatDoNotIncrease) {
  const auto path = testutil::write_temp_file("back_times.txt", "0.0\n0.1\n0.05\n");
  const auto msg = thrown_message<FormatError>([&] { io::read_kitti_times(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ":3: timestamp"));
  EXPECT_THAT(msg, HasSubstr("expected increasing times"));
}

}  // namespace
}  // namespace calibformer
