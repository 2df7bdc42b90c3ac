#pragma once
/// @file Camera calibration files of other tools: ROS camera_info, OpenCV FileStorage, Kalibr
/// camchain, KITTI-360 perspective.txt and fisheye image_0N.yaml (docs/camera_files.md).
///
/// Every reader throws IoError when the file is missing or unreadable and FormatError when its
/// contents are wrong; each message names the file, the key (with its line for the YAML read by
/// yaml-cpp and for KITTI-360's text), what was found and what was expected.
///
/// Shared rules:
/// - A radial-tangential distortion whose coefficients are all exactly zero is read as a pinhole
///   camera (it projects the same), so rectified cameras stay pinhole through any format.
/// - Keys a format does not define are ignored (tools add their own: avg_reprojection_error,
///   T_cam_imu, ...), except that every format may carry our extension `T_cam_lidar`, a rigid
///   4x4 matrix (max |R R^T - I| <= 1e-6, last row 0 0 0 1), which the writers keep.
/// - The writers write atomically (core::write_file_atomic) and exactly: numbers are written in
///   the shortest form that reads back to the same double (OpenCV's own %.16e in FileStorage
///   files), so a camera written and read back in its format is equal bit for bit (except that
///   ROS plumb_bob pads 4 radtan coefficients to 5), and so is a rotation orthonormal to rounding
///   (others are orthonormalised when read).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::io {

/// Where a CameraCalib came from, and the format write_camera_calib writes it in.
enum class CameraCalibFormat {
  kRos,                  ///< ROS camera_info YAML (camera_calibration's ost.yaml)
  kOpenCv,               ///< OpenCV cv::FileStorage YAML (%YAML:1.0) or XML
  kKalibr,               ///< Kalibr camchain YAML (cam0:, cam1:, ...)
  kKitti360Perspective,  ///< KITTI-360 calibration/perspective.txt (rectified cameras 00, 01)
  kKitti360Fisheye,      ///< KITTI-360 calibration/image_02.yaml, image_03.yaml (MEI model)
  kRig,                  ///< a camera given inline in a rig.yaml (io/rig.h)
};

/// "ros", "opencv", "kalibr", "kitti360_perspective", "kitti360_fisheye", "rig".
std::string to_string(CameraCalibFormat format);

/// One camera read from a calibration file.
struct CameraCalib {
  camera::Camera camera;
  std::optional<geometry::Pose> T_cam_lidar;  ///< where the file holds one (maps LiDAR points
                                              ///< into this camera's frame)
  CameraCalibFormat format = CameraCalibFormat::kOpenCv;
  std::string name;  ///< the file's camera name (ROS camera_name, Kalibr cam0, KITTI-360
                     ///< image_00), empty when it has none
};

/// A Kalibr camchain: its cameras in order (cam0, cam1, ...) and the transforms between
/// neighbours. T_cn_cnm1[i] maps points from camera i - 1 to camera i (Kalibr's T_cn_cnm1 of
/// cam<i>); T_cn_cnm1[0] is always empty, and so is any the file does not give.
struct KalibrChain {
  std::vector<CameraCalib> cameras;
  std::vector<std::optional<geometry::Pose>> T_cn_cnm1;
};

// ----- readers -----

/// ROS camera_info YAML: image_width, image_height, camera_name (optional), camera_matrix,
/// distortion_model (plumb_bob with 5 coefficients -> radtan, rational_polynomial with 8 ->
/// radtan, equidistant with 4 -> equidistant; absent means plumb_bob, as camera_calibration_
/// parsers reads it), distortion_coefficients, and rectification_matrix / projection_matrix,
/// which are checked for shape and otherwise unused: the camera describes the raw images.
/// Matrices are {rows, cols, data} maps (a plain list of the numbers is also taken).
/// @throws FormatError naming the key for an unknown distortion_model (listing the known ones)
///         or a coefficient count that does not fit the model.
CameraCalib read_ros_camera_info(const std::filesystem::path& path);

/// OpenCV cv::FileStorage YAML or XML, as OpenCV's calibration samples write it:
/// camera_matrix, distortion_coefficients (4, 5 or 8 -> radtan), image_width, image_height
/// (the tutorial's Camera_Matrix, Distortion_Coefficients, image_Width, image_Height spellings
/// too), optional camera_name, fisheye_model (1 -> equidistant, 4 coefficients) and
/// distortion_model (plumb_bob | rational_polynomial | radtan | fisheye | equidistant | omni,
/// the last with a key xi, cv::omnidir's Mei model).
/// @throws FormatError naming the file for malformed YAML or XML.
CameraCalib read_opencv_calib(const std::filesystem::path& path);

/// Kalibr camchain YAML: cam0, cam1, ... each with camera_model (pinhole | omni | ds; eucm is
/// refused), intrinsics (pinhole: fu fv pu pv; omni: xi fu fv pu pv; ds: xi alpha fu fv pu pv),
/// distortion_model (radtan: k1 k2 r1 r2 | equidistant: k1..k4 | none), distortion_coeffs,
/// resolution [w, h], optional T_cn_cnm1 and rostopic. Camera names are cam0, cam1, ...; they
/// must run from cam0 without a gap. read_camera_calib picks one of them.
KalibrChain read_kalibr_camchain(const std::filesystem::path& path);

/// KITTI-360 perspective.txt: the RECTIFIED camera `camera` ("00" or "01"; "image_00", "0" are
/// taken too), a pinhole camera with K = P_rect_0N[:, :3] and size S_rect_0N, as KITTI-360's
/// rectified images (data_rect) need. When the file's folder holds calib_cam_to_velo.txt
/// (T_velo_cam0, 3x4), T_cam_lidar = [I | K^-1 P_rect_0N[:, 3]] * R_rect_00 * T_velo_cam0^-1:
/// P_rect_0N projects points of the rectified camera-0 frame, so one formula serves both
/// cameras (for camera 01 it agrees with KITTI-360's calib_cam_to_pose.txt route to < 1e-5 m).
/// Rotations are checked (max |R R^T - I| <= 1e-5) and orthonormalised.
/// @throws ConfigError for a camera other than 00 or 01.
CameraCalib read_kitti360_perspective(const std::filesystem::path& path,
                                      const std::string& camera = "00");

/// KITTI-360 fisheye image_02.yaml / image_03.yaml (OpenCV FileStorage YAML, MEI model):
/// model_type: MEI, camera_name, image_width, image_height, mirror_parameters {xi},
/// distortion_parameters {k1, k2, p1, p2}, projection_parameters {gamma1, gamma2, u0, v0} ->
/// omni with fx = gamma1, fy = gamma2, cx = u0, cy = v0, coeffs (xi, k1, k2, p1, p2).
CameraCalib read_kitti360_fisheye(const std::filesystem::path& path);

/// Any of the formats above, detected from the content (not the file name):
/// 1. a line `P_rect_00:` -> KITTI-360 perspective.txt (`camera` "00" by default, or "01");
/// 2. `%YAML:1.0` or XML (`<opencv_storage>`) -> OpenCV FileStorage: KITTI-360 fisheye when it
///    has mirror_parameters, a Kalibr camchain when it has cam0, OpenCV otherwise;
/// 3. other YAML: mirror_parameters -> KITTI-360 fisheye, cam0 -> Kalibr, camera_matrix -> ROS.
/// From a camchain, `camera` picks the camera by name (cam1); empty picks cam0, the first.
/// For a file holding one camera, a non-empty `camera` must equal its name.
/// @throws FormatError listing the known formats when none fits; ConfigError when `camera`
///         names no camera of the file (listing those it has).
CameraCalib read_camera_calib(const std::filesystem::path& path, const std::string& camera = "");

/// Checks that an image of `width` x `height` pixels fits the calibration read from
/// `calib_file`. @throws FormatError naming both files and both sizes when it does not.
void check_image_size(const CameraCalib& calib,
                      const std::filesystem::path& calib_file,
                      int width,
                      int height,
                      const std::filesystem::path& image);

// ----- writers (atomic; T_cam_lidar written when set) -----

/// ROS camera_info YAML. pinhole and radtan with 4 or 5 coefficients -> plumb_bob (5, k3 = 0
/// when absent), radtan with 8 -> rational_polynomial, equidistant -> equidistant; R = I and
/// P = [K | 0]. An empty name is written as "camera".
/// @throws ConfigError for omni and double_sphere (ROS has no such model), IoError.
void write_ros_camera_info(const std::filesystem::path& path, const CameraCalib& calib);

/// OpenCV FileStorage YAML (%YAML:1.0): image_width, image_height, camera_name, camera_matrix,
/// distortion_coefficients (pinhole: 5 zeros), fisheye_model: 1 for equidistant, and
/// distortion_model: omni with xi for omni. @throws ConfigError for double_sphere, IoError.
void write_opencv_calib(const std::filesystem::path& path, const CameraCalib& calib);

/// Kalibr camchain with the cameras as cam0, cam1, ... in order (their names are not kept), and
/// T_cn_cnm1 where `chain` has one. pinhole -> pinhole/none, radtan -> pinhole/radtan (k3..k6
/// must be 0), equidistant -> pinhole/equidistant, omni -> omni/radtan, double_sphere -> ds/none.
/// @throws ConfigError for a camera Kalibr cannot hold (skew, radtan with k3..k6 != 0), for
///         T_cn_cnm1 of another length than the cameras or set for camera 0; IoError.
void write_kalibr_camchain(const std::filesystem::path& path, const KalibrChain& chain);
/// The cameras without transforms between them.
void write_kalibr_camchain(const std::filesystem::path& path,
                           const std::vector<CameraCalib>& cameras);

/// KITTI-360 fisheye YAML (MEI layout above). @throws ConfigError unless the camera is omni
/// without skew; IoError.
void write_kitti360_fisheye(const std::filesystem::path& path, const CameraCalib& calib);

/// Writes `calib` in calib.format. KITTI-360 perspective.txt is not written (it holds both
/// stereo cameras and their rectification, which one camera does not have): that and kRig are
/// refused with a ConfigError naming the formats to use instead (opencv, ros, kalibr, or
/// io::write_rig for a rig).
void write_camera_calib(const std::filesystem::path& path, const CameraCalib& calib);

}  // namespace calibformer::io
