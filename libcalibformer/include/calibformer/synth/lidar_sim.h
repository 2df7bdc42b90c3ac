#pragma once
/// @file Spinning LiDAR simulation (HDL-64E-like): one ray per (beam, azimuth column) from the
/// sensor centre, range noise, random and weak-return dropouts, no return from sky or beyond
/// max range, reflectance from the material with incidence and range falloff.
#include <cstdint>
#include <vector>

#include "calibformer/geometry/pose.h"
#include "calibformer/synth/camera_sim.h"
#include "calibformer/synth/scene.h"
#include "calibformer/synth/synth_config.h"

namespace calibformer::synth {

/// A scan in the LiDAR frame (x forward, y left, z up), by default ordered beam by beam (top beam
/// first), each beam sweeping from azimuth +180 deg (behind) clockwise seen from above, as
/// KITTI's; LidarConfig::point_order can store it in azimuth order or shuffled.
struct LidarScan {
  std::vector<float> points;  ///< [N, 4] rows (x, y, z [m], reflectance in [0, 1])
  int64_t num_rays = 0;       ///< beams * columns
  int64_t num_points() const { return static_cast<int64_t>(points.size() / 4); }
};

/// Beam elevations [rad], top beam first.
std::vector<double> lidar_elevations(const LidarConfig& cfg);

/// Scans the snapshot from T_world_lidar. Random draws: KeyedRng(seed, {tag, sequence, frame,
/// beam}), a fixed number per ray, so the result never depends on `threads`.
LidarScan simulate_lidar(const SceneSnapshot& snapshot,
                         const geometry::Pose& T_world_lidar,
                         const LidarConfig& cfg,
                         const FrameKey& key,
                         int threads);

}  // namespace calibformer::synth
