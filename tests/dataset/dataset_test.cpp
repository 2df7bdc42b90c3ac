// Dataset index validation, sample construction, the perturbation file, and the batch loader.
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/dataset/loader.h"
#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/sample.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/io/velodyne_io.h"

#include "testutil/kitti_tree.h"
#include "testutil/temp_files.h"

namespace calibformer::dataset {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

/// A tiny odometry tree: 64x32 images and 2000-point scans (testutil::make_kitti_tree).
fs::path make_tree(const std::string& name, int sequences, int frames) {
  return testutil::make_kitti_tree(name, sequences, frames, 64, 32);
}

SampleOptions tiny_options() {
  SampleOptions o;
  o.input.pad_width = 64;
  o.input.pad_height = 32;
  o.input.net_width = 32;
  o.input.net_height = 16;
  o.num_loss_points = 16;
  o.seed = 7;
  return o;
}
}  // namespace

TEST(KittiDatasetTest, IndexesFramesAndSizes) {
  const auto root = make_tree("ok", 2, 3);
  const auto ds = KittiDataset::odometry(root, {"00", "01"});
  EXPECT_EQ(ds.size(), 6u);
  EXPECT_EQ(ds.sequences()[1].width, 64);
  EXPECT_EQ(ds.frame_name(4), "01/000001");
  EXPECT_EQ(ds.scan_path(4), root / "sequences/01/velodyne/000001.bin");
  EXPECT_EQ(ds.image_path(4), root / "sequences/01/image_2/000001.png");
  // A later frame of the same sequence, wrapping at its end (eval --image-offset).
  EXPECT_EQ(ds.image_path(4, 1), root / "sequences/01/image_2/000002.png");
  EXPECT_EQ(ds.image_path(4, 2), root / "sequences/01/image_2/000000.png");
  EXPECT_EQ(ds.slice_fraction(0.6, 1.0).size(), 2u);  // the last frame of each sequence
}

TEST(KittiDatasetTest, RejectsMismatchedFrameCounts) {
  const auto root = make_tree("mismatch", 1, 2);
  fs::remove(root / "sequences/00/velodyne/000001.bin");
  try {
    KittiDataset::odometry(root, {"00"});
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("2 images"));
    EXPECT_THAT(e.what(), HasSubstr((root / "sequences/00/velodyne").string()));
  }
}

TEST(KittiDatasetTest, RejectsTruncatedScanBeforeTraining) {
  const auto root = make_tree("truncated", 1, 2);
  core::write_file_atomic(root / "sequences/00/velodyne/000001.bin", std::string(20, '\0'));
  try {
    KittiDataset::odometry(root, {"00"});
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("000001.bin"));
    EXPECT_THAT(e.what(), HasSubstr("multiple of 16"));
  }
}

TEST(KittiDatasetTest, RejectsImageOfAnotherSize) {
  const auto root = make_tree("size", 1, 2);
  io::write_image_rgb(root / "sequences/00/image_2/000001.png", cv::Mat(30, 64, CV_8UC3));
  try {
    KittiDataset::odometry(root, {"00"});
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("000001.png"));
    EXPECT_THAT(e.what(), HasSubstr("64x30"));
  }
  EXPECT_THROW(KittiDataset::odometry(root, {"07"}), Error);  // missing sequence
}

TEST(KittiDatasetTest, SplitPresets) {
  const auto root = make_tree("presets", 5, 1);
  const auto paper = split_preset("paper", root);
  EXPECT_EQ(paper.test, std::vector<std::string>{"00"});
  EXPECT_EQ(paper.train.size(), 4u);
  EXPECT_TRUE(paper.val_is_slice);
  const auto synth = split_preset("synthetic", root);
  EXPECT_EQ(synth.test, std::vector<std::string>{"04"});
  EXPECT_EQ(synth.val, std::vector<std::string>{"03"});
  EXPECT_EQ(synth.train.size(), 3u);
  // by-day: 00 and 03 share a calibration here, so both are the test day.
  core::write_file_atomic(root / "sequences/03/calib.txt",
                          core::read_file(root / "sequences/03/calib.txt") + "\n");
  const auto day = split_preset("by-day", root);
  EXPECT_EQ(day.val, std::vector<std::string>{"03"});
  EXPECT_EQ(day.test, (std::vector<std::string>{"00", "01", "02", "04"}));
  EXPECT_THROW(split_preset("nope", root), ConfigError);
}

TEST(KittiDatasetTest, TheAdaptPresetTrainsOnEveryFrameAndValidatesOnASliceOfThem) {
  const auto root = make_tree("adapt_preset", 1, 10);
  const auto split = split_preset("adapt", root);
  EXPECT_EQ(split.train, std::vector<std::string>{"00"});
  EXPECT_TRUE(split.test.empty());
  EXPECT_EQ(open_split(root, "adapt", "train", 0.2).size(), 10u);
  const auto val = open_split(root, "adapt", "val", 0.2);
  ASSERT_EQ(val.size(), 2u);
  EXPECT_EQ(val.frame_name(0), "00/000008");
}

TEST(KittiDatasetTest, ASequenceFolderIsIndexedByItself) {
  const auto root = make_tree("folder", 1, 3);
  const auto ds = KittiDataset::folder(root / "sequences" / "00");
  EXPECT_EQ(ds.size(), 3u);
  EXPECT_EQ(ds.sequences().front().name, "00");
  EXPECT_EQ(ds.scan_path(2), root / "sequences/00/velodyne/000002.bin");
  fs::remove(root / "sequences/00/calib.txt");
  EXPECT_THROW(KittiDataset::folder(root / "sequences" / "00"), IoError);
}

TEST(SampleTest, SampleShapesTargetsAndDeterminism) {
  const auto root = make_tree("samples", 1, 2);
  const auto ds = KittiDataset::odometry(root, {"00"});
  const SampleMaker maker(&ds, tiny_options());
  const Sample a = maker.make(1, 3), b = maker.make(1, 3), c = maker.make(1, 4);
  EXPECT_EQ(a.camera.sizes(), (std::vector<int64_t>{3, 16, 32}));
  EXPECT_EQ(a.lidar.sizes(), (std::vector<int64_t>{2, 16, 32}));
  EXPECT_EQ(a.points.sizes(), (std::vector<int64_t>{16, 3}));
  EXPECT_TRUE(torch::equal(a.camera, b.camera));
  EXPECT_TRUE(torch::equal(a.target, b.target));
  EXPECT_FALSE(torch::equal(a.target, c.target));  // a fresh deviation each epoch
  // T_init = dT * T_cam_lidar
  const auto expected = torch::matmul(a.target.to(torch::kFloat64), a.T_cam_lidar);
  EXPECT_TRUE(torch::allclose(a.T_init, expected, 0, 1e-6));
  // A fixed deviation replaces the random one.
  const auto fixed = geometry::pose_from_rt(Eigen::Matrix3d::Identity(), {0.1, 0, 0});
  EXPECT_NEAR(maker.make(0, 0, fixed).target[0][3].item<float>(), 0.1f, 1e-7);
}

TEST(SampleTest, ScalesImagesLargerThanThePaddedInputByTheOneRule) {
  // 64x32 images into a 32x32 padded input: scaled by 0.5 to 32x16 (fit_image), so the lower
  // half of the network image is padding, and the LiDAR image holds no return there.
  const auto root = make_tree("large", 1, 1);
  const auto ds = KittiDataset::odometry(root, {"00"});
  auto o = tiny_options();
  o.input.pad_width = 32;
  o.photometric.enabled = false;
  const SampleMaker maker(&ds, o);
  const Sample s = maker.make(0, 0);
  EXPECT_EQ(s.camera.sizes(), (std::vector<int64_t>{3, 16, 32}));
  const float padding = -kImageNetMean[0] / kImageNetStd[0];
  EXPECT_NEAR(s.camera[0].slice(0, 8, 16).max().item<float>(), padding, 1e-5);
  EXPECT_EQ(s.lidar.slice(1, 8, 16).abs().sum().item<float>(), 0.0f);
}

TEST(LoaderTest, SameBatchesWhateverTheWorkerCountAndResumable) {
  const auto root = make_tree("loader", 2, 5);
  const auto ds = KittiDataset::odometry(root, {"00", "01"});
  const SampleMaker maker(&ds, tiny_options());
  LoaderOptions lo;
  lo.batch_size = 3;
  std::vector<std::vector<int64_t>> runs;
  for (int workers : {0, 1, 3}) {
    lo.num_workers = workers;
    BatchLoader loader(&maker, lo);
    EXPECT_EQ(loader.batches_per_epoch(), 3);
    loader.start_epoch(2);
    Batch b;
    std::vector<int64_t> seen;
    torch::Tensor first_target;
    while (loader.next(&b)) {
      EXPECT_EQ(b.camera.size(0), 3);
      seen.insert(seen.end(), b.indices.begin(), b.indices.end());
    }
    runs.push_back(seen);
  }
  EXPECT_EQ(runs[0], runs[1]);
  EXPECT_EQ(runs[0], runs[2]);
  // Resuming at batch 2 yields exactly the tail of the epoch.
  lo.num_workers = 2;
  BatchLoader loader(&maker, lo);
  loader.start_epoch(2, 2);
  Batch b;
  ASSERT_TRUE(loader.next(&b));
  EXPECT_EQ(b.indices, std::vector<int64_t>(runs[0].begin() + 6, runs[0].begin() + 9));
  EXPECT_FALSE(loader.next(&b));
  // Two ranks split the batches without overlap.
  lo.world_size = 2;
  lo.rank = 1;
  BatchLoader shard(&maker, lo);
  EXPECT_EQ(shard.batches_per_epoch(), 1);
  shard.start_epoch(2);
  ASSERT_TRUE(shard.next(&b));
  EXPECT_EQ(b.indices, std::vector<int64_t>(runs[0].begin() + 3, runs[0].begin() + 6));
}

TEST(LoaderTest, WorkerErrorsReachTheConsumerNamingTheFrame) {
  const auto root = make_tree("broken", 1, 4);
  const auto ds = KittiDataset::odometry(root, {"00"});
  const SampleMaker maker(&ds, tiny_options());
  // Corrupt an image after indexing (same header size, garbage body).
  core::write_file_atomic(root / "sequences/00/image_2/000002.png",
                          core::read_file(root / "sequences/00/image_2/000002.png").substr(0, 40));
  LoaderOptions lo;
  lo.batch_size = 4;
  lo.shuffle = false;
  BatchLoader loader(&maker, lo);
  loader.start_epoch(0);
  Batch b;
  try {
    loader.next(&b);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("00/000002"));
  }
}

TEST(PerturbationFileTest, RoundTripAndDeterministicGeneration) {
  geometry::PerturbationRange range;
  const auto devs = io::generate_deviations(50, range, 123);
  const fs::path p = testutil::temp_dir() / "dev.csv";
  io::write_deviations(p, devs);
  const auto back = io::read_deviations(p);
  ASSERT_EQ(back.size(), 50u);
  for (size_t i = 0; i < devs.size(); ++i) {
    EXPECT_EQ(back[i].frame, static_cast<int64_t>(i));
    EXPECT_TRUE(back[i].dT.isApprox(devs[i].dT, 1e-11));
  }
  EXPECT_TRUE(io::generate_deviations(50, range, 123)[49].dT.isApprox(devs[49].dT, 0.0));
}

TEST(PerturbationFileTest, MalformedRowsNameFileAndLine) {
  const auto bad_header = testutil::write_temp_file("h.csv", "frame,tx\n");
  EXPECT_THROW(io::read_deviations(bad_header), FormatError);
  const auto bad_value = testutil::write_temp_file(
      "v.csv", "frame,tx_m,ty_m,tz_m,rx_rad,ry_rad,rz_rad\n0,0,0,0,0,0,0\n1,0,nan,0,0,0,0\n");
  try {
    io::read_deviations(bad_value);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr(bad_value.string() + ":3"));
  }
  const auto short_row =
      testutil::write_temp_file("s.csv", "frame,tx_m,ty_m,tz_m,rx_rad,ry_rad,rz_rad\n0,0,0\n");
  EXPECT_THROW(io::read_deviations(short_row), FormatError);
}

}  // namespace calibformer::dataset
