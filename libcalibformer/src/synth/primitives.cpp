#include "calibformer/synth/primitives.h"

#include <algorithm>
#include <cmath>

#include "intersect_impl.h"

namespace calibformer::synth {

Primitive make_box(const Vec3& center, const Vec3& half, float yaw, uint16_t material) {
  Primitive p;
  p.kind = PrimitiveKind::kBox;
  p.material = material;
  p.center = center;
  p.size = half;
  p.axis = Vec3(std::cos(yaw), std::sin(yaw), 0.0f);
  return p;
}

Primitive make_cylinder(
    const Vec3& center, const Vec3& axis, float radius, float half_length, uint16_t material) {
  Primitive p;
  p.kind = PrimitiveKind::kCylinder;
  p.material = material;
  p.center = center;
  p.size = Vec3(radius, half_length, 0.0f);
  p.axis = axis.normalized();
  return p;
}

Primitive make_ellipsoid(const Vec3& center, const Vec3& radii, uint16_t material) {
  Primitive p;
  p.kind = PrimitiveKind::kEllipsoid;
  p.material = material;
  p.center = center;
  p.size = radii;
  return p;
}

Eigen::AlignedBox3f primitive_bounds(const Primitive& prim) {
  Vec3 extent = prim.size;  // ellipsoid
  switch (prim.kind) {
    case PrimitiveKind::kBox: {
      const float c = std::abs(prim.axis.x()), s = std::abs(prim.axis.y());
      extent = Vec3(c * prim.size.x() + s * prim.size.y(), s * prim.size.x() + c * prim.size.y(),
                    prim.size.z());
      break;
    }
    case PrimitiveKind::kCylinder: {
      const float r = prim.size.x(), hl = prim.size.y();
      for (int i = 0; i < 3; ++i) {
        const float a = prim.axis[i];
        extent[i] = hl * std::abs(a) + r * std::sqrt(std::max(0.0f, 1.0f - a * a));
      }
      break;
    }
    case PrimitiveKind::kEllipsoid:
      extent = prim.size;
      break;
  }
  return Eigen::AlignedBox3f(prim.center - extent, prim.center + extent);
}

bool intersect_primitive(
    const Primitive& prim, const Ray& ray, float t_min, float t_max, Hit* hit) {
  return detail::intersect_any_kind(prim, ray, t_min, t_max, hit);
}

}  // namespace calibformer::synth
