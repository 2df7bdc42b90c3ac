#include "calibformer/synth/trajectory.h"

#include <cmath>

namespace calibformer::synth {

double EgoTrajectory::distance(double t) const { return speed_mps * t + 0.5 * accel_mps2 * t * t; }

geometry::Pose EgoTrajectory::T_world_vehicle(double t) const {
  const double w_sway = 2.0 * M_PI / sway_period_s;
  const double w_body = 2.0 * M_PI / body_period_s;
  const double x = x0_m + distance(t);
  const double y = lane_y_m + sway_m * std::sin(w_sway * t + sway_phase_rad);
  const double vx = speed_mps + accel_mps2 * t;
  const double vy = sway_m * w_sway * std::cos(w_sway * t + sway_phase_rad);
  const double yaw = std::atan2(vy, vx);
  const double pitch = pitch_amp_rad * std::sin(w_body * t + body_phase_rad);
  const double roll = roll_amp_rad * std::sin(0.77 * w_body * t + 2.0 * body_phase_rad);
  const Eigen::Matrix3d r = geometry::rotation_from_euler(Eigen::Vector3d(roll, pitch, yaw));
  return geometry::pose_from_rt(r, Eigen::Vector3d(x, y, 0.0));
}

geometry::Pose EgoTrajectory::T_world_lidar(double t) const {
  geometry::Pose T_vehicle_lidar = geometry::Pose::Identity();
  T_vehicle_lidar.translation() = Eigen::Vector3d(0.0, 0.0, lidar_height_m);
  return T_world_vehicle(t) * T_vehicle_lidar;
}

}  // namespace calibformer::synth
