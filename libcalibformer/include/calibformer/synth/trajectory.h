#pragma once
/// @file The ego vehicle's motion along the road: smooth speed, a gentle lane sway, and small
/// pitch/roll oscillations of the body (so sensor poses are not purely planar).
#include "calibformer/geometry/pose.h"

namespace calibformer::synth {

/// Vehicle frame: x forward, y left, z up, origin on the ground below the LiDAR.
/// The LiDAR sits `lidar_height_m` above it with the same axes.
struct EgoTrajectory {
  double x0_m = 0.0;        ///< x at t = 0 [m]
  double speed_mps = 8.0;   ///< speed at t = 0 [m/s]
  double accel_mps2 = 0.0;  ///< constant acceleration [m/s^2]
  double lane_y_m = -1.65;  ///< lane centre [m]
  double sway_m = 0.15;     ///< lateral sway amplitude [m]
  double sway_period_s = 7.0;
  double sway_phase_rad = 0.0;
  double pitch_amp_rad = 0.004;  ///< body pitch amplitude
  double roll_amp_rad = 0.003;   ///< body roll amplitude
  double body_period_s = 1.3;    ///< period of the pitch/roll oscillation
  double body_phase_rad = 0.0;
  double lidar_height_m = 1.73;  ///< KITTI's HDL-64E height [m]

  /// Distance travelled along x by time t [m] (from x0).
  double distance(double t) const;
  /// T_world_vehicle at time t [s].
  geometry::Pose T_world_vehicle(double t) const;
  /// T_world_lidar at time t [s].
  geometry::Pose T_world_lidar(double t) const;
};

}  // namespace calibformer::synth
