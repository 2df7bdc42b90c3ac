#pragma once
/// @file The sensor rig of the synthetic sequences: KITTI 2011_09_26's rectified projections and
/// LiDAR mount (embedded constants), scaled intrinsics, and the odometry calib.txt contents.
#include <array>
#include <cstdint>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/synth/synth_config.h"

namespace calibformer::synth {

constexpr int64_t kKittiWidth = 1241;  ///< KITTI odometry image size the default K belongs to
constexpr int64_t kKittiHeight = 376;

/// P_rect_00 .. P_rect_03 of KITTI raw 2011_09_26 (calib_cam_to_cam.txt), 3x4 [px].
std::array<io::Matrix34d, 4> kitti_2011_09_26_projections();

/// T_cam_lidar (LiDAR -> rectified camera 2) of KITTI raw 2011_09_26:
/// [I | K^-1 P_rect_02[:, 3]] * R_rect_00 * [R | T]. Embedded constants; see kitti_rig.cpp.
geometry::Pose kitti_2011_09_26_T_cam_lidar();

/// Projections for an image of width x height: P' = diag(sx, sy, 1) * P with
/// sx = width / 1241, sy = height / 376 (exactly KITTI's P at the default size). The stereo
/// baselines K^-1 P[:, 3] are unchanged.
std::array<io::Matrix34d, 4> scaled_projections(int64_t width, int64_t height);

/// Camera 2 intrinsics K = P2'[:, :3] for the image size.
Eigen::Matrix3d scaled_intrinsics(int64_t width, int64_t height);

/// The synthetic camera 2 of `lens` at width x height (docs/synth.md "Lens models"):
/// - pinhole: scaled_intrinsics;
/// - radtan: the same K with KITTI 2011_09_26's unrectified camera 2 distortion (k1 -0.3691,
///   k2 0.1969, p1 1.353e-3, p2 5.678e-4; its k3 of -0.0677 is left out, so that a Kalibr
///   camchain, which has no k3, holds the lens);
/// - equidistant: 180 deg across the width (f = width / pi), k1..k4 = (0.02, -0.005, 0.001, 0);
/// - omni: Mei's model with xi = 1, 180 deg across the width (f = xi * width / 2 without
///   distortion), k1 = -0.02, k2 = 0.005, p1 = p2 = 0;
/// - double_sphere: xi = -0.2, alpha = 0.59 (Usenko et al.'s fitted lens), 180 deg across the
///   width.
/// Square pixels, the principal point at the image centre for the fisheye models.
camera::Camera synth_camera(camera::LensModel lens, int64_t width, int64_t height);

/// The camera of a config: a pinhole of cfg.K when set, else synth_camera(cfg.lens, size).
camera::Camera synth_camera(const CameraConfig& cfg);

/// Projections of a camera with intrinsics K that keeps KITTI's stereo baselines:
/// P_i = K [I | b_i], b_i = K_kitti^-1 P_kitti_i[:, 3].
std::array<io::Matrix34d, 4> projections_with(const Eigen::Matrix3d& K);

/// The odometry calibration of a sequence whose camera 2 has intrinsics K (projections_with),
/// Tr = [I | b_2]^-1 * T_cam_lidar.
io::KittiCalib make_synth_calib(const Eigen::Matrix3d& K, const geometry::Pose& T_cam_lidar);

/// [I | b_2]: rectified camera 0 -> rectified camera 2 for projections_with.
geometry::Pose T_cam2_cam0_baseline();

/// T_cam2_cam0 = [I | K^-1 P2[:, 3]]: rectified camera 0 -> rectified camera 2.
geometry::Pose T_cam2_cam0(int64_t width, int64_t height);

/// The odometry calibration of a synthetic sequence: P0..P3 scaled, and
/// Tr = T_cam0_lidar = [I | K^-1 P2[:, 3]]^-1 * T_cam_lidar, so that every KITTI reader gives back
/// T_cam_lidar.
io::KittiCalib make_synth_calib(int64_t width, int64_t height, const geometry::Pose& T_cam_lidar);

}  // namespace calibformer::synth
