// End-to-end tests of `calibformer refine`: outputs, bad frames, exit codes and messages.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/file_util.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"

#include "testutil/processes.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

testutil::ProcessResult refine(const std::string& args) {
  return testutil::run_shell(testutil::calibformer_binary() + " refine " + args);
}

/// A sequence folder with frames 0-2 of KITTI-360 and eight bad frames after them.
fs::path sequence_with_bad_frames() {
  const fs::path seq = testutil::temp_dir() / "bad_frames" / "sequences" / "00";
  fs::create_directories(seq / "image_2");
  fs::create_directories(seq / "velodyne");
  fs::copy_file(testutil::kitti360_sequence() / "calib.txt", seq / "calib.txt");
  for (const char* n : {"000000", "000001", "000002"}) {
    fs::copy_file(testutil::kitti360_sequence() / "image_2" / (std::string(n) + ".png"),
                  seq / "image_2" / (std::string(n) + ".png"));
    fs::copy_file(testutil::kitti360_sequence() / "velodyne" / (std::string(n) + ".bin"),
                  seq / "velodyne" / (std::string(n) + ".bin"));
  }
  const fs::path image = testutil::kitti360_sequence() / "image_2" / "000003.png";
  const fs::path cloud = testutil::kitti360_sequence() / "velodyne" / "000003.bin";
  // 000003: truncated scan; 000004: no image; 000005: all-black image; 000006: no return in view;
  // 000007: a saturated (uniform white) image; 000008: an image of another camera's size.
  fs::copy_file(image, seq / "image_2" / "000003.png");
  std::ofstream(seq / "velodyne" / "000003.bin", std::ios::binary) << std::string(100, '\1');
  fs::copy_file(cloud, seq / "velodyne" / "000004.bin");
  io::write_image_rgb(seq / "image_2" / "000005.png", cv::Mat::zeros(376, 1408, CV_8UC3));
  fs::copy_file(cloud, seq / "velodyne" / "000005.bin");
  fs::copy_file(image, seq / "image_2" / "000006.png");
  auto behind = io::read_velodyne_bin(cloud);
  for (int64_t i = 0; i < behind.size(); ++i) {  // every return behind the car
    behind.data()[4 * i] = -std::fabs(behind.data()[4 * i]);
  }
  io::write_velodyne_bin(seq / "velodyne" / "000006.bin", behind);
  io::write_image_rgb(seq / "image_2" / "000007.png",
                      cv::Mat(376, 1408, CV_8UC3, cv::Scalar::all(255)));
  fs::copy_file(cloud, seq / "velodyne" / "000007.bin");
  cv::Mat other;
  cv::resize(io::read_image_rgb(image), other, cv::Size(1241, 376));
  io::write_image_rgb(seq / "image_2" / "000008.png", other);
  fs::copy_file(cloud, seq / "velodyne" / "000008.bin");
  // 000009: every return at one point; 000010: the scan in millimetres.
  for (const char* n : {"000009", "000010"}) {
    fs::copy_file(image, seq / "image_2" / (std::string(n) + ".png"));
  }
  auto one_point = io::read_velodyne_bin(cloud);
  for (int64_t i = 0; i < one_point.size(); ++i) {
    float* p = one_point.data() + 4 * i;
    p[0] = 8.0f;
    p[1] = 0.5f;
    p[2] = -1.0f;
  }
  io::write_velodyne_bin(seq / "velodyne" / "000009.bin", one_point);
  auto millimetres = io::read_velodyne_bin(cloud);
  for (int64_t i = 0; i < millimetres.size(); ++i) {
    for (int c = 0; c < 3; ++c) millimetres.data()[4 * i + c] *= 1000.0f;
  }
  io::write_velodyne_bin(seq / "velodyne" / "000010.bin", millimetres);
  return seq;
}

/// Every bad frame of sequence_with_bad_frames() is named in the command's output, with why.
void expect_bad_frames_named(const std::string& output, const fs::path& seq) {
  EXPECT_THAT(output, HasSubstr("000003.bin"));
  EXPECT_THAT(output, HasSubstr("multiple of 16"));
  EXPECT_THAT(output, HasSubstr("missing " + (seq / "image_2" / "000004.png").string()));
  EXPECT_THAT(output, HasSubstr("all-black image"));
  EXPECT_THAT(output, HasSubstr("000007.png: uniform image (every value within 255 to 255)"));
  EXPECT_THAT(output, HasSubstr("frame 000008 skipped: image is 1241x376 px, the other frames' "
                                "1408x376 px: one calibration describes one camera"));
  EXPECT_THAT(output, HasSubstr("0 LiDAR points in view"));
  EXPECT_THAT(output, HasSubstr("000009.bin: all "));
  EXPECT_THAT(output, HasSubstr("returns lie within a 0 m box, expected a LiDAR sweep"));
  EXPECT_THAT(output, HasSubstr("000010.bin: point "));
  EXPECT_THAT(output, HasSubstr("expected coordinates within +-1000 m (a scan in metres)"));
}

/// result.json of the run below: every key, the trial's settings, and its de-skewing.
void expect_result_json(const nlohmann::json& j) {
  for (const char* key :
       {"T_cam_lidar", "t_m", "q_wxyz", "euler_deg", "sigma_cm", "sigma_deg", "score_before",
        "score_after", "kept_start", "frames_used", "frames_rejected", "timings_s", "peak_rss_mb",
        "errors_before", "errors_after", "translation_refined", "at_bound", "bounds"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["perturbation"]["seed"], 2);  // the trial can be repeated from result.json
  EXPECT_DOUBLE_EQ(j["perturbation"]["t_cm"].get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(j["perturbation"]["r_deg"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["bounds"]["t_cm"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(j["bounds"]["r_deg"].get<double>(), 3.0);
  EXPECT_EQ(j["frames_used"].size(), 3u);
  EXPECT_EQ(j["frames_rejected"].size(), 8u);
  EXPECT_EQ(j["rounds"], 2);  // below 10 frames the search runs a second round
  EXPECT_TRUE(j["errors_after"]["translation_cm"].contains("mean"));
  EXPECT_TRUE(j["errors_after"]["rotation_deg"].contains("geodesic_mean"));
  EXPECT_GE(j["score_after"].get<double>(), j["score_before"].get<double>());
  EXPECT_NEAR(j["lidar_elevation_offset_deg"].get<double>(), 0.3, 1e-12);
  EXPECT_EQ(j["deskew"]["mode"], "auto");
  for (const auto& m : j["deskew"]["frames"]) {
    // Real KITTI-360 scans are stored as swept: de-skewed (where the consecutive scan is
    // readable), none taken for compensated.
    if (m["note"].get<std::string>().empty()) {
      EXPECT_TRUE(m["deskewed"].get<bool>()) << m.dump();
    }
    EXPECT_FALSE(m["already_compensated"].get<bool>()) << m.dump();
    EXPECT_TRUE(m["seam_step_m"].is_number()) << m.dump();
  }
}

TEST(RefineCliTest, WritesEveryOutputAndSkipsBadFramesNamingThem) {
  const fs::path seq = sequence_with_bad_frames();
  const fs::path out = testutil::temp_dir() / "refined";
  const auto r = refine("--sequence " + seq.string() +
                        " --perturb-t-cm 5 --perturb-r-deg 0.5 "
                        "--seed 2 --objective edges --lidar-elevation-offset-deg 0.3 --out " +
                        out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  expect_bad_frames_named(r.output, seq);
  for (const char* f : {"calib.txt", "result.json", "report.md", "overlay_start.png",
                        "overlay_result.png", "overlay_truth.png"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  // calib.txt reads back in the input's (odometry) format with the result's extrinsic.
  const auto calib = io::read_kitti_calib(out / "calib.txt");
  EXPECT_EQ(calib.format, io::CalibFormat::kOdometry);
  expect_result_json(nlohmann::json::parse(std::ifstream(out / "result.json")));
  const geometry::Pose T = io::read_pose_json(out / "result.json");  // valid as --init
  EXPECT_TRUE(T.isApprox(calib.T_cam_lidar, 1e-9));
  EXPECT_THAT(core::read_file(out / "report.md"), HasSubstr("elevation was raised by 0.3 deg"));
  // The output folder is not replaced without --force.
  const auto again = refine("--sequence " + seq.string() + " --out " + out.string());
  EXPECT_EQ(again.exit_code, 2) << again.output;
  EXPECT_THAT(again.output, HasSubstr("--force"));
  EXPECT_TRUE(fs::exists(out / "result.json"));
}

TEST(RefineCliTest, TheBoundFlagsLimitTheChange) {
  // One frame from 0.5 deg off with the rotation bounded to 0.05 deg per axis: the result turns
  // from the start by at most that about each axis, and says it ended on the bound.
  const fs::path out = testutil::temp_dir() / "refined_bounded";
  const auto r =
      refine("--image " + (testutil::kitti360_sequence() / "image_2" / "000010.png").string() +
             " --cloud " + (testutil::kitti360_sequence() / "velodyne" / "000010.bin").string() +
             " --calib " + (testutil::kitti360_sequence() / "calib.txt").string() +
             " --perturb-t-cm 5 --perturb-r-deg 0.5 --seed 4 --objective edges"
             " --bound-t-cm 2 --bound-r-deg 0.05 --determinacy off --out " +
             out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(out / "result.json"));
  EXPECT_DOUBLE_EQ(j["bounds"]["t_cm"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["bounds"]["r_deg"].get<double>(), 0.05);
  ASSERT_FALSE(j["kept_start"].get<bool>()) << "the result must differ from the start";
  EXPECT_TRUE(j["at_bound"].get<bool>());
  const geometry::Pose T = io::read_pose_json(out / "result.json");
  const fs::path start = testutil::write_temp_file("bounded_start.json", j["start"].dump());
  const geometry::Pose T_start = io::read_pose_json(start);
  // T = exp(xi) * T_start: the rotation part of xi is the turn from the start's rotation.
  const Eigen::AngleAxisd turn(T.linear() * T_start.linear().transpose());
  const Eigen::Vector3d phi_deg = turn.angle() * turn.axis() * 180.0 / M_PI;
  EXPECT_LE(phi_deg.cwiseAbs().maxCoeff(), 0.05 + 1e-6) << phi_deg.transpose();
  EXPECT_GT(phi_deg.cwiseAbs().maxCoeff(), 0.04) << "the bound should have been reached";
}

TEST(RefineCliTest, AHeldTranslationsUncertaintyEntersTheRotationsSigma) {
  // One frame: the translation is held, and the rotation's sigma allows for the start
  // translation's 1-sigma, 3 cm by default, or as the flag says; 0 leaves that part out.
  const std::string frame =
      "--image " + (testutil::kitti360_sequence() / "image_2" / "000010.png").string() +
      " --cloud " + (testutil::kitti360_sequence() / "velodyne" / "000010.bin").string() +
      " --calib " + (testutil::kitti360_sequence() / "calib.txt").string() +
      " --perturb-t-cm 5 --perturb-r-deg 0.5 --seed 4 --objective edges --hops off"
      " --determinacy off";
  auto run = [&](const std::string& name, const std::string& flag) {
    const fs::path out = testutil::temp_dir() / name;
    const auto r = refine(frame + flag + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return std::pair{nlohmann::json::parse(std::ifstream(out / "result.json")),
                     core::read_file(out / "report.md")};
  };
  const auto [held, held_report] = run("held_sigma_default", "");
  const auto [wide, wide_report] = run("held_sigma_wide", " --held-translation-sigma-cm 10");
  const auto [conditional, conditional_report] =
      run("held_sigma_zero", " --held-translation-sigma-cm 0");
  ASSERT_FALSE(held["kept_start"].get<bool>());
  EXPECT_DOUBLE_EQ(held["uncertainty"]["held_translation_sigma_cm"].get<double>(), 3.0);
  EXPECT_THAT(held_report, HasSubstr("allows for a start translation of 3 cm 1-sigma"));
  EXPECT_FALSE(conditional["uncertainty"].contains("held_translation_sigma_cm"));
  for (const char* axis : {"roll", "pitch", "yaw"}) {
    const double with = held["sigma_deg"][axis].get<double>();
    const double part = held["uncertainty"]["held_translation_deg"][axis].get<double>();
    const double without = conditional["sigma_deg"][axis].get<double>();
    EXPECT_NEAR(with, std::hypot(without, part), 1e-9) << axis;
    EXPECT_NEAR(wide["uncertainty"]["held_translation_deg"][axis].get<double>(), part * 10 / 3,
                1e-9)
        << axis;
  }
  EXPECT_TRUE(held["sigma_cm"]["x"].is_null());  // the held translation has no sigma
}

TEST(RefineCliTest, NoUsableFrameExitsOneAndWritesNothing) {
  const fs::path black = testutil::temp_dir() / "black.png";
  io::write_image_rgb(black, cv::Mat::zeros(376, 1408, CV_8UC3));
  const fs::path out = testutil::temp_dir() / "never";
  const auto r =
      refine("--image " + black.string() + " --cloud " +
             (testutil::kitti360_sequence() / "velodyne" / "000000.bin").string() + " --calib " +
             (testutil::kitti360_sequence() / "calib.txt").string() + " --out " + out.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr(black.string()));
  EXPECT_THAT(r.output, HasSubstr("no usable frame"));
  EXPECT_FALSE(fs::exists(out));
  const auto missing =
      refine("--image /nonexistent/a.png --cloud /nonexistent/a.bin --calib " +
             (testutil::kitti360_sequence() / "calib.txt").string() + " --out " + out.string());
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_THAT(missing.output, HasSubstr("/nonexistent/a.png"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(RefineCliTest, ACalibrationOfAnotherCameraIsNamedNotTheScan) {
  // The principal point of P2 moved far outside the 1408 x 376 image.
  std::ifstream in(testutil::kitti360_sequence() / "calib.txt");
  std::string text, line;
  while (std::getline(in, line)) {
    if (line.rfind("P2:", 0) == 0) {
      std::istringstream numbers(line.substr(3));
      std::vector<std::string> v((std::istream_iterator<std::string>(numbers)),
                                 std::istream_iterator<std::string>());
      v[2] = "1e9";
      line = "P2:";
      for (const auto& x : v) line += " " + x;
    }
    text += line + "\n";
  }
  const fs::path calib = testutil::write_temp_file("other_camera.txt", text);
  const fs::path out = testutil::temp_dir() / "never_other_camera";
  const auto r =
      refine("--image " + (testutil::kitti360_sequence() / "image_2" / "000000.png").string() +
             " --cloud " + (testutil::kitti360_sequence() / "velodyne" / "000000.bin").string() +
             " --calib " + calib.string() + " --out " + out.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_THAT(r.output, HasSubstr("000000.png: the calibration's principal point (1e+09, "));
  EXPECT_THAT(r.output, HasSubstr("lies outside the 1408x376 px image"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(RefineCliTest, BadFlagsAndInitExitTwoAndWriteNothing) {
  const fs::path out = testutil::temp_dir() / "never2";
  const std::string seq =
      "--sequence " + testutil::kitti360_sequence().string() + " --out " + out.string();
  auto expect_exit_two = [&](const std::string& args, const std::string& message) {
    const auto r = refine(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr(message)) << args;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  expect_exit_two(seq + " --objective mi", "--objective mi");
  expect_exit_two(seq + " --frames 5:2", "--frames 5:2");
  expect_exit_two(seq + " --frames 0:99", "has 20 frames");
  expect_exit_two(seq + " --deskew maybe", "--deskew maybe");
  expect_exit_two(seq + " --hops maybe", "--hops maybe");
  expect_exit_two(seq + " --bound-t-cm 0", "--bound-t-cm 0: expected a value in (0, 500]");
  expect_exit_two(seq + " --bound-r-deg 50", "--bound-r-deg 50: expected a value in (0, 45]");
  expect_exit_two(seq + " --bound-r-deg nan", "--bound-r-deg nan");
  expect_exit_two(seq + " --no-such-flag", "no-such-flag");
  expect_exit_two(seq + " --lidar-elevation-offset-deg 12", "--lidar-elevation-offset-deg 12");
  expect_exit_two(seq + " --lidar-elevation-offset-deg -2.5", "expected a value within +-2 deg");
  expect_exit_two(seq + " --translation maybe", "--translation maybe: expected auto, on or off");
  expect_exit_two(seq + " --held-translation-sigma-cm -1",
                  "--held-translation-sigma-cm -1: expected in [0, 100]");
  expect_exit_two(seq + " --perturb-t-cm -1", "--perturb-t-cm -1: expected a value in [0, 1000]");
  expect_exit_two(seq + " --perturb-t-cm nan", "--perturb-t-cm nan");
  expect_exit_two(seq + " --perturb-t-cm 1e9", "--perturb-t-cm 1e+09");
  expect_exit_two(seq + " --perturb-r-deg -0.5",
                  "--perturb-r-deg -0.5: expected a value in [0, 180]");
  expect_exit_two(seq + " --threads 100000", "--threads 100000: expected 1 to");
  expect_exit_two("--out " + out.string(), "--sequence");
  const fs::path skew = testutil::write_temp_file(
      "skew.json",
      R"({"T_cam_lidar": [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  expect_exit_two(seq + " --init " + skew.string(), "--init");
  const fs::path nan = testutil::write_temp_file(
      "nan.json", R"({"T_cam_lidar": [[1, 0, 0, NaN], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  expect_exit_two(seq + " --init " + nan.string(), nan.string());
  expect_exit_two(seq + " --init /nonexistent/init.json", "/nonexistent/init.json");
  expect_exit_two(
      seq + " --image " + (testutil::kitti360_sequence() / "image_2" / "000000.png").string(),
      "give one of --sequence DIR, --images DIR with --scans DIR, or --image IMG");
  expect_exit_two("--sequence /nonexistent/seq --out " + out.string(),
                  "--sequence '/nonexistent/seq': no such folder");
  std::string deep = "{\"T_cam_lidar\": " + std::string(100000, '[') + std::string(100000, ']');
  const fs::path nested = testutil::write_temp_file("nested.json", deep + "}");
  expect_exit_two(seq + " --init " + nested.string(), "nested more than 4 deep");
}

TEST(RefineCliTest, ForceNeverReplacesInputsOrAFolderThatIsNoOutput) {
  // A copy of a sequence's calibration and one frame: --force onto the sequence folder, onto
  // a file in it, or onto the working folder is refused before any work, and nothing moves.
  const fs::path seq = testutil::temp_dir() / "precious";
  fs::create_directories(seq / "image_2");
  fs::create_directories(seq / "velodyne");
  fs::copy_file(testutil::kitti360_sequence() / "calib.txt", seq / "calib.txt");
  fs::copy_file(testutil::kitti360_sequence() / "image_2" / "000000.png",
                seq / "image_2" / "000000.png");
  fs::copy_file(testutil::kitti360_sequence() / "velodyne" / "000000.bin",
                seq / "velodyne" / "000000.bin");
  const std::string in = "--sequence " + seq.string() + " --force --out ";
  const std::vector<std::pair<std::string, std::string>> refused = {
      {seq.string(), "'" + seq.string() + "' is a folder without result.json"},
      {seq.string() + "/", "'" + seq.string() + "' is a folder without result.json"},
      {(seq / "calib.txt").string(), "'" + (seq / "calib.txt").string() + "' exists and is not"},
      {seq.parent_path().string(), "'" + seq.parent_path().string() + "' is a folder without"},
      {".", "'.' is the working folder or a folder above it"}};
  for (const auto& [out, message] : refused) {
    const auto r = refine(in + out);
    EXPECT_EQ(r.exit_code, 2) << out << "\n" << r.output;
    EXPECT_THAT(r.output, HasSubstr("--out " + message)) << out;
  }
  EXPECT_TRUE(fs::exists(seq / "image_2" / "000000.png"));
  EXPECT_EQ(fs::file_size(seq / "calib.txt"),
            fs::file_size(testutil::kitti360_sequence() / "calib.txt"));
  EXPECT_EQ(fs::file_size(seq / "velodyne" / "000000.bin"),
            fs::file_size(testutil::kitti360_sequence() / "velodyne" / "000000.bin"));
}

}  // namespace
}  // namespace calibformer
