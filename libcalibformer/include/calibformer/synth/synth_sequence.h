#pragma once
/// @file One synthetic sequence: its street, ego path, true LiDAR mount and per-frame sensor
/// poses, and the rendering of a frame (camera image + depth, LiDAR scan).
#include <cstdint>
#include <optional>

#include "calibformer/geometry/pose.h"
#include "calibformer/synth/camera_sim.h"
#include "calibformer/synth/lidar_sim.h"
#include "calibformer/synth/randomise.h"
#include "calibformer/synth/street_generator.h"
#include "calibformer/synth/synth_config.h"

namespace calibformer::synth {

/// The true T_cam_lidar of a sequence: config.mount when set, else dT * T_base (dT from
/// geometry::sample_perturbation, Euler, left-multiplied in the camera frame) with T_base =
/// kitti_2011_09_26_T_cam_lidar() and dT keyed on (seed, sequence).
geometry::Pose sample_mount(const SynthConfig& config, int64_t sequence);

/// A rendered frame.
struct SynthFrame {
  CameraImage image;
  LidarScan scan;
  std::vector<CameraImage> rig_images;  ///< one per config.rig_cameras, in their order
};

/// Everything that defines sequence `sequence` of a dataset. Cheap to build (no rendering).
/// The camera is rigidly mounted: T_world_camera = T_world_lidar * T_cam_lidar^-1.
class SynthSequence {
 public:
  /// @throws ConfigError when the config is invalid.
  SynthSequence(const SynthConfig& config, int64_t sequence);

  int64_t index() const { return sequence_; }
  const SynthWorld& world() const { return world_; }
  const geometry::Pose& T_cam_lidar() const { return T_cam_lidar_; }
  const Eigen::Matrix3d& K() const { return K_; }
  /// The sequence's camera and LiDAR: the config's, or its randomised draw's.
  const CameraConfig& camera_config() const { return config_.camera; }
  const LidarConfig& lidar_config() const { return config_.lidar; }
  /// The randomised draw (config.randomise.enabled), else empty.
  const std::optional<RigDraw>& draw() const { return draw_; }
  /// Camera 2: synth_camera(camera_config()); its K() is K().
  const camera::Camera& camera() const { return camera_; }
  /// Rig camera i (config.rig_cameras[i]): its lens and T_cami_cam (camera 2 -> camera i).
  const camera::Camera& rig_camera(size_t i) const { return rig_lenses_[i]; }
  const geometry::Pose& T_rig_cam(size_t i) const { return T_rig_cam_[i]; }
  /// Capture time of a frame [s] (frame / frame_rate).
  double time(int64_t frame) const;
  geometry::Pose T_world_lidar(int64_t frame) const;
  /// Rectified camera 2 (image_2) in the world frame.
  geometry::Pose T_world_camera(int64_t frame) const;
  /// KITTI odometry pose: rectified camera 0 at `frame` in the frame of camera 0 at frame 0.
  geometry::Pose kitti_pose(int64_t frame) const;
  FrameKey key(int64_t frame) const;
  /// Renders the camera image (colour, or depth and surfaces only) and the LiDAR scan.
  SynthFrame render(int64_t frame, bool colour = true) const;

 private:
  SynthConfig config_;  ///< with the draw's camera and LiDAR when randomised
  int64_t sequence_;
  std::optional<RigDraw> draw_;
  SynthWorld world_;
  geometry::Pose T_cam_lidar_;
  geometry::Pose T_cam2_cam0_;
  Eigen::Matrix3d K_;
  camera::Camera camera_;
  std::vector<camera::Camera> rig_lenses_;
  std::vector<geometry::Pose> T_rig_cam_;
};

}  // namespace calibformer::synth
