#include "calibformer/synth/dataset_writer.h"

#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/kitti_sequence.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/synth/kitti_rig.h"

#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer::synth {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testutil::IsNearPose;

/// Small but complete: 2 sequences x 3 frames, 256 x 96 images, a thinned 64-beam scan.
SynthConfig small_config() {
  SynthConfig cfg;
  cfg.num_sequences = 2;
  cfg.num_frames = 3;
  cfg.seed = 11;
  cfg.camera.width = 256;
  cfg.camera.height = 96;
  cfg.lidar.columns = 256;
  cfg.threads = 2;
  return cfg;
}

std::vector<fs::path> all_files(const fs::path& root) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), root));
  }
  std::sort(files.begin(), files.end());
  return files;
}

void expect_same_tree(const fs::path& a, const fs::path& b) {
  const auto fa = all_files(a), fb = all_files(b);
  ASSERT_EQ(fa, fb);
  for (const auto& f : fa) EXPECT_TRUE(core::read_file(a / f) == core::read_file(b / f)) << f;
}

Eigen::Matrix4d json_matrix(const nlohmann::json& rows) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = rows[static_cast<size_t>(r)][static_cast<size_t>(c)];
  }
  return m;
}

TEST(DatasetWriterTest, WritesTheKittiOdometryLayout) {
  const SynthConfig cfg = small_config();
  const fs::path out = testutil::temp_dir() / "layout";
  const SynthSummary summary = write_synth_dataset(cfg, out, false);
  EXPECT_EQ(summary.frames_rendered, 6);
  EXPECT_EQ(summary.frames_skipped, 0);
  const auto manifest = nlohmann::json::parse(core::read_file(out / "synth.json"));
  EXPECT_EQ(manifest["seed"], 11);
  for (int s = 0; s < 2; ++s) {
    const fs::path seq = out / "sequences" / sequence_name(s);
    const io::KittiCalib calib = io::read_kitti_calib(seq / "calib.txt");
    const geometry::Pose mount = geometry::pose_from_matrix(
        json_matrix(manifest["sequences"][static_cast<size_t>(s)]["T_cam_lidar"]));
    EXPECT_THAT(calib.T_cam_lidar, IsNearPose(mount, 1e-9));
    EXPECT_LT((calib.K - scaled_intrinsics(256, 96)).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(io::read_kitti_times(seq / "times.txt").size(), 3u);
    const auto poses = io::read_kitti_poses(out / "poses" / (sequence_name(s) + ".txt"));
    ASSERT_EQ(poses.size(), 3u);
    EXPECT_THAT(poses[0], IsNearPose(geometry::Pose::Identity(), 1e-12));
    EXPECT_GT(poses[2].translation().z(), 0.3);  // camera z is forward: the car drives ahead
    for (int f = 0; f < 3; ++f) {
      const cv::Mat img = io::read_image_rgb(seq / "image_2" / (frame_name(f) + ".png"));
      EXPECT_EQ(img.cols, 256);
      EXPECT_EQ(img.rows, 96);
      const auto points = io::read_velodyne_bin(seq / "velodyne" / (frame_name(f) + ".bin"));
      EXPECT_GT(points.size(), 64 * 256 / 2);
    }
  }
  const geometry::Pose m0 =
      geometry::pose_from_matrix(json_matrix(manifest["sequences"][0]["T_cam_lidar"]));
  const geometry::Pose m1 =
      geometry::pose_from_matrix(json_matrix(manifest["sequences"][1]["T_cam_lidar"]));
  EXPECT_GT((m0.matrix() - m1.matrix()).cwiseAbs().maxCoeff(), 1e-3);  // mounts differ
}

TEST(DatasetWriterTest, SameBytesWhateverTheThreadCount) {
  SynthConfig cfg = small_config();
  cfg.num_sequences = 1;
  cfg.threads = 1;
  const fs::path a = testutil::temp_dir() / "threads1", b = testutil::temp_dir() / "threads2";
  write_synth_dataset(cfg, a, false);
  cfg.threads = 2;
  write_synth_dataset(cfg, b, false);
  expect_same_tree(a, b);
}

TEST(DatasetWriterTest, ResumeAfterAnInterruptedRunGivesTheSameBytes) {
  const SynthConfig cfg = small_config();
  const fs::path fresh = testutil::temp_dir() / "fresh", resumed = testutil::temp_dir() / "resumed";
  write_synth_dataset(cfg, fresh, false);
  write_synth_dataset(cfg, resumed, false);
  // Simulate a kill: one frame lost both files, one lost its PNG only, a temporary was left.
  const fs::path s0 = resumed / "sequences" / "00", s1 = resumed / "sequences" / "01";
  fs::remove(s0 / "image_2" / "000001.png");
  fs::remove(s0 / "velodyne" / "000001.bin");
  fs::remove(s1 / "image_2" / "000002.png");
  fs::remove(resumed / "poses" / "01.txt");
  core::write_file_atomic(s1 / "velodyne" / "000000.bin.tmp.123.456", "partial");
  const SynthSummary summary = write_synth_dataset(cfg, resumed, false);
  EXPECT_EQ(summary.frames_rendered, 2);
  EXPECT_EQ(summary.frames_skipped, 4);
  expect_same_tree(fresh, resumed);
}

TEST(DatasetWriterTest, RefusesToMixTwoDatasets) {
  SynthConfig cfg = small_config();
  cfg.num_sequences = 1;
  cfg.num_frames = 1;
  const fs::path out = testutil::temp_dir() / "mixed";
  write_synth_dataset(cfg, out, false);
  cfg.seed = 12;
  try {
    write_synth_dataset(cfg, out, false);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr((out / "synth.json").string()));
    EXPECT_THAT(e.what(), HasSubstr("different dataset"));
  }
}

TEST(DatasetWriterTest, ExplicitMountIsUsedForEverySequence) {
  SynthConfig cfg = small_config();
  cfg.num_frames = 1;
  geometry::Pose mount = kitti_2011_09_26_T_cam_lidar();
  mount.translation() += Eigen::Vector3d(0.1, 0.0, -0.05);
  cfg.mount = mount;
  const fs::path out = testutil::temp_dir() / "explicit";
  write_synth_dataset(cfg, out, false);
  for (const char* s : {"00", "01"}) {
    const auto calib = io::read_kitti_calib(out / "sequences" / s / "calib.txt");
    EXPECT_THAT(calib.T_cam_lidar, IsNearPose(mount, 1e-9));
  }
}

}  // namespace
}  // namespace calibformer::synth
