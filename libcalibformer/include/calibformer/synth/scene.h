#pragma once
/// @file A synthetic street scene (static primitives, moving cars, lighting) and its snapshot at
/// one instant, which the camera and the LiDAR ray-cast.
#include <vector>

#include "calibformer/synth/bvh.h"
#include "calibformer/synth/material.h"
#include "calibformer/synth/road_layout.h"

namespace calibformer::synth {

/// Sun, sky and haze; also the camera exposure of the sequence.
struct Lighting {
  Vec3 sun_dir{0.3f, 0.4f, 0.8f};      ///< unit vector towards the sun (world)
  Vec3 sun_rgb{3.0f, 2.9f, 2.7f};      ///< direct irradiance (linear)
  Vec3 ambient_rgb{0.7f, 0.8f, 1.0f};  ///< sky irradiance on an upward-facing surface
  Vec3 sky_zenith{0.25f, 0.45f, 0.85f};
  Vec3 sky_horizon{0.75f, 0.82f, 0.9f};
  float clouds = 0.3f;    ///< cloud cover in [0, 1]
  float haze_m = 600.0f;  ///< distance at which haze hides 63 % of a surface [m]
  float exposure = 1.0f;  ///< camera exposure multiplier of the sequence
  Vec3 white_balance{1.0f, 1.0f, 1.0f};
  uint32_t sky_seed = 0;
};

/// Primitives that move rigidly with constant velocity (cars); `parts` are at time 0.
struct MovingObject {
  std::vector<Primitive> parts;
  Vec3 velocity = Vec3::Zero();  ///< [m/s]
};

/// Appearance gains of every surface of a sequence (domain randomisation); identity by default.
/// Albedo is clamped to [0, 1] per channel, reflectance to [0, 1].
struct SurfaceStyle {
  Vec3 albedo_gain{1.0f, 1.0f, 1.0f};
  float reflectance_gain = 1.0f;
  bool identity() const { return albedo_gain == Vec3::Ones() && reflectance_gain == 1.0f; }
};

/// Everything the generator makes for one sequence.
struct Scene {
  RoadLayout road;
  Lighting lighting;
  SurfaceStyle style;
  std::vector<Material> materials;
  std::vector<Primitive> static_primitives;
  std::vector<MovingObject> movers;
};

/// The scene frozen at one time, with its BVH. The ground plane z = 0 is intersected
/// analytically. Thread-safe for concurrent queries; keeps a reference to `scene`.
class SceneSnapshot {
 public:
  SceneSnapshot(const Scene& scene, double time_s);

  /// Nearest hit with t in [kRayEpsilon, t_max] (ground included).
  bool intersect(const Ray& ray, float t_max, Hit* hit) const;
  /// Any hit with t in [kRayEpsilon, t_max].
  bool occluded(const Ray& ray, float t_max) const;
  /// Material sample at a hit of `ray`, with the scene's style; footprint [m] is the sensor's
  /// spot size there.
  SurfaceSample surface(const Ray& ray, const Hit& hit, float footprint) const;
  /// The material sample before the scene's style.
  SurfaceSample unstyled_surface(const Ray& ray, const Hit& hit, float footprint) const;
  /// The primitive of a hit index (not the ground).
  const Primitive& primitive(int32_t index) const;

  const Scene& scene() const { return *scene_; }
  const Bvh& bvh() const { return bvh_; }

  static constexpr float kRayEpsilon = 1e-3f;  ///< [m], keeps shadow rays off their surface

 private:
  const Scene* scene_;
  Bvh bvh_;
};

}  // namespace calibformer::synth
