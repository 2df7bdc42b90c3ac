#pragma once
/// @file Calibration errors in the paper's format (Table I) and summary statistics.
/// Residual E = T_est * T_gt^-1 (both T_cam_lidar). X/Y/Z = |t(E)| per camera axis in cm;
/// roll/pitch/yaw = |rx|, |ry|, |rz| of euler_from_rotation(R(E)) in degrees.
#include <vector>

#include "calibformer/geometry/pose.h"

namespace calibformer::geometry {

struct PoseError {
  Eigen::Vector3d translation_cm = Eigen::Vector3d::Zero();  ///< |x|, |y|, |z| of t(E) [cm]
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();    ///< |roll|, |pitch|, |yaw| [deg]
  double translation_l2_cm = 0.0;                            ///< ||t(E)|| [cm]
  double geodesic_deg = 0.0;                                 ///< rotation angle of R(E) [deg]
};

/// Per-frame error of an estimate against the ground truth.
PoseError pose_error(const Pose& T_est, const Pose& T_gt);

struct ErrorSummary {
  Eigen::Vector3d translation_cm = Eigen::Vector3d::Zero();  ///< per-axis means X, Y, Z [cm]
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();    ///< per-axis means roll, pitch, yaw
  double translation_mean_cm = 0.0;  ///< mean of the three axis means (paper's "Mean")
  double rotation_mean_deg = 0.0;    ///< mean of the three axis means (paper's "Mean")
  double translation_l2_mean_cm = 0.0;
  double translation_l2_median_cm = 0.0;
  double translation_l2_p95_cm = 0.0;
  double geodesic_mean_deg = 0.0;
  double geodesic_median_deg = 0.0;
  double geodesic_p95_deg = 0.0;
  size_t frames = 0;
};

/// Summary over frames; an empty input gives an all-zero summary with frames = 0.
ErrorSummary summarize_errors(const std::vector<PoseError>& errors);

/// Fraction of frames with translation_l2_cm <= max_cm and geodesic_deg <= max_deg.
double success_rate(const std::vector<PoseError>& errors, double max_cm, double max_deg);

}  // namespace calibformer::geometry
