#include "calibformer/synth/scene.h"

#include <algorithm>
#include <cmath>

namespace calibformer::synth {
namespace {

std::vector<Primitive> primitives_at(const Scene& scene, double time_s) {
  std::vector<Primitive> prims = scene.static_primitives;
  const auto t = static_cast<float>(time_s);
  for (const MovingObject& mover : scene.movers) {
    for (Primitive p : mover.parts) {
      p.center += mover.velocity * t;
      prims.push_back(p);
    }
  }
  return prims;
}

/// Distance to the ground plane z = 0 along the ray, or INFINITY.
float ground_distance(const Ray& ray) {
  if (ray.dir.z() >= -1e-7f || ray.origin.z() <= 0.0f) return INFINITY;
  return -ray.origin.z() / ray.dir.z();
}

}  // namespace

SceneSnapshot::SceneSnapshot(const Scene& scene, double time_s)
    : scene_(&scene), bvh_(primitives_at(scene, time_s)) {}

bool SceneSnapshot::intersect(const Ray& ray, float t_max, Hit* hit) const {
  const float tg = ground_distance(ray);
  if (bvh_.intersect(ray, kRayEpsilon, std::min(t_max, tg), hit)) return true;
  if (tg > t_max || tg < kRayEpsilon) return false;
  hit->t = tg;
  hit->primitive = kGroundPrimitive;
  hit->face = 5;
  hit->normal = Vec3::UnitZ();
  hit->local = ray.origin + tg * ray.dir;
  return true;
}

bool SceneSnapshot::occluded(const Ray& ray, float t_max) const {
  const float tg = ground_distance(ray);
  if (tg >= kRayEpsilon && tg <= t_max) return true;
  return bvh_.occluded(ray, kRayEpsilon, t_max);
}

const Primitive& SceneSnapshot::primitive(int32_t index) const {
  return bvh_.primitives()[static_cast<size_t>(index)];
}

SurfaceSample SceneSnapshot::surface(const Ray& ray, const Hit& hit, float footprint) const {
  SurfaceSample s = unstyled_surface(ray, hit, footprint);
  const SurfaceStyle& style = scene_->style;
  if (style.identity()) return s;
  s.albedo = s.albedo.cwiseProduct(style.albedo_gain).cwiseMin(1.0f);
  s.reflectance = std::min(1.0f, s.reflectance * style.reflectance_gain);
  return s;
}

SurfaceSample SceneSnapshot::unstyled_surface(const Ray& ray,
                                              const Hit& hit,
                                              float footprint) const {
  const Vec3 p = ray.origin + hit.t * ray.dir;
  const RoadLayout& road = scene_->road;
  if (hit.primitive == kGroundPrimitive) return sample_ground(road, p.x(), p.y(), false, footprint);
  const Primitive& prim = primitive(hit.primitive);
  const Material& m = scene_->materials[prim.material];
  if (m.kind == MaterialKind::kGround) return sample_ground(road, p.x(), p.y(), false, footprint);
  if (m.kind == MaterialKind::kKerbSlab && hit.face == 5) {
    return sample_ground(road, p.x(), p.y(), true, footprint);
  }
  return sample_material(m, prim, hit, p, footprint);
}

}  // namespace calibformer::synth
