#include "calibformer/io/rig.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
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
namespace fs = std::filesystem;
using camera::LensModel;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using testutil::IsNearPose;
using testutil::thrown_message;

geometry::Pose pose(double yaw, double x) {
  return geometry::pose_from_rt(geometry::rotation_from_euler(Eigen::Vector3d(-1.55, 0.01, yaw)),
                                Eigen::Vector3d(x, -0.08, -0.27));
}

io::RigCamera rig_camera(const std::string& name,
                         const fs::path& images,
                         camera::Camera cam,
                         const geometry::Pose& T) {
  io::RigCamera out;
  out.name = name;
  out.images = images;
  out.calib.camera = std::move(cam);
  out.calib.T_cam_lidar = T;
  out.calib.format = io::CameraCalibFormat::kRig;
  out.calib.name = name;
  return out;
}

io::Rig sample_rig(const fs::path& root) {
  io::Rig rig;
  rig.cameras.push_back(
      rig_camera("front", root / "image_2",
                 camera::Camera::make(LensModel::kEquidistant, 1280, 960, 611.25, 610.5, 640.5,
                                      480.25, {0.1, -0.01, 3e-3, -1e-4}),
                 pose(-1.57, 0.06)));
  rig.cameras.push_back(rig_camera(
      "left", root / "cams/left",
      camera::Camera::make(LensModel::kRadtan, 1241, 376, 718.856, 718.8, 607.1928, 185.2157,
                           {-0.3, 0.1, 1e-4, 2e-4, -0.02, 0.1, 0.01, 0.001}, 0.125),
      pose(0.1, -0.5)));
  rig.cameras.push_back(
      rig_camera("rear", "/data/elsewhere/rear",
                 camera::Camera::make(LensModel::kOmni, 1400, 1400, 1336.3, 1335.8, 716.9, 705.8,
                                      {2.2134047507854890, 0.0168, 1.65, 4.2e-4, 4.2e-4}),
                 pose(1.57, 0.7)));
  rig.lidar.scans = root / "velodyne";
  rig.lidar.format = "kitti";
  rig.lidar.elevation_offset_rad = 0.0123;
  rig.pairs.push_back({"front", "left", pose(0.3, 0.54)});
  return rig;
}

void expect_same_rig(const io::Rig& a, const io::Rig& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (std::size_t i = 0; i < a.cameras.size(); ++i) {
    SCOPED_TRACE(a.cameras[i].name);
    EXPECT_EQ(a.cameras[i].name, b.cameras[i].name);
    EXPECT_EQ(a.cameras[i].images, b.cameras[i].images);
    EXPECT_EQ(a.cameras[i].calib_file, b.cameras[i].calib_file);
    EXPECT_TRUE(a.cameras[i].calib.camera == b.cameras[i].calib.camera);
    EXPECT_EQ(a.cameras[i].calib.format, b.cameras[i].calib.format);
    EXPECT_EQ(a.cameras[i].calib.name, b.cameras[i].calib.name);
    EXPECT_THAT(*a.cameras[i].calib.T_cam_lidar, IsNearPose(*b.cameras[i].calib.T_cam_lidar, 0.0));
  }
  EXPECT_EQ(a.lidar.scans, b.lidar.scans);
  EXPECT_EQ(a.lidar.format, b.lidar.format);
  EXPECT_NEAR(a.lidar.elevation_offset_rad, b.lidar.elevation_offset_rad,
              1e-12 * std::abs(b.lidar.elevation_offset_rad));
  ASSERT_EQ(a.pairs.size(), b.pairs.size());
  for (std::size_t i = 0; i < a.pairs.size(); ++i) {
    EXPECT_EQ(a.pairs[i].from, b.pairs[i].from);
    EXPECT_EQ(a.pairs[i].to, b.pairs[i].to);
    EXPECT_THAT(a.pairs[i].T_to_from, IsNearPose(b.pairs[i].T_to_from, 0.0));
  }
}

const char* const kIdentityRows = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";

/// The lines of a complete inline camera after its name.
const std::string kInlineLens = std::string("    images: image_3\n    model: pinhole\n") +
                                "    size: [10, 10]\n    intrinsics: [5, 5, 4.5, 4.5]\n" +
                                "    T_cam_lidar: " + kIdentityRows + "\n";

/// A rig.yaml with one inline camera `front` and one camera `left` given by `left`.
std::string rig_text(const std::string& left, const std::string& extra = "") {
  return std::string(
             "cameras:\n"
             "  - name: front\n"
             "    images: image_2\n"
             "    model: pinhole\n"
             "    size: [1241, 376]\n"
             "    intrinsics: [718.856, 718.856, 607.1928, 185.2157]\n"
             "    T_cam_lidar: ") +
         kIdentityRows + "\n  - name: left\n" + left + "lidar:\n  scans: velodyne\n" + extra;
}

TEST(RigTest, RoundTripKeepsEveryField) {
  testutil::ScratchDir dir;
  const io::Rig rig = sample_rig(dir / "drive");
  const auto path = dir / "drive/rig.yaml";
  io::write_rig(path, rig);
  expect_same_rig(io::read_rig(path), rig);
  const std::string text = core::read_file(path);
  EXPECT_THAT(text, HasSubstr("images: image_2"));       // below the rig's folder: relative
  EXPECT_THAT(text, HasSubstr("/data/elsewhere/rear"));  // elsewhere: absolute
  EXPECT_THAT(text, HasSubstr("elevation_offset_deg: 0.70473"));
}

TEST(RigTest, ReadsCalibFilesRelativeToTheRigFolder) {
  testutil::ScratchDir dir;
  const std::string camchain =
      core::read_file(testutil::calib_fixture("kalibr_wiki_camchain.yaml"));
  dir.write("drive/calib/camchain.yaml",
            camchain +
                "  T_cam_lidar: [[0, -1, 0, 0.1], [0, 0, -1, 0.2], [1, 0, 0, 0.3], "
                "[0, 0, 0, 1]]\n");
  const auto path = dir.write(
      "drive/rig.yaml",
      rig_text("    images: ../shared/left\n    calib: calib/camchain.yaml\n    camera: cam1\n",
               "  format: nuscenes\n  elevation_offset_deg: -2\n"));
  const io::Rig rig = io::read_rig(path);
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_EQ(rig.cameras[0].images, (dir / "drive/image_2").lexically_normal());
  EXPECT_TRUE(rig.cameras[0].calib_file.empty());
  EXPECT_EQ(rig.cameras[0].calib.format, io::CameraCalibFormat::kRig);
  const io::RigCamera& left = rig.cameras[1];
  EXPECT_EQ(left.images, (dir / "shared/left").lexically_normal());
  EXPECT_EQ(left.calib_file, (dir / "drive/calib/camchain.yaml").lexically_normal());
  EXPECT_EQ(left.calib.format, io::CameraCalibFormat::kKalibr);
  EXPECT_EQ(left.calib.camera.model(), LensModel::kOmni);
  ASSERT_TRUE(left.calib.T_cam_lidar);
  EXPECT_DOUBLE_EQ(left.calib.T_cam_lidar->translation().z(), 0.3);
  EXPECT_EQ(rig.lidar.scans, (dir / "drive/velodyne").lexically_normal());
  EXPECT_EQ(rig.lidar.format, "nuscenes");
  EXPECT_DOUBLE_EQ(rig.lidar.elevation_offset_rad, -2 * M_PI / 180);
  // Written back, the camera is inline: the file needs no calib file any more.
  const auto copy = dir / "copy/rig.yaml";
  io::write_rig(copy, rig);
  EXPECT_THAT(core::read_file(copy), Not(HasSubstr("calib:")));
  fs::remove(dir / "drive/calib/camchain.yaml");
  const io::Rig back = io::read_rig(copy);
  EXPECT_TRUE(back.cameras[1].calib.camera == left.calib.camera);
  EXPECT_TRUE(back.cameras[1].calib_file.empty());
  EXPECT_EQ(back.cameras[1].images, left.images);
}

TEST(RigTest, CameraWithoutExtrinsicIsRefused) {
  testutil::ScratchDir dir;
  const auto path = dir.write("rig.yaml", rig_text("    images: image_3\n    calib: calib.yaml\n"));
  dir.write(
      "calib.yaml",
      core::read_file(testutil::calib_fixture("ros_camera_info_manager_test_calibration.yaml")));
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::read_rig(path); }),
      AllOf(HasSubstr(path.string() + ":8: cameras[1] (left)"),
            HasSubstr("no T_cam_lidar (give T_cam_lidar: or a calib: file that holds one)")));
}

TEST(RigTest, DuplicateNamesAndUnknownPairCameras) {
  testutil::ScratchDir dir;
  const auto twice = dir.write(
      "twice.yaml", testutil::replaced(rig_text(kInlineLens), "name: left", "name: front"));
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::read_rig(twice); }),
      AllOf(HasSubstr(twice.string()), HasSubstr("cameras[1] (front)"), HasSubstr("used twice")));
  const auto pair = dir.write(
      "pair.yaml", rig_text(kInlineLens, std::string("pairs:\n  - {from: front, to: rear, ") +
                                             "T_to_from: " + kIdentityRows + "}\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(pair); }),
              AllOf(HasSubstr(pair.string() + ":17: pairs[0]"), HasSubstr("camera 'rear'")));
}

TEST(RigTest, NonRigidMatricesAreRefused) {
  testutil::ScratchDir dir;
  const auto scaled = dir.write(
      "scaled.yaml",
      rig_text("    images: image_3\n    model: pinhole\n    size: [10, 10]\n"
               "    intrinsics: [5, 5, 4.5, 4.5]\n"
               "    T_cam_lidar: [[1.1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(scaled); }),
              AllOf(HasSubstr(scaled.string() + ":13: cameras[1] (left).T_cam_lidar"),
                    HasSubstr("max |R R^T - I|")));
  const auto last_row = dir.write(
      "last_row.yaml",
      rig_text("    images: image_3\n    model: pinhole\n    size: [10, 10]\n"
               "    intrinsics: [5, 5, 4.5, 4.5]\n"
               "    T_cam_lidar: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(last_row); }),
              HasSubstr("expected (0, 0, 0, 1)"));
}

TEST(RigTest, UnknownKeysAndMissingSectionsAreRefused) {
  testutil::ScratchDir dir;
  const auto camera_key =
      dir.write("camera_key.yaml", rig_text("    images: image_3\n    modle: pinhole\n"));
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::read_rig(camera_key); }),
      AllOf(HasSubstr(camera_key.string() + ":10: cameras[1].modle"),
            HasSubstr("unknown key 'modle'"), HasSubstr("model"), HasSubstr("T_cam_lidar")));
  const auto top = dir.write("top.yaml", "lidars: {scans: v}\n" + rig_text("    images: x\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(top); }),
              AllOf(HasSubstr("unknown key 'lidars'"), HasSubstr("cameras, lidar, pairs")));
  const auto no_lidar = dir.write("no_lidar.yaml", "cameras: []\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(no_lidar); }),
              HasSubstr("one or more cameras"));
  const auto no_cameras = dir.write("no_cameras.yaml", "lidar: {scans: velodyne}\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(no_cameras); }),
              AllOf(HasSubstr(no_cameras.string()), HasSubstr("missing key 'cameras'")));
  const auto format = dir.write("format.yaml", rig_text(kInlineLens, "  format: pcd\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(format); }),
              AllOf(HasSubstr("lidar.format"), HasSubstr("auto, kitti or nuscenes")));
}

TEST(RigTest, CalibFileAndInlineLensExcludeEachOther) {
  testutil::ScratchDir dir;
  dir.write("camchain.yaml", core::read_file(testutil::calib_fixture("kalibr_wiki_camchain.yaml")) +
                                 "  T_cam_lidar: " + kIdentityRows + "\n");
  const auto both_lens = dir.write(
      "both_lens.yaml", rig_text("    images: x\n    calib: camchain.yaml\n    model: pinhole\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(both_lens); }),
              AllOf(HasSubstr("cameras[1] (left).model"), HasSubstr("exclude each other")));
  const auto both_T = dir.write(
      "both_T.yaml", rig_text(std::string("    images: x\n    calib: camchain.yaml\n") +
                              "    camera: cam1\n    T_cam_lidar: " + kIdentityRows + "\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(both_T); }),
              AllOf(HasSubstr("cameras[1] (left).T_cam_lidar"), HasSubstr("give one")));
  const auto bad_pick = dir.write(
      "bad_pick.yaml", rig_text("    images: x\n    calib: camchain.yaml\n    camera: cam5\n"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_rig(bad_pick); }),
              AllOf(HasSubstr(bad_pick.string()), HasSubstr("cameras[1] (left).calib"),
                    HasSubstr("'cam5'")));
  const auto missing =
      dir.write("missing.yaml", rig_text("    images: x\n    calib: nowhere.yaml\n"));
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_rig(missing); }),
              AllOf(HasSubstr(missing.string()), HasSubstr("nowhere.yaml")));
}

TEST(RigTest, WriteRefusesAnIncompleteRig) {
  testutil::ScratchDir dir;
  io::Rig rig = sample_rig(dir / "drive");
  rig.cameras[1].calib.T_cam_lidar.reset();
  const auto path = dir / "rig.yaml";
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_rig(path, rig); }),
              AllOf(HasSubstr("cameras[1] (left)"), HasSubstr("no T_cam_lidar")));
  rig = sample_rig(dir / "drive");
  rig.pairs[0].to = "nobody";
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_rig(path, rig); }),
              HasSubstr("pairs[0]"));
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace
}  // namespace calibformer
