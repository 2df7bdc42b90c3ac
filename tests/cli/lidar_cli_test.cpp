// End-to-end tests of the LiDAR side: PCD folders, --images/--scans, sparse sensors, `check`,
// and bad point-cloud input (exit code, message, nothing written).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/io/kitti_calib.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

testutil::ProcessResult lidar_cli(const std::string& args) {
  return testutil::run_calibformer(args + " --threads 2");
}

nlohmann::json read_json(const fs::path& p) { return nlohmann::json::parse(std::ifstream(p)); }

/// A synthetic drive of `frames` frames of `lidar` (its sequence folder).
fs::path synthetic_drive(const std::string& name, const std::string& lidar, int frames) {
  const fs::path root = testutil::temp_dir() / name;
  if (!fs::exists(root / "sequences" / "00" / "calib.txt")) {
    const auto r = lidar_cli("synth --out " + root.string() + " --sequences 1 --frames " +
                             std::to_string(frames) + " --seed 11 --lidar " + lidar + " --quiet");
    EXPECT_EQ(r.exit_code, 0) << r.output;
  }
  return root / "sequences" / "00";
}

TEST(LidarCliTest, APcdFolderGivesTheOdometryLayoutsResult) {
  // Frames 0-3 of KITTI-360 as images/ and scans/ (binary_compressed PCD), each with times.txt;
  // frames 0-2 refined (frame 3 is frame 2's consecutive scan in both layouts).
  const fs::path dir = testutil::temp_dir() / "generic";
  fs::create_directories(dir / "images");
  fs::create_directories(dir / "velodyne");
  std::ifstream times_in(testutil::kitti360_sequence() / "times.txt");
  std::string times, line;
  for (int i = 0; i < 4 && std::getline(times_in, line); ++i) times += line + "\n";
  for (const char* n : {"000000", "000001", "000002", "000003"}) {
    fs::copy_file(testutil::kitti360_sequence() / "image_2" / (std::string(n) + ".png"),
                  dir / "images" / (std::string(n) + ".png"));
    fs::copy_file(testutil::kitti360_sequence() / "velodyne" / (std::string(n) + ".bin"),
                  dir / "velodyne" / (std::string(n) + ".bin"));
  }
  std::ofstream(dir / "images" / "times.txt") << times;
  std::ofstream(dir / "velodyne" / "times.txt") << times;
  auto r = lidar_cli("convert --scans " + (dir / "velodyne").string() +
                     " --to pcd --encoding "
                     "binary_compressed --out " +
                     (dir / "scans").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string start = " --calib " + (testutil::kitti360_sequence() / "calib.txt").string() +
                            " --perturb-t-cm 5 --perturb-r-deg 0.5 --seed 2";
  r = lidar_cli("refine --images " + (dir / "images").string() + " --scans " +
                (dir / "scans").string() + " --frames 0:3" + start + " --out " +
                (dir / "out_generic").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_THAT(r.output, HasSubstr("paired 3 frames by times.txt (largest gap 0.0 ms"));
  r = lidar_cli("refine --sequence " + testutil::kitti360_sequence().string() + " --frames 0:3" +
                start + " --out " + (dir / "out_odometry").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto a = read_json(dir / "out_generic" / "result.json");
  const auto b = read_json(dir / "out_odometry" / "result.json");
  EXPECT_EQ(a["T_cam_lidar"], b["T_cam_lidar"]);
  EXPECT_EQ(a["pairing"]["method"], "times.txt");
}

TEST(LidarCliTest, ASmallVlp16DriveIsRefined) {
  const fs::path seq = synthetic_drive("vlp16", "vlp16", 6);
  const fs::path out = testutil::temp_dir() / "vlp16_refined";
  const auto r = lidar_cli("refine --sequence " + seq.string() +
                           " --perturb-t-cm 5 --perturb-r-deg 0.5 "
                           "--seed 1 --deskew off --out " +
                           out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = read_json(out / "result.json");
  EXPECT_TRUE(j["determined"].get<bool>()) << j["determinacy"].dump();
  EXPECT_LT(j["errors_after"]["translation_cm"]["l2_mean"].get<double>(), 2.0) << j.dump();
  EXPECT_LT(j["errors_after"]["rotation_deg"]["geodesic_mean"].get<double>(), 0.1) << j.dump();
}

TEST(LidarCliTest, CheckSaysOkAtTheTruthAndDriftedWhenMoved) {
  const fs::path seq = synthetic_drive("check_drive", "hdl64", 6);
  const fs::path ok = testutil::temp_dir() / "check_ok";
  auto r = lidar_cli("check --sequence " + seq.string() + " --deskew off --out " + ok.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_json(ok / "check.json")["verdict"], "ok");
  EXPECT_TRUE(fs::exists(ok / "report.md"));
  EXPECT_TRUE(fs::exists(ok / "refine" / "overlay_result.png"));
  // Moved by 10 cm along camera x and 1 deg about camera y.
  geometry::Pose T = io::read_kitti_calib(seq / "calib.txt").T_cam_lidar;
  geometry::Pose dT = geometry::Pose::Identity();
  dT.linear() = Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  dT.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
  const fs::path init = testutil::temp_dir() / "moved.json";
  const Eigen::Matrix4d m = (dT * T).matrix();
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
  std::ofstream(init) << nlohmann::json{{"T_cam_lidar", rows}}.dump();
  const fs::path drifted = testutil::temp_dir() / "check_drifted";
  r = lidar_cli("check --sequence " + seq.string() + " --deskew off --init " + init.string() +
                " --out " + drifted.string());
  EXPECT_EQ(r.exit_code, 3) << r.output;
  const auto j = read_json(drifted / "check.json");
  EXPECT_EQ(j["verdict"], "drifted");
  EXPECT_NEAR(j["deviation_geodesic_deg"].get<double>(), 1.0, 0.1) << j.dump();
}

TEST(LidarCliTest, BadPointCloudsExitNonZeroAndWriteNothing) {
  const fs::path dir = testutil::temp_dir() / "bad_clouds";
  fs::create_directories(dir);
  const fs::path image = testutil::kitti360_sequence() / "image_2" / "000000.png";
  const std::string calib = " --calib " + (testutil::kitti360_sequence() / "calib.txt").string();
  std::ofstream(dir / "nox.pcd")
      << "FIELDS y z\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n";
  auto r = lidar_cli("refine --image " + image.string() + " --cloud " + (dir / "nox.pcd").string() +
                     calib + " --out " + (dir / "out1").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("nox.pcd: fields y z, expected x, y and z"));
  EXPECT_FALSE(fs::exists(dir / "out1"));
  // Images and scans whose times lie 2 s apart: nothing pairs.
  fs::create_directories(dir / "i");
  fs::create_directories(dir / "s");
  fs::copy_file(image, dir / "i" / "1500000000.000.png");
  fs::copy_file(testutil::kitti360_sequence() / "velodyne" / "000000.bin",
                dir / "s" / "1500000002.000.bin");
  r = lidar_cli("refine --images " + (dir / "i").string() + " --scans " + (dir / "s").string() +
                calib + " --out " + (dir / "out2").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("is 2000 ms away (more than --max-pair-gap-ms 50)"));
  EXPECT_FALSE(fs::exists(dir / "out2"));
}

}  // namespace
}  // namespace calibformer
