#pragma once
/// @file Domain randomisation of the synthetic rigs (docs/synth.md "Domain randomisation"): each
/// sequence draws a camera (size, field of view, principal point, lens), a LiDAR, a mount
/// (heading, tilt, offset) and a scene style from SynthConfig::randomise, keyed on
/// (seed, sequence) alone.
/// Example:
///   synth::SynthConfig cfg;
///   cfg.randomise.enabled = true;
///   const synth::RigDraw rig = synth::draw_rig(cfg, 3);  // sequence 03's rig
#include <cstdint>
#include <string>

#include "calibformer/geometry/pose.h"
#include "calibformer/synth/scene.h"
#include "calibformer/synth/synth_config.h"

namespace calibformer::synth {

/// One sequence's draw.
struct RigDraw {
  CameraConfig camera;    ///< size, lens, K (pinhole), noise, blur, vignetting
  double hfov_rad = 0.0;  ///< horizontal field of view of the pinhole drawn (0: lens)
  LidarConfig lidar;      ///< lidar_preset(lidar_name), with the config's point order
  std::string lidar_name;
  geometry::Pose T_cam_lidar;  ///< LiDAR -> camera
  double heading_rad = 0.0;    ///< camera heading about the LiDAR's up axis, left positive
  SurfaceStyle style;          ///< albedo and reflectance gains
  double exposure_gain = 1.0;
  double sun_gain = 1.0;
  double sky_gain = 1.0;
};

/// The draw of sequence `sequence` from config.randomise (which must be enabled).
/// @throws ConfigError when config.randomise is invalid.
RigDraw draw_rig(const SynthConfig& config, int64_t sequence);

/// Applies a draw's style and lighting gains to a generated scene.
void apply_style(const RigDraw& draw, Scene* scene);

}  // namespace calibformer::synth
