#pragma once
/// @file The sensor rig of the synthetic sequences: KITTI 2011_09_26's rectified projections and
/// LiDAR mount (embedded constants), scaled intrinsics, and the odometry calib.txt contents.
#include <array>
#include <cstdint>

#include "calibformer/data/kitti_calib.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::synth {

constexpr int64_t kKittiWidth = 1241;  ///< KITTI odometry image size the default K belongs to
constexpr int64_t kKittiHeight = 376;

/// P_rect_00 .. P_rect_03 of KITTI raw 2011_09_26 (calib_cam_to_cam.txt), 3x4 [px].
std::array<data::Matrix34d, 4> kitti_2011_09_26_projections();

/// T_cam_lidar (LiDAR -> rectified camera 2) of KITTI raw 2011_09_26:
/// [I | K^-1 P_rect_02[:, 3]] * R_rect_00 * [R | T]. Embedded constants; see kitti_rig.cpp.
geometry::Pose kitti_2011_09_26_T_cam_lidar();

/// Projections for an image of width x height: P' = diag(sx, sy, 1) * P with
/// sx = width / 1241, sy = height / 376 (exactly KITTI's P at the default size). The stereo
/// baselines K^-1 P[:, 3] are unchanged.
std::array<data::Matrix34d, 4> scaled_projections(int64_t width, int64_t height);

/// Camera 2 intrinsics K = P2'[:, :3] for the image size.
Eigen::Matrix3d scaled_intrinsics(int64_t width, int64_t height);

/// T_cam2_cam0 = [I | K^-1 P2[:, 3]]: rectified camera 0 -> rectified camera 2.
geometry::Pose T_cam2_cam0(int64_t width, int64_t height);

/// The odometry calibration of a synthetic sequence: P0..P3 scaled, and
/// Tr = T_cam0_lidar = [I | K^-1 P2[:, 3]]^-1 * T_cam_lidar, so that every KITTI reader gives back
/// T_cam_lidar.
data::KittiCalib make_synth_calib(int64_t width, int64_t height, const geometry::Pose& T_cam_lidar);

}  // namespace calibformer::synth
