#pragma once
/// @file KITTI calibration readers and writers. Every reader yields camera 2's intrinsics K and
/// T_cam_lidar = [I | K^-1 * P2[:, 3]] * R0_rect * Tr (LiDAR -> rectified camera 2), with the
/// exact stereo baseline K^-1 * P2[:, 3] (not P2[0, 3] / fx).
#include <array>
#include <filesystem>
#include <string>

#include "calibformer/geometry/pose.h"

namespace calibformer::io {

using Matrix34d = Eigen::Matrix<double, 3, 4>;

enum class CalibFormat { kOdometry, kObject, kRaw };

struct KittiCalib {
  std::array<Matrix34d, 4> P;                                  ///< rectified projections P0..P3
  Eigen::Matrix3d R0_rect = Eigen::Matrix3d::Identity();       ///< identity in the odometry format
  geometry::Pose Tr_velo_to_cam = geometry::Pose::Identity();  ///< velo -> (unrectified) cam 0
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();             ///< camera 2 intrinsics = P2[:, :3]
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();     ///< velo -> rectified camera 2
  CalibFormat format = CalibFormat::kOdometry;
};

/// Reads KITTI odometry `calib.txt` (P0..P3, Tr).
KittiCalib read_kitti_odometry_calib(const std::filesystem::path& path);
/// Reads a KITTI object calib (P0..P3, R0_rect, Tr_velo_to_cam). KITTI tracking's names R_rect
/// and Tr_velo_cam, and key lines without a colon (`R_rect 9.99e-01 ...`), are accepted too.
KittiCalib read_kitti_object_calib(const std::filesystem::path& path);
/// Reads KITTI raw calib from a folder with calib_cam_to_cam.txt and calib_velo_to_cam.txt.
KittiCalib read_kitti_raw_calib(const std::filesystem::path& folder);
/// Any of the three: a folder -> raw; a file with `Tr:` -> odometry; `Tr_velo_to_cam` -> object;
/// `P_rect_02` (a calib_cam_to_cam.txt) -> raw from the file's folder. Keys that are not needed
/// are ignored; a key that appears twice is an error.
/// @throws IoError (missing), FormatError (missing/malformed key with its line number, or a
///         rotation with |R R^T - I| > 1e-5; accepted rotations are re-orthonormalised).
KittiCalib read_kitti_calib(const std::filesystem::path& path);

/// Builds the calibration of camera 2 from its parts (used by every reader and by synth).
/// R0_rect and Tr_velo_to_cam are taken as given (the readers orthonormalise them first), so
/// K * T_cam_lidar equals P2 * R0_rect * Tr_velo_to_cam exactly.
/// @throws FormatError when P2[:, :3] is not a pinhole K (fx, fy > 0, last row (0, 0, 1)).
KittiCalib make_kitti_calib(const std::array<Matrix34d, 4>& P,
                            const Eigen::Matrix3d& R0_rect,
                            const geometry::Pose& Tr_velo_to_cam,
                            CalibFormat format);

/// The same calibration with another extrinsic: Tr_velo_to_cam is solved from T_cam_lidar
/// (Tr = R0_rect^-1 * [I | -b] * T_cam_lidar, b the baseline), so every writer emits it.
KittiCalib with_extrinsic(const KittiCalib& calib, const geometry::Pose& T_cam_lidar);

/// KITTI odometry `calib.txt` text (P0..P3, Tr with Tr = R0_rect * Tr_velo_to_cam), %.12e.
std::string format_kitti_odometry_calib(const KittiCalib& calib);
/// KITTI object text with R0_rect = I and everything folded into Tr_velo_to_cam, %.12e.
std::string format_kitti_object_calib(const KittiCalib& calib);
/// JSON: K, T_cam_lidar as 4x4, t [m], q (w, x, y, z), Euler (rx, ry, rz) [deg], frame names.
std::string format_calib_json(const KittiCalib& calib);
/// Writes one of the three (by `format`: "odometry", "object" or "json") atomically.
/// @throws ConfigError for an unknown format, IoError when the file cannot be written.
void write_calib(const std::filesystem::path& path,
                 const KittiCalib& calib,
                 const std::string& format);

/// Reads a JSON pose file with "T_cam_lidar": 4x4 rows (as written by format_calib_json or by
/// `calibformer calibrate`). @throws IoError / FormatError naming the file and the field.
geometry::Pose read_pose_json(const std::filesystem::path& path);

}  // namespace calibformer::io
