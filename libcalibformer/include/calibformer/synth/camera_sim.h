#pragma once
/// @file Camera simulation: a pinhole camera ray-casts the scene snapshot (one ray per pixel
/// centre, pixel centres at integer coordinates as in K), shades with sun, sky light and
/// shadows, and adds blur, vignetting, exposure, tone curve and sensor noise. It also returns its
/// own depth buffer and surface ids, which the tests compare with the LiDAR.
#include <cstdint>
#include <vector>

#include "calibformer/geometry/pose.h"
#include "calibformer/synth/scene.h"
#include "calibformer/synth/synth_config.h"

namespace calibformer::synth {

/// Keys of a frame's random streams: KeyedRng(seed, {tag, sequence, frame, element}).
struct FrameKey {
  uint64_t seed = 0;
  uint64_t sequence = 0;
  uint64_t frame = 0;
};

/// A rendered frame, row-major, pixel (u, v) at index v * width + u.
struct CameraImage {
  int64_t width = 0;
  int64_t height = 0;
  std::vector<uint8_t> rgb;      ///< [H, W, 3] 8-bit RGB; empty when only depth was rendered
  std::vector<float> depth;      ///< [H, W] camera z of the first hit [m]; 0 for sky
  std::vector<int32_t> surface;  ///< [H, W] surface id of the first hit; kSkySurface for sky

  static constexpr int32_t kSkySurface = -1;
};

/// Surface id of a hit: one value per primitive face (ground included), for edge tests.
int32_t surface_id(const Hit& hit);

/// Renders camera 2 at T_world_camera (camera frame: x right, y down, z forward). A pinhole's
/// pixel (u, v) looks along normalise(K^-1 (u, v, 1)); any other lens model's along
/// camera.unproject(u, v), and a pixel without a ray (beyond a fisheye's image circle) stays
/// black, with depth 0 and the sky's surface id.
/// @param camera the lens, for cfg.width x cfg.height
/// @param colour false renders only depth and surface ids (no shading, no noise)
CameraImage render_camera(const SceneSnapshot& snapshot,
                          const geometry::Pose& T_world_camera,
                          const camera::Camera& camera,
                          const CameraConfig& cfg,
                          const FrameKey& key,
                          bool colour,
                          int threads);

/// Sky radiance (linear RGB) seen along a unit world direction.
Vec3 sky_radiance(const Lighting& lighting, const Vec3& dir);

}  // namespace calibformer::synth
