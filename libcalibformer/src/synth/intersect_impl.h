#pragma once
/// @file Ray-primitive intersection, inline so that the BVH traversal loop can inline it.
#include <cmath>
#include <utility>

#include "calibformer/synth/primitives.h"

namespace calibformer::synth::detail {

constexpr float kParallelEps = 1e-9f;

inline bool intersect_box(const Primitive& b, const Ray& ray, float t_min, float t_max, Hit* hit) {
  const float c = b.axis.x(), s = b.axis.y();
  const Vec3 o = ray.origin - b.center;
  const float lo[3] = {c * o.x() + s * o.y(), -s * o.x() + c * o.y(), o.z()};
  const float ld[3] = {c * ray.dir.x() + s * ray.dir.y(), -s * ray.dir.x() + c * ray.dir.y(),
                       ray.dir.z()};
  float t_near = -INFINITY, t_far = INFINITY;
  int near_axis = 0, far_axis = 0;
  for (int i = 0; i < 3; ++i) {
    const float h = b.size[i];
    if (std::abs(ld[i]) < kParallelEps) {
      if (lo[i] < -h || lo[i] > h) return false;
      continue;
    }
    const float inv = 1.0f / ld[i];
    float t0 = (-h - lo[i]) * inv, t1 = (h - lo[i]) * inv;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) t_near = t0, near_axis = i;
    if (t1 < t_far) t_far = t1, far_axis = i;
    if (t_near > t_far) return false;
  }
  int axis;
  float t;
  if (t_near >= t_min) {
    t = t_near, axis = near_axis;
  } else {
    t = t_far, axis = far_axis;  // the ray starts inside the box
  }
  if (t < t_min || t > t_max) return false;
  hit->t = t;
  Vec3 local(lo[0] + t * ld[0], lo[1] + t * ld[1], lo[2] + t * ld[2]);
  const bool positive = local[axis] > 0.0f;
  hit->face = static_cast<uint8_t>(2 * axis + (positive ? 1 : 0));
  hit->local = local;
  Vec3 n_local = Vec3::Zero();
  n_local[axis] = positive ? 1.0f : -1.0f;
  Vec3 n(c * n_local.x() - s * n_local.y(), s * n_local.x() + c * n_local.y(), n_local.z());
  hit->normal = n.dot(ray.dir) > 0.0f ? -n : n;
  return true;
}

inline bool intersect_cylinder(
    const Primitive& cy, const Ray& ray, float t_min, float t_max, Hit* hit) {
  const Vec3& a = cy.axis;
  const float r = cy.size.x(), hl = cy.size.y();
  const Vec3 o = ray.origin - cy.center;
  const float od = o.dot(a), dd = ray.dir.dot(a);
  const Vec3 op = o - od * a, dp = ray.dir - dd * a;
  float best = INFINITY;
  uint8_t face = 0;
  const float qa = dp.squaredNorm();
  if (qa > kParallelEps) {
    const float qb = op.dot(dp), qc = op.squaredNorm() - r * r;
    const float disc = qb * qb - qa * qc;
    if (disc >= 0.0f) {
      const float sq = std::sqrt(disc);
      for (const float t : {(-qb - sq) / qa, (-qb + sq) / qa}) {
        if (t >= t_min && t <= t_max && std::abs(od + t * dd) <= hl) {
          best = t;
          break;
        }
      }
    }
  }
  if (std::abs(dd) > kParallelEps) {
    for (const float cap : {-hl, hl}) {
      const float t = (cap - od) / dd;
      if (t >= t_min && t <= t_max && t < best && (op + t * dp).squaredNorm() <= r * r) {
        best = t;
        face = 1;
      }
    }
  }
  if (!std::isfinite(best)) return false;
  hit->t = best;
  hit->face = face;
  const Vec3 radial = op + best * dp;
  hit->local = Vec3(od + best * dd, radial.norm(), 0.0f);
  Vec3 n = face == 1 ? Vec3((od + best * dd > 0.0f ? 1.0f : -1.0f) * a) : radial.normalized();
  hit->normal = n.dot(ray.dir) > 0.0f ? -n : n;
  return true;
}

inline bool intersect_ellipsoid(
    const Primitive& e, const Ray& ray, float t_min, float t_max, Hit* hit) {
  const Vec3 inv = e.size.cwiseInverse();
  const Vec3 o = (ray.origin - e.center).cwiseProduct(inv);
  const Vec3 d = ray.dir.cwiseProduct(inv);
  const float qa = d.squaredNorm(), qb = o.dot(d), qc = o.squaredNorm() - 1.0f;
  const float disc = qb * qb - qa * qc;
  if (disc < 0.0f) return false;
  const float sq = std::sqrt(disc);
  float t = (-qb - sq) / qa;
  if (t < t_min) t = (-qb + sq) / qa;
  if (t < t_min || t > t_max) return false;
  hit->t = t;
  hit->face = 0;
  const Vec3 unit = o + t * d;
  hit->local = unit;
  const Vec3 n = unit.cwiseProduct(inv).normalized();
  hit->normal = n.dot(ray.dir) > 0.0f ? -n : n;
  return true;
}

inline bool intersect_any_kind(
    const Primitive& prim, const Ray& ray, float t_min, float t_max, Hit* hit) {
  switch (prim.kind) {
    case PrimitiveKind::kBox:
      return intersect_box(prim, ray, t_min, t_max, hit);
    case PrimitiveKind::kCylinder:
      return intersect_cylinder(prim, ray, t_min, t_max, hit);
    case PrimitiveKind::kEllipsoid:
      return intersect_ellipsoid(prim, ray, t_min, t_max, hit);
  }
  return false;
}

}  // namespace calibformer::synth::detail
