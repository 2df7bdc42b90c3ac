#include "calibformer/synth/kitti_rig.h"

#include <cmath>

namespace calibformer::synth {

std::array<io::Matrix34d, 4> kitti_2011_09_26_projections() {
  // P_rect_00 .. P_rect_03 from KITTI raw 2011_09_26 calib_cam_to_cam.txt (1242 x 375 images).
  std::array<io::Matrix34d, 4> P;
  P[0] << 7.215377e+02, 0.0, 6.095593e+02, 0.0,  //
      0.0, 7.215377e+02, 1.728540e+02, 0.0,      //
      0.0, 0.0, 1.0, 0.0;
  P[1] << 7.215377e+02, 0.0, 6.095593e+02, -3.875744e+02,  //
      0.0, 7.215377e+02, 1.728540e+02, 0.0,                //
      0.0, 0.0, 1.0, 0.0;
  P[2] << 7.215377e+02, 0.0, 6.095593e+02, 4.485728e+01,  //
      0.0, 7.215377e+02, 1.728540e+02, 2.163791e-01,      //
      0.0, 0.0, 1.0, 2.745884e-03;
  P[3] << 7.215377e+02, 0.0, 6.095593e+02, -3.395242e+02,  //
      0.0, 7.215377e+02, 1.728540e+02, 2.199936e+00,       //
      0.0, 0.0, 1.0, 2.729905e-03;
  return P;
}

geometry::Pose kitti_2011_09_26_T_cam_lidar() {
  // Computed from shared/realdata/kitti_raw_2011_09_26_000000/{calib_cam_to_cam.txt,
  // calib_velo_to_cam.txt} as [I | K^-1 P_rect_02[:, 3]] * R_rect_00 * [R | T], with R_rect_00
  // and R re-orthonormalised (SVD) as io::read_kitti_raw_calib does; tests/synth/
  // kitti_rig_test.cpp checks these numbers against that reader to 1e-9.
  Eigen::Matrix4d m;
  m << 0.00023477353029715056, -0.99994417735339214, -0.010563477573105492, 0.057052447946447093,
      0.01044940662427447, 0.010565354242128193, -0.99988958549978912, -0.075466721553870422,
      0.99994537589939914, 0.00012436553536736457, 0.010451303776255465, -0.26938692122605451, 0.0,
      0.0, 0.0, 1.0;
  return geometry::pose_from_matrix(m);
}

std::array<io::Matrix34d, 4> scaled_projections(int64_t width, int64_t height) {
  std::array<io::Matrix34d, 4> P = kitti_2011_09_26_projections();
  if (width == kKittiWidth && height == kKittiHeight) return P;
  const double sx = static_cast<double>(width) / static_cast<double>(kKittiWidth);
  const double sy = static_cast<double>(height) / static_cast<double>(kKittiHeight);
  for (auto& p : P) {
    p.row(0) *= sx;
    p.row(1) *= sy;
  }
  return P;
}

Eigen::Matrix3d scaled_intrinsics(int64_t width, int64_t height) {
  return scaled_projections(width, height)[2].leftCols<3>();
}

camera::Camera synth_camera(camera::LensModel lens, int64_t width, int64_t height) {
  using camera::LensModel;
  const int w = static_cast<int>(width), h = static_cast<int>(height);
  const Eigen::Matrix3d K = scaled_intrinsics(width, height);
  const double cx = 0.5 * (static_cast<double>(width) - 1.0);
  const double cy = 0.5 * (static_cast<double>(height) - 1.0);
  const double half_width = 0.5 * static_cast<double>(width);
  switch (lens) {
    case LensModel::kPinhole:
      return camera::Camera::pinhole(K, w, h);
    case LensModel::kRadtan:
      return camera::Camera::make(lens, w, h, K(0, 0), K(1, 1), K(0, 2), K(1, 2),
                                  {-3.691481e-01, 1.968681e-01, 1.353473e-03, 5.677587e-04});
    case LensModel::kEquidistant: {
      const double f = static_cast<double>(width) / M_PI;  // theta_d(pi / 2) ~ half the width
      return camera::Camera::make(lens, w, h, f, f, cx, cy, {0.02, -0.005, 0.001, 0.0});
    }
    case LensModel::kOmni: {
      const double xi = 1.0, f = xi * half_width;  // m(90 deg) = 1 / xi
      return camera::Camera::make(lens, w, h, f, f, cx, cy, {xi, -0.02, 0.005, 0.0, 0.0});
    }
    case LensModel::kDoubleSphere: {
      const double xi = -0.2, alpha = 0.59;
      // The normalised coordinate of a ray at 90 deg: 1 / (alpha d2 + (1 - alpha) xi).
      const double m90 = 1.0 / (alpha * std::sqrt(1.0 + xi * xi) + (1.0 - alpha) * xi);
      const double f = half_width / m90;
      return camera::Camera::make(lens, w, h, f, f, cx, cy, {xi, alpha});
    }
  }
  return camera::Camera::pinhole(K, w, h);
}

camera::Camera synth_camera(const CameraConfig& cfg) {
  if (cfg.K && cfg.lens == camera::LensModel::kPinhole) {
    return camera::Camera::pinhole(*cfg.K, static_cast<int>(cfg.width),
                                   static_cast<int>(cfg.height));
  }
  return synth_camera(cfg.lens, cfg.width, cfg.height);
}

std::array<io::Matrix34d, 4> projections_with(const Eigen::Matrix3d& K) {
  std::array<io::Matrix34d, 4> P = kitti_2011_09_26_projections();
  for (auto& p : P) {
    const Eigen::Vector3d b = p.leftCols<3>().inverse() * p.col(3);
    p.leftCols<3>() = K;
    p.col(3) = K * b;
  }
  return P;
}

geometry::Pose T_cam2_cam0_baseline() {
  const io::Matrix34d P2 = kitti_2011_09_26_projections()[2];
  geometry::Pose T = geometry::Pose::Identity();
  T.translation() = P2.leftCols<3>().inverse() * P2.col(3);
  return T;
}

io::KittiCalib make_synth_calib(const Eigen::Matrix3d& K, const geometry::Pose& T_cam_lidar) {
  const geometry::Pose Tr = T_cam2_cam0_baseline().inverse() * T_cam_lidar;
  return io::make_kitti_calib(projections_with(K), Eigen::Matrix3d::Identity(), Tr,
                              io::CalibFormat::kOdometry);
}

geometry::Pose T_cam2_cam0(int64_t width, int64_t height) {
  const io::Matrix34d P2 = scaled_projections(width, height)[2];
  geometry::Pose T = geometry::Pose::Identity();
  T.translation() = P2.leftCols<3>().inverse() * P2.col(3);
  return T;
}

io::KittiCalib make_synth_calib(int64_t width, int64_t height, const geometry::Pose& T_cam_lidar) {
  const geometry::Pose Tr = T_cam2_cam0(width, height).inverse() * T_cam_lidar;
  return io::make_kitti_calib(scaled_projections(width, height), Eigen::Matrix3d::Identity(), Tr,
                              io::CalibFormat::kOdometry);
}

}  // namespace calibformer::synth
