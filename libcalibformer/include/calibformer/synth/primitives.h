#pragma once
/// @file Ray-casting primitives of the synthetic scenes: boxes turned about z, capped cylinders
/// with any axis, and axis-aligned ellipsoids (float32, world frame: x along the road, y left,
/// z up, metres). The ground plane z = 0 is not a primitive; SceneSnapshot handles it.
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace calibformer::synth {

using Vec3 = Eigen::Vector3f;

/// A ray; `dir` must be a unit vector so that t is a distance [m].
struct Ray {
  Vec3 origin = Vec3::Zero();
  Vec3 dir = Vec3::UnitX();
};

enum class PrimitiveKind : uint8_t { kBox, kCylinder, kEllipsoid };

/// One primitive. Build it with make_box / make_cylinder / make_ellipsoid.
struct Primitive {
  PrimitiveKind kind = PrimitiveKind::kBox;
  uint16_t material = 0;       ///< index into Scene::materials
  Vec3 center = Vec3::Zero();  ///< [m]
  Vec3 size = Vec3::Ones();    ///< box: half extents; cylinder: (radius, half length, 0);
                               ///< ellipsoid: radii [m]
  Vec3 axis = Vec3::UnitX();   ///< box: its local x axis (cos yaw, sin yaw, 0); cylinder: axis
};

/// Where a ray met a primitive.
struct Hit {
  float t = 0.0f;               ///< distance along the ray [m]
  int32_t primitive = -1;       ///< primitive index, kGroundPrimitive for the ground plane
  uint8_t face = 0;             ///< box: 2 * axis + (1 if the + side); cylinder: 0 side, 1 cap
  Vec3 normal = Vec3::UnitZ();  ///< unit world normal, facing the ray's origin
  Vec3 local = Vec3::Zero();    ///< box: hit point in the box frame (from its centre);
                                ///< cylinder: (axial coordinate, radial distance, 0)
};

constexpr int32_t kGroundPrimitive = -2;

/// Box with half extents `half` [m], turned by `yaw` [rad] about z.
Primitive make_box(const Vec3& center, const Vec3& half, float yaw, uint16_t material);
/// Capped cylinder; `axis` is normalised here.
Primitive make_cylinder(
    const Vec3& center, const Vec3& axis, float radius, float half_length, uint16_t material);
/// Axis-aligned ellipsoid with radii [m].
Primitive make_ellipsoid(const Vec3& center, const Vec3& radii, uint16_t material);

/// Axis-aligned bounds of a primitive.
Eigen::AlignedBox3f primitive_bounds(const Primitive& prim);

/// Nearest intersection with t in [t_min, t_max]; fills `hit` (primitive index left unset).
bool intersect_primitive(const Primitive& prim, const Ray& ray, float t_min, float t_max, Hit* hit);

}  // namespace calibformer::synth
