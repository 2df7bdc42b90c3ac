// End to end: `calibformer calibrate` with a tiny checkpoint trained here on a tiny synthetic
// drive; its outputs, and its bad inputs (exit codes, messages, nothing written).
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/calibrate/calibrate.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

testutil::ProcessResult run(const std::string& args) { return testutil::run_calibformer(args); }

/// Two synthetic sequences (00 trains, 01 is held out) and a tiny checkpoint trained on 00.
struct Setup {
  fs::path data, checkpoint;
};

const Setup& setup() {
  static const Setup s = [] {
    Setup out;
    out.data = testutil::temp_dir() / "calibrate_data";
    auto r = run("synth --out " + out.data.string() + " --sequences 2 --frames 8 --seed 41");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    const fs::path runs = testutil::temp_dir() / "calibrate_run";
    r = run("train --config " + (testutil::source_dir() / "configs/tiny.yaml").string() +
            " --data " + out.data.string() + " --out " + runs.string() +
            " --preset synthetic --max-steps 4 --threads 2 --set train.batch_size=2");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    out.checkpoint = runs / "last.pt";
    return out;
  }();
  return s;
}

fs::path held_out() { return setup().data / "sequences" / "01"; }

TEST(CalibrateCliTest, ARigRunTakesEveryCameraThroughTheNetworkAndTheRefinement) {
  // A front pinhole and a fisheye turned 60 deg right: the network sees the fisheye through
  // its virtual pinhole, the refinement through its lens, and the two are fitted jointly.
  const fs::path data = testutil::temp_dir() / "calibrate_rig";
  auto r = run("synth --out " + data.string() +
               " --sequences 1 --frames 3 --width 480 "
               "--height 144 --seed 5 --rig-camera right:equidistant:60 --quiet --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path out = testutil::temp_dir() / "calibrated_rig";
  r = run("calibrate --checkpoint " + setup().checkpoint.string() + " --rig " +
          (data / "sequences" / "00" / "rig.yaml").string() +
          " --fit-pairs --perturb-t-cm 3 --perturb-r-deg 0.3 --seed 3 --deskew off --threads 2"
          " --out " +
          out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(out / "result.json"));
  ASSERT_EQ(j["cameras"].size(), 2u);
  // --fit-pairs fits the pair jointly, as refine does (camera_cli_test.cpp).
  ASSERT_TRUE(j.contains("joint_fit")) << j.dump();
  EXPECT_EQ(j["joint_fit"]["cameras"].size(), 2u);
  for (const auto& c : j["cameras"]) EXPECT_EQ(c["status"], "ok") << c.dump();
  for (const char* camera : {"front", "right"}) {
    const auto cj = nlohmann::json::parse(std::ifstream(out / camera / "result.json"));
    ASSERT_GE(cj["stages"].size(), 3u) << camera;
    EXPECT_EQ(cj["stages"][1]["name"], "network 1") << camera;
  }
  EXPECT_EQ(j["pairs"].size(), 1u);
  EXPECT_TRUE(fs::exists(out / "rig.yaml"));
}

TEST(CalibrateCliTest, FromFiveCentimetresEndsTwiceCloserWithEveryOutput) {
  const fs::path out = testutil::temp_dir() / "calibrated";
  const auto r = run("calibrate --checkpoint " + setup().checkpoint.string() + " --sequence " +
                     held_out().string() +
                     " --perturb-t-cm 5 --perturb-r-deg 0.5 --seed 3 "
                     "--deskew off --threads 2 --out " +
                     out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"calib.txt", "result.json", "report.md", "overlay_start.png",
                        "overlay_result.png", "overlay_truth.png"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const auto calib = io::read_kitti_calib(out / "calib.txt");
  const auto j = nlohmann::json::parse(std::ifstream(out / "result.json"));
  for (const char* key :
       {"T_cam_lidar", "t_m", "q_wxyz", "euler_deg", "sigma_cm", "sigma_deg", "score_before",
        "score_after", "kept_start", "frames_used", "frames_rejected", "timings_s", "peak_rss_mb",
        "errors_before", "errors_after", "stages", "checkpoints"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  ASSERT_EQ(j["stages"].size(), 4u);  // start, network 1, fusion 1, refine
  EXPECT_EQ(j["stages"][0]["name"], "start");
  EXPECT_EQ(j["stages"][1]["name"], "network 1");
  EXPECT_EQ(j["stages"][2]["name"], "fusion 1");
  EXPECT_EQ(j["stages"][3]["name"], "refine");
  for (const auto& stage : j["stages"]) {
    EXPECT_TRUE(stage.contains("score") && stage.contains("seconds") && stage.contains("errors"))
        << stage["name"];
  }
  EXPECT_TRUE(j["stages"][2].contains("spread_cm"));
  const geometry::Pose T = io::read_pose_json(out / "result.json");
  EXPECT_TRUE(T.isApprox(calib.T_cam_lidar, 1e-9));
  // The truth is the sequence's calibration; the start is the same seeded deviation of it.
  const auto truth = io::read_kitti_calib(held_out() / "calib.txt").T_cam_lidar;
  geometry::PerturbationRange range;
  range.max_translation_m = 0.05;
  range.max_rotation_rad = 0.5 * M_PI / 180.0;
  const auto before =
      geometry::pose_error(geometry::sample_perturbation(range, 3, 0) * truth, truth);
  const auto after = geometry::pose_error(T, truth);
  EXPECT_LT(after.translation_l2_cm, 0.5 * before.translation_l2_cm);
  EXPECT_LT(after.geodesic_deg, 0.5 * before.geodesic_deg);
  EXPECT_GE(j["score_after"].get<double>(), j["score_before"].get<double>());
  EXPECT_THAT(
      std::string(std::istreambuf_iterator<char>(std::ifstream(out / "report.md").rdbuf()), {}),
      HasSubstr("| fusion 1 |"));
}

TEST(CalibrateCliTest, WithoutRefinementTheNetworkStagesGiveTheResult) {
  const fs::path out = testutil::temp_dir() / "calibrated_no_refine";
  const auto r = run("calibrate --checkpoint " + setup().checkpoint.string() + "," +
                     setup().checkpoint.string() + " --sequence " + held_out().string() +
                     " --frames 0:3 --refine off --objective edges --deskew off --threads 2 "
                     "--bound-t-cm 60 --bound-r-deg 6 --out " +
                     out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(out / "result.json"));
  EXPECT_DOUBLE_EQ(j["bounds"]["t_cm"].get<double>(), 60.0);  // what a refinement would use
  EXPECT_DOUBLE_EQ(j["bounds"]["r_deg"].get<double>(), 6.0);
  EXPECT_EQ(j["stages"].size(), 5u);  // start, then network and fusion for each stage
  EXPECT_FALSE(j["refine"].get<bool>());
  EXPECT_FALSE(j.contains("errors_before"));  // no truth given
}

TEST(CalibrateCliTest, AFusedEstimateBeyondTheCheckpointsTrainingRangeIsNotTaken) {
  // A checkpoint trained for +-1 mm / +-0.01 deg: any correction the tiny network makes is
  // beyond that, so its fused estimate must not go on, whatever its score.
  const fs::path narrow = testutil::temp_dir() / "calibrate_run_narrow";
  auto r = run("train --config " + (testutil::source_dir() / "configs/tiny.yaml").string() +
               " --data " + setup().data.string() + " --out " + narrow.string() +
               " --preset synthetic --max-steps 1 --threads 2 --set train.batch_size=2"
               " --set data.max_translation_m=0.001 --set data.max_rotation_deg=0.01");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path out = testutil::temp_dir() / "calibrated_beyond_range";
  r = run("calibrate --checkpoint " + (narrow / "last.pt").string() + " --sequence " +
          held_out().string() +
          " --frames 0:3 --refine off --objective edges --deskew off "
          "--perturb-t-cm 5 --perturb-r-deg 0.5 --threads 2 --out " +
          out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("its checkpoint was trained for"));
  const auto j = nlohmann::json::parse(std::ifstream(out / "result.json"));
  ASSERT_EQ(j["stages"].size(), 3u);
  EXPECT_TRUE(j["stages"][2]["kept_previous"].get<bool>());
  EXPECT_TRUE(j["kept_start"].get<bool>());  // nothing was taken: the start is the result
  const auto calib = io::read_kitti_calib(out / "calib.txt");
  const auto T_start = io::read_kitti_calib(held_out() / "calib.txt").T_cam_lidar;
  geometry::PerturbationRange range;
  range.max_translation_m = 0.05;
  range.max_rotation_rad = 0.5 * M_PI / 180.0;
  EXPECT_TRUE(
      calib.T_cam_lidar.isApprox(geometry::sample_perturbation(range, 0, 0) * T_start, 1e-9));
}

TEST(CalibrateCliTest, ACheckpointThatDoesNotLoadExitsTwoAndWritesNothing) {
  const fs::path bad = testutil::temp_dir() / "not_a_checkpoint.pt";
  std::ofstream(bad) << "PK\x03\x04 this is not a zip archive";
  const fs::path out = testutil::temp_dir() / "calibrated_bad_checkpoint";
  for (const std::string& ckpt : {bad.string(), (testutil::temp_dir() / "missing.pt").string()}) {
    const auto r = run("calibrate --checkpoint " + ckpt + " --sequence " + held_out().string() +
                       " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, HasSubstr("--checkpoint"));
    EXPECT_THAT(r.output, HasSubstr(ckpt));
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(CalibrateCliTest, BadBoundsAndPassesExitTwoAndWriteNothing) {
  // The flags are checked before the checkpoint is read, so none is trained for this.
  const fs::path out = testutil::temp_dir() / "calibrated_bad_bounds";
  for (const auto& [flags, message] :
       {std::pair<std::string, std::string>{"--bound-t-cm -5",
                                            "--bound-t-cm -5: expected a value "
                                            "in (0, 500]"},
        {"--bound-r-deg 90", "--bound-r-deg 90: expected a value in (0, 45]"},
        {"--iterations 0", "--iterations 0: expected 1 to 100"},
        {"--batch-size 0", "--batch-size 0: expected 1 to 4096"}}) {
    const auto r =
        run("calibrate --checkpoint unread.pt --sequence " +
            (testutil::temp_dir() / "unread").string() + " " + flags + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, HasSubstr(message));
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(CalibrateCliTest, StagesWithContradictingInputSizesExitTwo) {
  const fs::path other = testutil::temp_dir() / "calibrate_run_wide";
  auto r = run("train --config " + (testutil::source_dir() / "configs/tiny.yaml").string() +
               " --data " + setup().data.string() + " --out " + other.string() +
               " --preset synthetic --max-steps 1 --threads 2 --set train.batch_size=2"
               " --set input.net_width=256");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path out = testutil::temp_dir() / "calibrated_contradicting";
  r = run("calibrate --checkpoint " + setup().checkpoint.string() + "," +
          (other / "last.pt").string() + " --sequence " + held_out().string() + " --out " +
          out.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("stage 2"));
  EXPECT_THAT(r.output, HasSubstr("256x64"));
  EXPECT_THAT(r.output, HasSubstr("128x64"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(CalibrateCliTest, ANuscenesFileReadAsKittiIsRejectedNamingTheFormat) {
  // A nuScenes .pcd.bin of the held-out frame's returns (20-byte records, 8 points a multiple of
  // 4 so that the size also fits 16-byte records).
  const auto scan =
      dataset::points_tensor(io::read_velodyne_bin(held_out() / "velodyne" / "000000.bin"));
  const int64_t n = scan.size(0) / 4 * 4;
  const fs::path cloud = testutil::temp_dir() / "frame.pcd.bin";
  {
    std::ofstream f(cloud, std::ios::binary);
    const auto a = scan.accessor<float, 2>();
    for (int64_t i = 0; i < n; ++i) {
      const float rec[5] = {a[i][0], a[i][1], a[i][2], a[i][3] * 255.0f,
                            static_cast<float>(i % 32)};
      f.write(reinterpret_cast<const char*>(rec), sizeof(rec));
    }
  }
  const std::string common = " --checkpoint " + setup().checkpoint.string() + " --image " +
                             (held_out() / "image_2" / "000000.png").string() + " --cloud " +
                             cloud.string() + " --calib " + (held_out() / "calib.txt").string();
  const fs::path out = testutil::temp_dir() / "calibrated_nuscenes_as_kitti";
  auto r = run("calibrate" + common + " --cloud-format kitti --out " + out.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(cloud.string()));
  EXPECT_THAT(r.output, HasSubstr("--cloud-format nuscenes"));
  EXPECT_FALSE(fs::exists(out));
  // Read by its suffix, the same file calibrates.
  r = run("calibrate" + common + " --refine off --threads 2 --out " + out.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "calib.txt"));
}

}  // namespace
}  // namespace calibformer

namespace calibformer {
namespace {

TEST(CalibrateCliTest, TheHelpShowsTheDefaultsOfCalibrateOptions) {
  const auto r = testutil::run_shell(testutil::calibformer_binary() + " calibrate --help");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const calibrate::CalibrateOptions defaults;
  for (const auto& [flag, value] :
       {std::pair<std::string, int64_t>{"--iterations", defaults.network.iterations},
        std::pair<std::string, int64_t>{"--batch-size", defaults.batch_size}}) {
    const std::string line = testutil::help_line(r.output, flag);
    ASSERT_FALSE(line.empty()) << flag;
    EXPECT_THAT(line, ::testing::HasSubstr("=" + std::to_string(value) + " ")) << line;
  }
}

}  // namespace
}  // namespace calibformer
