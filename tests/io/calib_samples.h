#pragma once
/// @file Synthetic KITTI calibrations for the data tests (no real data needed).
#include <string>

#include "calibformer/geometry/pose.h"
#include "calibformer/io/kitti_calib.h"

namespace calibformer::testutil {

/// Camera 2 intrinsics used by the samples.
inline Eigen::Matrix3d sample_k() {
  Eigen::Matrix3d k;
  k << 700.0, 0.0, 600.0, 0.0, 710.0, 180.0, 0.0, 0.0, 1.0;
  return k;
}

/// P = K [I | b] for a camera offset b [m] in the rectified frame.
inline io::Matrix34d sample_projection(const Eigen::Vector3d& b) {
  io::Matrix34d p;
  p.leftCols<3>() = sample_k();
  p.col(3) = sample_k() * b;
  return p;
}

/// A calibration with a non-trivial R0_rect, Tr_velo_to_cam and stereo baseline.
inline io::KittiCalib sample_calib() {
  const std::array<io::Matrix34d, 4> p = {
      sample_projection({0, 0, 0}), sample_projection({-0.54, 0, 0}),
      sample_projection({0.06, -0.0004, 0.0027}), sample_projection({-0.47, 0.003, 0.0032})};
  const Eigen::Matrix3d r0 = geometry::rotation_from_euler({0.004, -0.007, 0.01});
  Eigen::Matrix3d lidar_axes;  // x forward, y left, z up -> x right, y down, z forward
  lidar_axes << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  const Eigen::Matrix3d r = geometry::rotation_from_euler({0.02, -0.01, 0.015}) * lidar_axes;
  const auto tr = geometry::pose_from_rt(r, Eigen::Vector3d(-0.004, -0.076, -0.27));
  return io::make_kitti_calib(p, r0, tr, io::CalibFormat::kObject);
}

}  // namespace calibformer::testutil
