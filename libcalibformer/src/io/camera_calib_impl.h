#pragma once
/// @file Private parts of the camera calibration readers (camera_calib.h): each format read
/// from a parsed document, so that read_camera_calib parses a file once.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "calibformer/camera/camera.h"
#include "calibformer/io/camera_calib.h"

#include "calib_yaml_impl.h"

namespace calibformer::io::detail {

/// camera::Camera::make, with its ConfigError rethrown as a FormatError starting with `where`.
/// A radtan camera whose coefficients are all zero is made a pinhole camera.
camera::Camera make_camera(const std::string& where,
                           camera::LensModel model,
                           int width,
                           int height,
                           const Eigen::Matrix3d& K,
                           const std::vector<double>& coeffs);

/// Checks that K = [fx s cx; 0 fy cy; 0 0 1] (to 1e-9). @throws FormatError starting with
/// `where` and showing K.
void check_camera_matrix(const Eigen::Matrix3d& K, const std::string& where);

/// K of a camera without skew.
Eigen::Matrix3d camera_matrix(double fx, double fy, double cx, double cy, double skew = 0.0);

/// The optional key T_cam_lidar of `map` (a rigid 4x4 matrix).
std::optional<geometry::Pose> read_T_cam_lidar(const YamlDoc& doc,
                                               const YAML::Node& map,
                                               const std::string& key);

CameraCalib ros_from_doc(const YamlDoc& doc);
CameraCalib opencv_from_doc(const YamlDoc& doc);
KalibrChain kalibr_from_doc(const YamlDoc& doc);
CameraCalib kitti360_fisheye_from_doc(const YamlDoc& doc);
/// perspective.txt given as `text`, the contents of `path`.
CameraCalib kitti360_perspective_from_text(const std::filesystem::path& path,
                                           std::string_view text,
                                           const std::string& camera);

/// True when the document has a top-level key cam<N> (a Kalibr camchain).
bool is_kalibr_doc(const YamlDoc& doc);

/// True when `text` has a line starting with "P_rect_00" (KITTI-360 perspective.txt).
bool is_kitti360_perspective_text(std::string_view text);

/// The camera of a camchain named `camera` ("" = cam0). @throws ConfigError listing the names.
CameraCalib pick_kalibr_camera(const KalibrChain& chain,
                               const std::filesystem::path& path,
                               const std::string& camera);

/// @throws ConfigError "<what> cannot hold camera model <model> (<camera>); <advice>".
[[noreturn]] void refuse_model(const std::string& what,
                               const CameraCalib& calib,
                               const std::string& advice);

}  // namespace calibformer::io::detail
