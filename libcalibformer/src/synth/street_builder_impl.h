#pragma once
/// @file Helpers shared by the street generator's stages (buildings, objects, vehicles).
#include <cstdint>
#include <initializer_list>
#include <vector>

#include "calibformer/core/keyed_rng.h"
#include "calibformer/synth/scene.h"
#include "calibformer/synth/trajectory.h"

namespace calibformer::synth::detail {

/// Stage keys of the scene generator's random streams (never reorder: changes every scene).
enum class Stage : uint64_t {
  kLayout = 1,
  kLighting,
  kEgo,
  kSlabs,
  kBuildings,
  kBackRow,
  kFrontage,
  kTrees,
  kLights,
  kSigns,
  kPedestrians,
  kClutter,
  kParked,
  kMoving,
  kMaterials,
};

/// Appends materials and primitives to a scene, and hands out keyed random streams.
class StreetBuilder {
 public:
  StreetBuilder(Scene* scene, uint64_t seed, uint64_t sequence)
      : scene_(scene), seed_(seed), sequence_(sequence) {}

  /// A fresh stream for (seed, sequence, stage, index).
  core::KeyedRng rng(Stage stage, uint64_t index) const {
    return core::KeyedRng(seed_, {0x5343454E45ULL, sequence_, static_cast<uint64_t>(stage), index});
  }
  uint16_t add_material(const Material& m);
  void add(const Primitive& p) { scene_->static_primitives.push_back(p); }
  Scene& scene() { return *scene_; }
  const RoadLayout& road() const { return scene_->road; }
  /// Whether [x0, x1] overlaps a cross street widened by `margin` [m].
  bool near_crossing(float x0, float x1, float margin) const;
  /// |y| of the back of the sidewalk on side +1 (left) or -1 (right).
  float sidewalk_back(int side) const;
  /// |y| of the kerb on a side.
  float kerb(int side) const;

 private:
  Scene* scene_;
  uint64_t seed_;
  uint64_t sequence_;
};

inline float uniform(core::KeyedRng& rng, double lo, double hi) {
  return static_cast<float>(rng.uniform(lo, hi));
}
inline bool chance(core::KeyedRng& rng, double p) { return rng.uniform() < p; }
/// A material with the common fields set; `param` stays zero.
inline Material material(MaterialKind kind,
                         const Vec3& albedo,
                         const Vec3& albedo2,
                         float reflectance,
                         float specular,
                         uint32_t texture_seed) {
  Material m;
  m.kind = kind;
  m.albedo = albedo;
  m.albedo2 = albedo2;
  m.reflectance = reflectance;
  m.specular = specular;
  m.texture_seed = texture_seed;
  return m;
}

/// Picks one of the colours.
Vec3 pick(core::KeyedRng& rng, std::initializer_list<Vec3> colours);

/// Car parts (body, cabin, four wheels) at ground position (x, y), heading `yaw`.
std::vector<Primitive> make_car(StreetBuilder& b, core::KeyedRng& rng, float x, float y, float yaw);

void add_sidewalk_slabs(StreetBuilder& b);
void add_buildings(StreetBuilder& b);
void add_street_furniture(StreetBuilder& b);
void add_vegetation(StreetBuilder& b);
void add_vehicles(StreetBuilder& b, const EgoTrajectory& ego, double duration_s);

}  // namespace calibformer::synth::detail
