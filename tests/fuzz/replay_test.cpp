// Replays the fuzzers' regression inputs (fuzz/regressions/<target>/, every crash or hang that
// was found and fixed) and a few real seeds through the same target functions the libFuzzer
// executables run (fuzz/targets/), without the fuzzer: an exception that is not a
// calibformer::Error fails the test, naming the input.
#include "replay.h"

#include <filesystem>
#include <stdexcept>

#include <gtest/gtest.h>

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using testutil::replay;

const fs::path kOdometryCalib = "tests/fixtures/kitti_odometry_2011_09_26/calib.txt";

TEST(FuzzReplayTest, HarnessAcceptsCalibformerErrorsOnly) {
  EXPECT_TRUE(fuzz::expect_calibformer_errors("ok", [] {}));
  EXPECT_FALSE(fuzz::expect_calibformer_errors("format", [] { throw FormatError("bad"); }));
  EXPECT_FALSE(fuzz::expect_calibformer_errors("io", [] { throw IoError("missing"); }));
  EXPECT_THROW(fuzz::expect_calibformer_errors("range", [] { throw std::out_of_range("x"); }),
               fuzz::UnexpectedException);
  EXPECT_THROW(fuzz::expect_calibformer_errors("int", [] { throw 1; }), fuzz::UnexpectedException);
}

TEST(FuzzReplayTest, HarnessSplitsFilesAtTheSeparator) {
  const auto parts = fuzz::split_files("a\n====\nb\n====\nc\n====\nd", 3);
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0], "a");
  EXPECT_EQ(parts[1], "b");
  EXPECT_EQ(parts[2], "c\n====\nd");
  EXPECT_EQ(fuzz::split_files("no separator", 2).size(), 1u);
}

TEST(FuzzReplayTest, OdometryCalib) {
  replay("odometry_calib", &fuzz::odometry_calib, {kOdometryCalib});
}

TEST(FuzzReplayTest, ObjectCalib) {
  replay("object_calib", &fuzz::object_calib,
         {testutil::realdata("kitti_object_000000/000000.txt")});
}

TEST(FuzzReplayTest, RawCalib) { replay("raw_calib", &fuzz::raw_calib, {kOdometryCalib}); }

TEST(FuzzReplayTest, Velodyne) {
  replay("velodyne", &fuzz::velodyne,
         {testutil::realdata("kitti_object_000008_reduced/000008.bin")});
}

TEST(FuzzReplayTest, PosesTimes) {
  replay("poses_times", &fuzz::poses_times,
         {testutil::realdata("kitti360_seq_3030-3049/sequences/00/times.txt")});
}

TEST(FuzzReplayTest, Perturbations) {
  replay("perturbations", &fuzz::perturbations,
         {"configs/perturbations/synthetic_t50cm_r5deg.csv"});
}

TEST(FuzzReplayTest, PoseJson) {
  replay("pose_json", &fuzz::pose_json, {"configs/mounts/held_out_high_pitched.json"});
}

TEST(FuzzReplayTest, CameraCalib) {
  replay("camera_calib", &fuzz::camera_calib,
         {"tests/fixtures/calib/ros_camera_info_manager_test_calibration.yaml",
          "tests/fixtures/calib/opencv_out_camera_data.yml",
          "tests/fixtures/calib/opencv_out_camera_data.xml",
          "tests/fixtures/calib/kalibr_wiki_camchain.yaml",
          "tests/fixtures/calib/kalibr_ds_camchain.yaml",
          "tests/fixtures/calib/kitti360_image_02.yaml"});
}

TEST(FuzzReplayTest, PointCloud) {
  replay("point_cloud", &fuzz::point_cloud,
         {"tests/fixtures/clouds/binary.pcd", "tests/fixtures/clouds/binary_compressed.pcd",
          "tests/fixtures/clouds/ascii_reordered.pcd", "tests/fixtures/clouds/binary.ply",
          "tests/fixtures/clouds/ascii.ply"});
}

TEST(FuzzReplayTest, Rig) {
  replay("rig", &fuzz::rig, {"tests/fixtures/calib/rig_two_cameras.yaml"});
}

TEST(FuzzReplayTest, Config) {
  replay("config", &fuzz::config, {"configs/tiny.yaml", "configs/cascade/stage2_t10cm_r1deg.yaml"});
}

TEST(FuzzReplayTest, ImageHeader) {
  replay("image_header", &fuzz::image_header,
         {testutil::realdata("kitti_raw_2011_09_26_000000/000000.png")});
}

}  // namespace
}  // namespace calibformer
