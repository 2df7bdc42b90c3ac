#include "calibformer/io/camera_calib.h"

#include <algorithm>
#include <cmath>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"

#include "camera_calib_impl.h"
#include "kitti_text_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
/// Tolerance on the zeros and the one of K = [fx s cx; 0 fy cy; 0 0 1].
constexpr double kCameraMatrixTolerance = 1e-9;

const char* const kKnownFormats =
    "expected one of: a ROS camera_info YAML (camera_matrix:, distortion_model:), an OpenCV "
    "FileStorage file (%YAML:1.0 or <opencv_storage> with camera_matrix), a Kalibr camchain "
    "(cam0:, cam1:, ...), a KITTI-360 perspective.txt (P_rect_00:) or a KITTI-360 fisheye "
    "image_0N.yaml (mirror_parameters:)";

bool has_key(const YAML::Node& map, const char* name) { return map[name].IsDefined(); }

/// The format of a parsed YAML document (rule 2 and 3 of read_camera_calib).
CameraCalibFormat detect_format(const detail::YamlDoc& doc) {
  const YAML::Node& root = doc.root();
  if (has_key(root, "mirror_parameters")) return CameraCalibFormat::kKitti360Fisheye;
  if (detail::is_kalibr_doc(doc)) return CameraCalibFormat::kKalibr;
  if (has_key(root, "Camera_Matrix")) return CameraCalibFormat::kOpenCv;
  if (has_key(root, "camera_matrix")) {
    return doc.is_opencv() ? CameraCalibFormat::kOpenCv : CameraCalibFormat::kRos;
  }
  if (has_key(root, "cameras") && has_key(root, "lidar")) {
    throw FormatError(str(doc.path().string(),
                          ": this is a rig.yaml (cameras:, lidar:), not one "
                          "camera's calibration: read it as a rig (io::read_rig)"));
  }
  throw FormatError(str(doc.path().string(),
                        ": not a camera calibration file this program reads: ", kKnownFormats));
}

/// For a file of one camera: a `camera` asked for must be that camera.
CameraCalib checked_name(CameraCalib calib, const fs::path& path, const std::string& camera) {
  if (!camera.empty() && camera != calib.name) {
    throw ConfigError(str(path.string(), " holds one camera, named '", calib.name,
                          "', not a camera '", camera, "'"));
  }
  return calib;
}
}  // namespace

namespace detail {

camera::Camera make_camera(const std::string& where,
                           camera::LensModel model,
                           int width,
                           int height,
                           const Eigen::Matrix3d& K,
                           const std::vector<double>& coeffs) {
  const bool zero = std::all_of(coeffs.begin(), coeffs.end(), [](double c) { return c == 0.0; });
  if (model == camera::LensModel::kRadtan && zero) model = camera::LensModel::kPinhole;
  const std::vector<double> used =
      model == camera::LensModel::kPinhole ? std::vector<double>{} : coeffs;
  try {
    return camera::Camera::make(model, width, height, K(0, 0), K(1, 1), K(0, 2), K(1, 2), used,
                                K(0, 1));
  } catch (const ConfigError& e) {
    throw FormatError(where + ": " + e.what());
  }
}

void check_camera_matrix(const Eigen::Matrix3d& K, const std::string& where) {
  const bool ok = std::abs(K(1, 0)) <= kCameraMatrixTolerance &&
                  std::abs(K(2, 0)) <= kCameraMatrixTolerance &&
                  std::abs(K(2, 1)) <= kCameraMatrixTolerance &&
                  std::abs(K(2, 2) - 1.0) <= kCameraMatrixTolerance;
  if (!ok) {
    throw FormatError(str(where, ": not a camera matrix [fx s cx; 0 fy cy; 0 0 1]: found [",
                          format_numbers(row_major(K), "%g"), "]"));
  }
}

Eigen::Matrix3d camera_matrix(double fx, double fy, double cx, double cy, double skew) {
  Eigen::Matrix3d K;
  K << fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return K;
}

std::optional<geometry::Pose> read_T_cam_lidar(const YamlDoc& doc,
                                               const YAML::Node& map,
                                               const std::string& key) {
  const YAML::Node node = doc.get(map, key, "T_cam_lidar");
  if (!node.IsDefined()) return std::nullopt;
  return doc.rigid(node, key.empty() ? "T_cam_lidar" : key + ".T_cam_lidar");
}

void refuse_model(const std::string& what, const CameraCalib& calib, const std::string& advice) {
  throw ConfigError(str(what, " cannot hold camera '", calib.name, "' with lens model ",
                        camera::to_string(calib.camera.model()), ": ", advice));
}

}  // namespace detail

std::string to_string(CameraCalibFormat format) {
  switch (format) {
    case CameraCalibFormat::kRos:
      return "ros";
    case CameraCalibFormat::kOpenCv:
      return "opencv";
    case CameraCalibFormat::kKalibr:
      return "kalibr";
    case CameraCalibFormat::kKitti360Perspective:
      return "kitti360_perspective";
    case CameraCalibFormat::kKitti360Fisheye:
      return "kitti360_fisheye";
    case CameraCalibFormat::kRig:
      return "rig";
  }
  return "unknown";
}

CameraCalib read_camera_calib(const fs::path& path, const std::string& camera) {
  const std::string text =
      detail::read_text_file(path, "camera calibration", core::kMaxSmallTextBytes);
  if (detail::is_kitti360_perspective_text(text)) {
    return detail::kitti360_perspective_from_text(path, text, camera.empty() ? "00" : camera);
  }
  const auto doc = detail::YamlDoc::parse(path, text);
  switch (detect_format(doc)) {
    case CameraCalibFormat::kKitti360Fisheye:
      return checked_name(detail::kitti360_fisheye_from_doc(doc), path, camera);
    case CameraCalibFormat::kKalibr:
      return detail::pick_kalibr_camera(detail::kalibr_from_doc(doc), path, camera);
    case CameraCalibFormat::kOpenCv:
      return checked_name(detail::opencv_from_doc(doc), path, camera);
    default:
      return checked_name(detail::ros_from_doc(doc), path, camera);
  }
}

void check_image_size(const CameraCalib& calib,
                      const fs::path& calib_file,
                      int width,
                      int height,
                      const fs::path& image) {
  const auto& cam = calib.camera;
  if (cam.width() == width && cam.height() == height) return;
  throw FormatError(str(image.string(), ": image is ", width, "x", height,
                        " pixels, but the calibration ", calib_file.string(), " (camera '",
                        calib.name, "') is for ", cam.width(), "x", cam.height(),
                        " images: give the calibration of the camera that took this image"));
}

void write_camera_calib(const fs::path& path, const CameraCalib& calib) {
  switch (calib.format) {
    case CameraCalibFormat::kRos:
      return write_ros_camera_info(path, calib);
    case CameraCalibFormat::kOpenCv:
      return write_opencv_calib(path, calib);
    case CameraCalibFormat::kKalibr:
      return write_kalibr_camchain(path, std::vector{calib});
    case CameraCalibFormat::kKitti360Fisheye:
      return write_kitti360_fisheye(path, calib);
    case CameraCalibFormat::kKitti360Perspective:
    case CameraCalibFormat::kRig:
      break;
  }
  throw ConfigError(str("cannot write camera '", calib.name, "' to ", path.string(), " as ",
                        to_string(calib.format),
                        ": that format is read only here (a perspective.txt holds both KITTI-360 "
                        "stereo cameras and their rectification; a rig camera goes into a rig "
                        "with io::write_rig); set its format to opencv, ros or kalibr"));
}

}  // namespace calibformer::io
