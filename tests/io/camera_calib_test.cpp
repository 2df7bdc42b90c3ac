#include "calibformer/io/camera_calib.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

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
using io::CameraCalib;
using io::CameraCalibFormat;
using ::testing::AllOf;
using ::testing::HasSubstr;
using testutil::IsNearPose;
using testutil::thrown_message;

fs::path kitti360_dir() { return testutil::realdata("kitti360_seq_3030-3049"); }

/// KITTI text "KEY: v1 v2 ..." or "v1 v2 ..." (key "") lines, parsed without the library.
std::map<std::string, std::vector<double>> kitti_keys(const fs::path& path) {
  std::map<std::string, std::vector<double>> keys;
  std::istringstream in(core::read_file(path));
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::vector<double> values;
    if (key.back() != ':') {
      values.push_back(std::stod(key));
      key = "";
    }
    for (double v; words >> v;) values.push_back(v);
    keys[key.empty() ? "" : key.substr(0, key.size() - 1)] = values;
  }
  return keys;
}

Eigen::Matrix<double, 3, 4> matrix34(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(v.data());
}

geometry::Pose rigid34(const std::vector<double>& v) {
  const Eigen::Matrix<double, 3, 4> m = matrix34(v);
  return geometry::pose_from_rt(geometry::orthonormalize(m.leftCols<3>()), m.col(3));
}

geometry::Pose test_pose() {
  return geometry::pose_from_rt(geometry::rotation_from_euler(Eigen::Vector3d(-1.5, 0.02, -1.6)),
                                Eigen::Vector3d(0.06, -0.08, -0.27));
}

CameraCalib make_calib(LensModel model, std::vector<double> coeffs, double skew = 0.0) {
  CameraCalib calib;
  calib.camera =
      camera::Camera::make(model, 1280, 960, 611.25, 610.75, 640.5, 481.25, coeffs, skew);
  calib.T_cam_lidar = test_pose();
  calib.name = "front";
  return calib;
}

/// The writers are exact: cameras and poses come back bit for bit (a rotation orthonormal to
/// rounding is not re-orthonormalised).
void expect_same(const CameraCalib& a, const CameraCalib& b) {
  EXPECT_TRUE(a.camera == b.camera) << a.camera.describe() << "\n" << b.camera.describe();
  ASSERT_EQ(a.T_cam_lidar.has_value(), b.T_cam_lidar.has_value());
  if (a.T_cam_lidar) {
    EXPECT_THAT(*a.T_cam_lidar, IsNearPose(*b.T_cam_lidar, 0.0));
  }
}

TEST(CameraCalibTest, RosCameraInfoManagerTestFile) {
  const auto path = testutil::calib_fixture("ros_camera_info_manager_test_calibration.yaml");
  const CameraCalib calib = io::read_ros_camera_info(path);
  EXPECT_EQ(calib.format, CameraCalibFormat::kRos);
  EXPECT_EQ(calib.name, "08144361026320a0");
  EXPECT_EQ(calib.camera.model(), LensModel::kRadtan);
  EXPECT_EQ(calib.camera.width(), 640);
  EXPECT_EQ(calib.camera.height(), 480);
  EXPECT_EQ(calib.camera.fx(), 1168.68);
  EXPECT_EQ(calib.camera.cy(), 252.247);
  EXPECT_EQ(calib.camera.coeffs(),
            (std::vector<double>{-1.04482, 1.59252, -0.0196308, 0.0287906, 0}));
  EXPECT_FALSE(calib.T_cam_lidar);
  EXPECT_TRUE(io::read_camera_calib(path).camera == calib.camera);
}

TEST(CameraCalibTest, RosPlumbBobWithFourCoefficientsIsRefused) {
  // camera_calibration's fisheye calibrator wrote this reference file: plumb_bob, 4 numbers.
  const auto path = testutil::calib_fixture("ros_fisheye_calibration_ost.yaml");
  const auto message = thrown_message<FormatError>([&] { io::read_ros_camera_info(path); });
  EXPECT_THAT(message, AllOf(HasSubstr(path.string() + ":10:"),
                             HasSubstr("distortion_coefficients"), HasSubstr("plumb_bob takes 5"),
                             HasSubstr("found 4"), HasSubstr("distortion_model: equidistant")));
}

TEST(CameraCalibTest, RosUnknownDistortionModelNamesKeyValueAndKnownModels) {
  testutil::ScratchDir dir;
  const auto path = dir.write(
      "info.yaml",
      testutil::replaced(
          core::read_file(testutil::calib_fixture("ros_camera_info_manager_test_calibration.yaml")),
          "plumb_bob", "kannala_brandt"));
  const auto message = thrown_message<FormatError>([&] { io::read_camera_calib(path); });
  EXPECT_THAT(message, AllOf(HasSubstr(path.string() + ":8: distortion_model"),
                             HasSubstr("'kannala_brandt'"), HasSubstr("plumb_bob"),
                             HasSubstr("rational_polynomial"), HasSubstr("equidistant")));
}

TEST(CameraCalibTest, RosEquidistantAndRationalPolynomial) {
  testutil::ScratchDir dir;
  const std::string text =
      core::read_file(testutil::calib_fixture("ros_camera_info_manager_test_calibration.yaml"));
  const auto fisheye = dir.write(
      "fisheye.yaml",
      testutil::replaced(testutil::replaced(testutil::replaced(text, "plumb_bob", "equidistant"),
                                            "cols: 5", "cols: 4"),
                         "0.0287906, 0]", "0.0287906]"));
  EXPECT_EQ(io::read_ros_camera_info(fisheye).camera.model(), LensModel::kEquidistant);
  const auto rational =
      dir.write("rational.yaml",
                testutil::replaced(
                    testutil::replaced(testutil::replaced(text, "plumb_bob", "rational_polynomial"),
                                       "cols: 5", "cols: 8"),
                    "0.0287906, 0]", "0.0287906, 0.5, 0.25, 0.125, 0.0625]"));
  EXPECT_EQ(io::read_ros_camera_info(rational).camera.coeffs().size(), 8u);
  const auto mixed =
      dir.write("mixed.yaml", testutil::replaced(text, "plumb_bob", "rational_polynomial"));
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::read_ros_camera_info(mixed); }),
      AllOf(HasSubstr("distortion_coefficients"), HasSubstr("takes 8"), HasSubstr("found 5")));
}

TEST(CameraCalibTest, OpenCvTutorialYamlAndXml) {
  const auto yml = io::read_camera_calib(testutil::calib_fixture("opencv_out_camera_data.yml"));
  EXPECT_EQ(yml.format, CameraCalibFormat::kOpenCv);
  EXPECT_EQ(yml.camera.model(), LensModel::kRadtan);
  EXPECT_EQ(yml.camera.width(), 640);
  EXPECT_EQ(yml.camera.fx(), 6.5746697810243404e+002);
  EXPECT_EQ(yml.camera.coeffs(),
            (std::vector<double>{-4.1802327018241026e-001, 5.0715243805833121e-001, 0., 0.,
                                 -5.7843596847939704e-001}));
  const auto xml = io::read_camera_calib(testutil::calib_fixture("opencv_out_camera_data.xml"));
  EXPECT_EQ(xml.format, CameraCalibFormat::kOpenCv);
  EXPECT_EQ(xml.camera.width(), 1288);
  EXPECT_EQ(xml.camera.height(), 964);
  EXPECT_EQ(xml.camera.cx(), 6.8212401516064733e+02);
  EXPECT_EQ(xml.camera.coeffs().back(), -2.7262875326018645e-02);
}

TEST(CameraCalibTest, MalformedXmlNamesTheFile) {
  testutil::ScratchDir dir;
  const auto path = dir.write("bad.xml",
                              "<?xml version=\"1.0\"?>\n<opencv_storage>\n<camera_matrix "
                              "type_id=\"opencv-matrix\">\n<rows>3</rows>\n</opencv_storage>\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_camera_calib(path); }),
              AllOf(HasSubstr(path.string()), HasSubstr("malformed OpenCV FileStorage XML")));
}

TEST(CameraCalibTest, MalformedYamlNamesFileAndLine) {
  testutil::ScratchDir dir;
  const auto path = dir.write("bad.yaml", "image_width: 640\ncamera_matrix: [1, 2\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_camera_calib(path); }),
              AllOf(HasSubstr(path.string() + ":"), HasSubstr("malformed YAML")));
}

TEST(CameraCalibTest, KalibrWikiCamchain) {
  const auto path = testutil::calib_fixture("kalibr_wiki_camchain.yaml");
  const io::KalibrChain chain = io::read_kalibr_camchain(path);
  ASSERT_EQ(chain.cameras.size(), 2u);
  const auto& cam0 = chain.cameras[0].camera;
  EXPECT_EQ(chain.cameras[0].name, "cam0");
  EXPECT_EQ(cam0.model(), LensModel::kRadtan);
  EXPECT_EQ(cam0.fx(), 461.629);
  EXPECT_EQ(cam0.coeffs(), (std::vector<double>{-0.27695497, 0.06712482, 0.00087538, 0.00011556}));
  const auto& cam1 = chain.cameras[1].camera;
  EXPECT_EQ(cam1.model(), LensModel::kOmni);
  EXPECT_EQ(cam1.coeffs(),
            (std::vector<double>{0.80065662, -0.33518750, 0.13211436, 0.00055967, 0.00057686}));
  EXPECT_EQ(cam1.fx(), 833.006);
  EXPECT_EQ(cam1.width(), 752);
  ASSERT_EQ(chain.T_cn_cnm1.size(), 2u);
  EXPECT_FALSE(chain.T_cn_cnm1[0]);
  ASSERT_TRUE(chain.T_cn_cnm1[1]);
  EXPECT_NEAR(chain.T_cn_cnm1[1]->translation().x(), -0.11003785, 1e-7);
  // read_camera_calib picks cam0 by default and a camera by name.
  EXPECT_EQ(io::read_camera_calib(path).name, "cam0");
  EXPECT_EQ(io::read_camera_calib(path, "cam1").camera.model(), LensModel::kOmni);
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::read_camera_calib(path, "cam7"); }),
              AllOf(HasSubstr(path.string()), HasSubstr("'cam7'"), HasSubstr("cam0, cam1")));
}

TEST(CameraCalibTest, KalibrPinholeEquidistantAndDoubleSphere) {
  const auto equi =
      io::read_camera_calib(testutil::calib_fixture("kalibr_camchain_imucam_equidistant.yaml"));
  EXPECT_EQ(equi.format, CameraCalibFormat::kKalibr);
  EXPECT_EQ(equi.camera.model(), LensModel::kEquidistant);
  EXPECT_EQ(equi.camera.coeffs()[3], 0.05123810380038282);
  const auto ds = io::read_kalibr_camchain(testutil::calib_fixture("kalibr_ds_camchain.yaml"));
  ASSERT_EQ(ds.cameras.size(), 2u);
  EXPECT_EQ(ds.cameras[1].camera.model(), LensModel::kDoubleSphere);
  EXPECT_EQ(ds.cameras[1].camera.coeffs(),
            (std::vector<double>{-0.19567833352036393, 0.5934771139662725}));
  EXPECT_EQ(ds.cameras[1].camera.fx(), 318.54033139830346);
  EXPECT_TRUE(ds.T_cn_cnm1[1]);
}

TEST(CameraCalibTest, KalibrRefusesEucmAndWrongCounts) {
  testutil::ScratchDir dir;
  const std::string text = core::read_file(testutil::calib_fixture("kalibr_ds_camchain.yaml"));
  const auto eucm =
      dir.write("eucm.yaml", testutil::replaced(text, "camera_model: ds", "camera_model: eucm"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_kalibr_camchain(eucm); }),
              AllOf(HasSubstr(eucm.string()), HasSubstr("cam0.camera_model"), HasSubstr("eucm"),
                    HasSubstr("not supported")));
  const auto count = dir.write(
      "count.yaml",
      testutil::replaced(core::read_file(testutil::calib_fixture("kalibr_wiki_camchain.yaml")),
                         "[461.629, 460.152, 362.680, 246.049]", "[461.629, 460.152, 362.680]"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_kalibr_camchain(count); }),
              AllOf(HasSubstr(count.string() + ":3: cam0.intrinsics"), HasSubstr("found 3"),
                    HasSubstr("expected 4 (fu fv pu pv)")));
}

TEST(CameraCalibTest, Kitti360FisheyeFile) {
  const auto path = testutil::calib_fixture("kitti360_image_02.yaml");
  const CameraCalib calib = io::read_camera_calib(path);
  EXPECT_EQ(calib.format, CameraCalibFormat::kKitti360Fisheye);
  EXPECT_EQ(calib.name, "image_02");
  EXPECT_EQ(calib.camera.model(), LensModel::kOmni);
  EXPECT_EQ(calib.camera.width(), 1400);
  EXPECT_EQ(calib.camera.height(), 1400);
  EXPECT_EQ(calib.camera.fx(), 1.3363220825849971e+03);
  EXPECT_EQ(calib.camera.fy(), 1.3357883350012958e+03);
  EXPECT_EQ(calib.camera.cx(), 7.1694323510126321e+02);
  EXPECT_EQ(calib.camera.cy(), 7.0576498308221585e+02);
  EXPECT_EQ(calib.camera.coeffs(),
            (std::vector<double>{2.2134047507854890, 1.6798235660113681e-02, 1.6548773243373522e+00,
                                 4.2223943394772046e-04, 4.2462134260997584e-04}));
}

TEST(CameraCalibTest, CheckImageSizeNamesBothFilesAndSizes) {
  const auto calib_file = testutil::calib_fixture("kitti360_image_02.yaml");
  const auto calib = io::read_kitti360_fisheye(calib_file);
  EXPECT_NO_THROW(io::check_image_size(calib, calib_file, 1400, 1400, "frame.png"));
  const fs::path image = "data_2d_raw/image_00/data_rect/0000000000.png";
  EXPECT_THAT(thrown_message<FormatError>(
                  [&] { io::check_image_size(calib, calib_file, 1408, 376, image); }),
              AllOf(HasSubstr(image.string()), HasSubstr(calib_file.string()),
                    HasSubstr("1408x376"), HasSubstr("1400x1400")));
}

TEST(CameraCalibTest, Kitti360PerspectiveMatchesDerivedObjectCalibration) {
  const fs::path dir = kitti360_dir();
  const CameraCalib calib = io::read_camera_calib(dir / "perspective.txt");
  EXPECT_EQ(calib.format, CameraCalibFormat::kKitti360Perspective);
  EXPECT_EQ(calib.name, "image_00");
  EXPECT_TRUE(calib.camera.is_pinhole());
  EXPECT_EQ(calib.camera.width(), 1408);
  EXPECT_EQ(calib.camera.height(), 376);
  // The object-format file beside it: T = [I | K^-1 P2[:, 3]] * R0_rect * Tr_velo_to_cam.
  auto keys = kitti_keys(dir / "calib_kitti_object_format_derived.txt");
  const Eigen::Matrix<double, 3, 4> P2 = matrix34(keys["P2"]);
  EXPECT_LT((calib.camera.K() - P2.leftCols<3>()).cwiseAbs().maxCoeff(), 1e-9);
  geometry::Pose rect = geometry::Pose::Identity();
  rect.linear() = geometry::orthonormalize(
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(keys["R0_rect"].data()));
  const Eigen::Vector3d baseline = P2.leftCols<3>().inverse() * P2.col(3);
  const geometry::Pose expected =
      Eigen::Translation3d(baseline) * rect * rigid34(keys["Tr_velo_to_cam"]);
  ASSERT_TRUE(calib.T_cam_lidar);
  EXPECT_THAT(*calib.T_cam_lidar, IsNearPose(expected, 1e-9));
}

TEST(CameraCalibTest, Kitti360PerspectiveCamera01AgreesWithCamToPose) {
  const fs::path dir = kitti360_dir();
  const CameraCalib calib = io::read_kitti360_perspective(dir / "perspective.txt", "01");
  EXPECT_EQ(calib.name, "image_01");
  // kitti360Scripts' route: R_rect_01 * T_cam1_pose * T_pose_cam0 * T_cam0_velo.
  auto persp = kitti_keys(dir / "perspective.txt");
  auto to_pose = kitti_keys(dir / "calib_cam_to_pose.txt");
  geometry::Pose rect = geometry::Pose::Identity();
  rect.linear() = geometry::orthonormalize(
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(persp["R_rect_01"].data()));
  const geometry::Pose expected = rect * rigid34(to_pose["image_01"]).inverse() *
                                  rigid34(to_pose["image_00"]) *
                                  rigid34(kitti_keys(dir / "calib_cam_to_velo.txt")[""]).inverse();
  ASSERT_TRUE(calib.T_cam_lidar);
  EXPECT_LT(geometry::geodesic_distance(calib.T_cam_lidar->linear(), expected.linear()), 2e-5);
  EXPECT_LT((calib.T_cam_lidar->translation() - expected.translation()).norm(), 1e-5);
}

TEST(CameraCalibTest, Kitti360PerspectiveWithoutVeloFileHasNoExtrinsic) {
  testutil::ScratchDir dir;
  const auto path = dir.write("perspective.txt",
                              "S_rect_00: 1408.000000 376.000000\n"
                              "R_rect_00: 1 0 0 0 1 0 0 0 1\n"
                              "P_rect_00: 552.5 0 682.0 0 0 552.5 238.7 0 0 0 1 0\n");
  const CameraCalib calib = io::read_camera_calib(path);
  EXPECT_EQ(calib.camera.cx(), 682.0);
  EXPECT_FALSE(calib.T_cam_lidar);
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_camera_calib(path, "01"); }),
              AllOf(HasSubstr(path.string()), HasSubstr("P_rect_01")));
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::read_camera_calib(path, "02"); }),
              HasSubstr("00 and 01"));
}

TEST(CameraCalibTest, UnrecognisedAndMissingFiles) {
  testutil::ScratchDir dir;
  const auto path = dir.write("other.yaml", "foo: 1\nbar: [1, 2]\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_camera_calib(path); }),
              AllOf(HasSubstr(path.string()), HasSubstr("ROS camera_info"),
                    HasSubstr("OpenCV FileStorage"), HasSubstr("Kalibr camchain"),
                    HasSubstr("KITTI-360 perspective.txt"), HasSubstr("mirror_parameters")));
  const auto missing = dir / "missing.yaml";
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_camera_calib(missing); }),
              HasSubstr(missing.string()));
  EXPECT_THAT(thrown_message<ConfigError>([&] {
                io::read_camera_calib(testutil::calib_fixture("kitti360_image_02.yaml"),
                                      "image_03");
              }),
              AllOf(HasSubstr("'image_02'"), HasSubstr("'image_03'")));
}

TEST(CameraCalibTest, RoundTripsAreExact) {
  testutil::ScratchDir dir;
  const struct {
    CameraCalibFormat format;
    CameraCalib calib;
  } cases[] = {
      {CameraCalibFormat::kRos,
       make_calib(LensModel::kRadtan, {-0.1, 0.01, 1e-4, -2e-4, 1e-3, 0.2, 0.03, 1e-3}, 0.25)},
      {CameraCalibFormat::kRos, make_calib(LensModel::kEquidistant, {0.1, -0.01, 3e-3, -1e-4})},
      {CameraCalibFormat::kRos, make_calib(LensModel::kPinhole, {})},
      {CameraCalibFormat::kOpenCv, make_calib(LensModel::kRadtan, {-0.3, 0.1, 1e-4, 2e-4, -0.02})},
      {CameraCalibFormat::kOpenCv, make_calib(LensModel::kEquidistant, {0.1, -0.01, 3e-3, -1e-4})},
      {CameraCalibFormat::kOpenCv, make_calib(LensModel::kOmni, {0.8, -0.3, 0.1, 5e-4, 6e-4}, 0.5)},
      {CameraCalibFormat::kKalibr, make_calib(LensModel::kRadtan, {-0.3, 0.1, 1e-4, 2e-4})},
      {CameraCalibFormat::kKalibr, make_calib(LensModel::kDoubleSphere, {-0.2, 0.59})},
      {CameraCalibFormat::kKitti360Fisheye,
       make_calib(LensModel::kOmni, {2.2134047507854890, 0.0168, 1.65, 4.2e-4, 4.2e-4})},
  };
  int i = 0;
  for (auto [format, calib] : cases) {
    calib.format = format;
    const auto path = dir / ("calib" + std::to_string(i++) + ".yaml");
    io::write_camera_calib(path, calib);
    const CameraCalib back = io::read_camera_calib(path);
    SCOPED_TRACE(io::to_string(format) + " " + calib.camera.describe());
    EXPECT_EQ(back.format, format);
    expect_same(back, calib);
    calib.T_cam_lidar.reset();
    io::write_camera_calib(path, calib);
    expect_same(io::read_camera_calib(path), calib);
  }
}

TEST(CameraCalibTest, KalibrChainRoundTripKeepsPairs) {
  testutil::ScratchDir dir;
  io::KalibrChain chain =
      io::read_kalibr_camchain(testutil::calib_fixture("kalibr_wiki_camchain.yaml"));
  chain.cameras[1].T_cam_lidar = test_pose();
  const auto path = dir / "camchain.yaml";
  io::write_kalibr_camchain(path, chain);
  const io::KalibrChain back = io::read_kalibr_camchain(path);
  ASSERT_EQ(back.cameras.size(), 2u);
  for (int i = 0; i < 2; ++i) expect_same(back.cameras[i], chain.cameras[i]);
  EXPECT_FALSE(back.T_cn_cnm1[0]);
  EXPECT_THAT(*back.T_cn_cnm1[1], IsNearPose(*chain.T_cn_cnm1[1], 0.0));
}

TEST(CameraCalibTest, WritersRefuseWhatTheFormatCannotHold) {
  testutil::ScratchDir dir;
  const auto path = dir / "out.yaml";
  auto omni = make_calib(LensModel::kOmni, {0.8, -0.3, 0.1, 5e-4, 6e-4});
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_ros_camera_info(path, omni); }),
              AllOf(HasSubstr("ROS camera_info"), HasSubstr("omni")));
  const auto ds = make_calib(LensModel::kDoubleSphere, {-0.2, 0.59});
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_opencv_calib(path, ds); }),
              HasSubstr("double_sphere"));
  const auto skewed = make_calib(LensModel::kEquidistant, {0.1, -0.01, 3e-3, -1e-4}, 0.5);
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_kalibr_camchain(path, {skewed}); }),
              HasSubstr("skew"));
  const auto k3 = make_calib(LensModel::kRadtan, {-0.3, 0.1, 1e-4, 2e-4, -0.02});
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_kalibr_camchain(path, {k3}); }),
              HasSubstr("k3..k6"));
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_kitti360_fisheye(path, k3); }),
              HasSubstr("omni"));
  auto perspective = make_calib(LensModel::kPinhole, {});
  perspective.format = CameraCalibFormat::kKitti360Perspective;
  EXPECT_THAT(thrown_message<ConfigError>([&] { io::write_camera_calib(path, perspective); }),
              AllOf(HasSubstr("kitti360_perspective"), HasSubstr("opencv")));
  EXPECT_FALSE(fs::exists(path));
}

TEST(CameraCalibTest, NonRigidTransformIsRefused) {
  testutil::ScratchDir dir;
  const std::string text = core::read_file(testutil::calib_fixture("kalibr_wiki_camchain.yaml"));
  const auto scaled =
      dir.write("scaled.yaml", testutil::replaced(text, "[ 0.99998854,", "[ 1.01,"));
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::read_kalibr_camchain(scaled); }),
      AllOf(HasSubstr(scaled.string() + ":20: cam1.T_cn_cnm1"), HasSubstr("max |R R^T - I|")));
}

}  // namespace
}  // namespace calibformer
