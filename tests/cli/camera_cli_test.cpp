// End-to-end tests of lens models, camera files and rigs through `calibformer refine`: a
// two-camera --rig run and its joint fit under the pair, and the bad inputs of camera files and
// rigs (message, exit code, nothing written).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/file_util.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/io/rig.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

/// A small synthetic rig, written once per process: the front pinhole camera and a fisheye
/// turned 60 deg to the right, 3 frames of 480 x 144 px.
fs::path small_rig() {
  static const fs::path root = [] {
    const fs::path out = testutil::temp_dir() / "small_rig";
    const auto r = testutil::run_calibformer(
        "synth --sequences 1 --frames 3 --width 480 --height 144 --seed 4 "
        "--rig-camera right:equidistant:60 --quiet --threads 2 --out " +
        out.string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return out / "sequences" / "00";
  }();
  return root;
}

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

geometry::Pose pose_of(const nlohmann::json& rows) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = rows[r][c].get<double>();
  }
  return geometry::pose_from_matrix(m);
}

/// The joint fit of a --fit-pairs run in `out` of small_rig(): one group of both cameras, whose
/// fitted extrinsics imply exactly the rig's pair, and rig.yaml holding the fit where the group
/// is consistent, else each camera's own estimate.
void expect_joint_fit(const fs::path& out) {
  const io::Rig input = io::read_rig(small_rig() / "rig.yaml");
  const auto j = nlohmann::json::parse(core::read_file(out / "result.json"));
  ASSERT_TRUE(j.contains("joint_fit")) << j.dump();
  const auto& fit = j["joint_fit"];
  ASSERT_EQ(fit["groups"].size(), 1U) << fit.dump();
  EXPECT_EQ(fit["groups"][0]["cameras"], nlohmann::json::array({"front", "right"}));
  ASSERT_EQ(fit["cameras"].size(), 2U);
  for (const auto& c : fit["cameras"]) ASSERT_TRUE(c["fitted"].get<bool>()) << c.dump();
  const geometry::Pose front = pose_of(fit["cameras"][0]["T_cam_lidar"]);
  const geometry::Pose right = pose_of(fit["cameras"][1]["T_cam_lidar"]);
  const geometry::Pose implied = right * front.inverse();
  EXPECT_LT((implied.matrix() - input.pairs[0].T_to_from.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  const io::Rig written = io::read_rig(out / "rig.yaml");
  const bool taken = fit["groups"][0]["consistent"].get<bool>();
  const geometry::Pose own =
      pose_of(nlohmann::json::parse(core::read_file(out / "front" / "result.json"))["T_cam_lidar"]);
  const geometry::Pose expected = taken ? front : own;
  EXPECT_LT(
      (written.cameras[0].calib.T_cam_lidar->matrix() - expected.matrix()).cwiseAbs().maxCoeff(),
      1e-9);
  EXPECT_THAT(core::read_file(out / "report.md"), HasSubstr("Joint fit under the pairs"));
}

TEST(CameraCliTest, ARigRunCalibratesEveryCameraChecksTheirPairAndFitsThemJointly) {
  const fs::path out = testutil::temp_dir() / "rig_out";
  const auto r =
      testutil::run_calibformer("refine --rig " + (small_rig() / "rig.yaml").string() +
                                " --fit-pairs --perturb-t-cm 3 --perturb-r-deg 0.3 --seed 2"
                                " --deskew off --threads 2 --out " +
                                out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* camera : {"front", "right"}) {
    EXPECT_TRUE(fs::exists(out / camera / "result.json")) << camera;
    EXPECT_TRUE(fs::exists(out / camera / "rig.yaml")) << camera;
  }
  const auto j = nlohmann::json::parse(core::read_file(out / "result.json"));
  ASSERT_EQ(j["cameras"].size(), 2U);
  for (const auto& c : j["cameras"]) {
    EXPECT_EQ(c["status"], "ok") << c.dump();
    // Each camera started 3 cm / 0.3 deg off on some axis; the result is nearer the truth.
    EXPECT_LT(c["errors"]["result_rotation_deg"].get<double>(),
              c["errors"]["start_rotation_deg"].get<double>())
        << c.dump();
  }
  ASSERT_EQ(j["pairs"].size(), 1U);
  EXPECT_EQ(j["pairs"][0]["from"], "front");
  EXPECT_EQ(j["pairs"][0]["to"], "right");
  EXPECT_LT(j["pairs"][0]["rotation_deg"].get<double>(), 0.5);
  // The written rig holds both cameras with their refined extrinsics, the lenses inline.
  const io::Rig rig = io::read_rig(out / "rig.yaml");
  ASSERT_EQ(rig.cameras.size(), 2U);
  EXPECT_EQ(rig.cameras[1].calib.camera.model(), camera::LensModel::kEquidistant);
  const std::string report = core::read_file(out / "report.md");
  EXPECT_THAT(report, HasSubstr("| [right](right/report.md) | equidistant | 3 |"));
  EXPECT_THAT(report, HasSubstr("Calibrated pairs"));
  expect_joint_fit(out);
}

TEST(CameraCliTest, ARigRunsItsWidestViewFirstAndReportsInTheRigsOrder) {
  // One camera at a time (--threads 1): the fisheye, listed second, is refined first.
  const fs::path out = testutil::temp_dir() / "rig_order_out";
  const auto r =
      testutil::run_calibformer("refine --rig " + (small_rig() / "rig.yaml").string() +
                                " --objective edges --perturb-t-cm 3 --perturb-r-deg 0.3 --seed 2"
                                " --deskew off --threads 1 --out " +
                                out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const size_t right = r.output.find("camera right done");
  const size_t front = r.output.find("camera front done");
  ASSERT_NE(right, std::string::npos) << r.output;
  ASSERT_NE(front, std::string::npos) << r.output;
  EXPECT_LT(right, front) << r.output;
  const auto j = nlohmann::json::parse(core::read_file(out / "result.json"));
  ASSERT_EQ(j["cameras"].size(), 2U);
  EXPECT_EQ(j["cameras"][0]["name"], "front");
  EXPECT_EQ(j["cameras"][1]["name"], "right");
}

TEST(CameraCliTest, FitPairsWithoutPairsOrWithoutARigIsRefused) {
  io::Rig rig = io::read_rig(small_rig() / "rig.yaml");
  rig.pairs.clear();
  const fs::path file = small_rig() / "rig_no_pairs.yaml";
  io::write_rig(file, rig);
  const fs::path out = testutil::temp_dir() / "rig_fit_refused";
  const auto r = testutil::run_calibformer("refine --rig " + file.string() + " --fit-pairs --out " +
                                           out.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--fit-pairs"));
  EXPECT_THAT(r.output, HasSubstr("no pairs"));
  EXPECT_FALSE(fs::exists(out));
  // Without --rig there is no rig to fit.
  const fs::path seq = small_rig();
  const auto single = testutil::run_calibformer("refine --sequence " + seq.string() +
                                                " --fit-pairs --out " + out.string());
  EXPECT_EQ(single.exit_code, 2) << single.output;
  EXPECT_THAT(single.output, HasSubstr("--fit-pairs: only with --rig"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(CameraCliTest, CheckOfARigGivesEachCameraAVerdictAndTheRigTheWorst) {
  // Three 480x144 frames determine each camera to about 2-3 cm / 0.1 deg (their 1-sigma),
  // too coarse for the default 4 cm / 0.35 deg: the thresholds here are twice as wide, so that
  // the verdicts, not the sigma's gate, are under test.
  const std::string thresholds = " --drift-t-cm 8 --drift-r-deg 0.7";
  const fs::path ok = testutil::temp_dir() / "rig_check_ok";
  auto r = testutil::run_calibformer("check --rig " + (small_rig() / "rig.yaml").string() +
                                     thresholds + " --deskew off --threads 2 --out " + ok.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto j = nlohmann::json::parse(core::read_file(ok / "check.json"));
  EXPECT_EQ(j["verdict"], "ok");
  ASSERT_EQ(j["cameras"].size(), 2U);
  for (const char* camera : {"front", "right"}) {
    EXPECT_TRUE(fs::exists(ok / camera / "check.json")) << camera;
    EXPECT_TRUE(fs::exists(ok / camera / "refine" / "result.json")) << camera;
  }
  // The right camera's calibration moved by 10 cm along camera x and 1 deg about camera y.
  io::Rig rig = io::read_rig(small_rig() / "rig.yaml");
  geometry::Pose dT = geometry::Pose::Identity();
  dT.linear() = Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  dT.translation() = Eigen::Vector3d(0.1, 0.0, 0.0);
  for (auto& cam : rig.cameras) {
    cam.calib_file.clear();  // inline, as the moved one must be
    cam.calib.format = io::CameraCalibFormat::kRig;
  }
  ASSERT_TRUE(rig.cameras[1].calib.T_cam_lidar.has_value());
  rig.cameras[1].calib.T_cam_lidar = dT * *rig.cameras[1].calib.T_cam_lidar;
  const fs::path moved = small_rig() / "rig_moved.yaml";
  io::write_rig(moved, rig);
  const fs::path drifted = testutil::temp_dir() / "rig_check_drifted";
  r = testutil::run_calibformer("check --rig " + moved.string() + thresholds +
                                " --deskew off --threads 2 --out " + drifted.string());
  EXPECT_EQ(r.exit_code, 3) << r.output;
  j = nlohmann::json::parse(core::read_file(drifted / "check.json"));
  EXPECT_EQ(j["verdict"], "drifted");
  EXPECT_EQ(j["cameras"][0]["verdict"], "ok") << j.dump();
  EXPECT_EQ(j["cameras"][1]["verdict"], "drifted") << j.dump();
  EXPECT_NEAR(j["cameras"][1]["deviation_geodesic_deg"].get<double>(), 1.0, 0.15) << j.dump();
  EXPECT_THAT(core::read_file(drifted / "report.md"),
              HasSubstr("| [right](right/report.md) | drifted |"));
  // --init names one pose, a rig has one a camera: refused, nothing written.
  const fs::path refused = testutil::temp_dir() / "rig_check_init";
  r = testutil::run_calibformer("check --rig " + moved.string() + " --init /dev/null --out " +
                                refused.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("--init: not with --rig"));
  EXPECT_FALSE(fs::exists(refused));
}

TEST(CameraCliTest, AFisheyeCalibrationOfAnotherImageSizeIsRefusedNamingBoth) {
  // The rig's fisheye calibration (480 x 144) given for a KITTI-360 image (1408 x 376).
  const fs::path calib = testutil::temp_dir() / "fisheye.yaml";
  write_text(calib,
             "cam0:\n  camera_model: pinhole\n  intrinsics: [152.8, 152.8, 239.5, 71.5]\n"
             "  distortion_model: equidistant\n  distortion_coeffs: [0.02, -0.005, 0.001, 0]\n"
             "  resolution: [480, 144]\n");
  const fs::path seq = testutil::kitti360_sequence();
  const fs::path out = testutil::temp_dir() / "never_size";
  const auto r = testutil::run_calibformer(
      "refine --image " + (seq / "image_2" / "000000.png").string() + " --cloud " +
      (seq / "velodyne" / "000000.bin").string() + " --calib " + calib.string() +
      " --init /dev/null --out " + out.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr(calib.string()));
  EXPECT_THAT(r.output, HasSubstr("1408x376"));
  EXPECT_THAT(r.output, HasSubstr("480x144"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(CameraCliTest, BadCameraFilesAndRigsExitNonZeroNamingTheFileAndKey) {
  const fs::path image = small_rig() / "image_2" / "000000.png";
  const fs::path cloud = small_rig() / "velodyne" / "000000.bin";
  struct Case {
    std::string name, file, text;
    std::vector<std::string> expected;  ///< substrings of the message
    bool rig;
  };
  const std::vector<Case> cases = {
      {"unknown distortion model",
       "ros.yaml",
       "image_width: 480\nimage_height: 144\ncamera_name: c\ncamera_matrix:\n  rows: 3\n"
       "  cols: 3\n  data: [300, 0, 240, 0, 300, 72, 0, 0, 1]\ndistortion_model: fisheye62\n"
       "distortion_coefficients:\n  rows: 1\n  cols: 4\n  data: [0, 0, 0, 0]\n",
       {"distortion_model", "fisheye62", "plumb_bob"},
       false},
      {"coefficients of the wrong count",
       "kalibr.yaml",
       "cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 240, 72]\n"
       "  distortion_model: radtan\n  distortion_coeffs: [0.1, 0.01, 0.001]\n"
       "  resolution: [480, 144]\n",
       {"distortion_coeffs", "3"},
       false},
      {"a rig camera without an extrinsic",
       "rig.yaml",
       "cameras:\n  - name: front\n    images: " + (small_rig() / "image_2").string() +
           "\n    model: pinhole\n    size: [480, 144]\n    intrinsics: [300, 300, 240, 72]\n"
           "lidar:\n  scans: " +
           (small_rig() / "velodyne").string() + "\n",
       {"front", "T_cam_lidar"},
       true},
  };
  for (const auto& c : cases) {
    const fs::path file = testutil::temp_dir() / "bad_camera" / c.file;
    write_text(file, c.text);
    const fs::path out = testutil::temp_dir() / ("never_" + std::to_string(&c - cases.data()));
    const std::string frames = c.rig ? "--rig " + file.string()
                                     : "--image " + image.string() + " --cloud " + cloud.string() +
                                           " --calib " + file.string();
    const auto r = testutil::run_calibformer("refine " + frames + " --out " + out.string());
    EXPECT_NE(r.exit_code, 0) << c.name;
    EXPECT_THAT(r.output, HasSubstr(file.string())) << c.name;
    for (const auto& e : c.expected) EXPECT_THAT(r.output, HasSubstr(e)) << c.name;
    EXPECT_FALSE(fs::exists(out)) << c.name;
  }
}

}  // namespace
}  // namespace calibformer
