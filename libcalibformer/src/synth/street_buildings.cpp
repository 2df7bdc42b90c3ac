/// Sidewalk slabs, building facades (with ledges and balconies), a back row of taller blocks,
/// and front-garden fences, hedges and walls.
#include <algorithm>
#include <cmath>

#include "street_builder_impl.h"

namespace calibformer::synth::detail {
namespace {

constexpr float kSlabChunk = 20.0f;  ///< slabs are cut along x so BVH boxes stay small [m]
constexpr float kSlabDepth = 70.0f;  ///< how far the raised ground extends from the kerb [m]

Material facade_material(core::KeyedRng& rng) {
  Material m;
  m.kind = MaterialKind::kFacade;
  const int style = chance(rng, 0.25) ? 1 : (chance(rng, 0.2) ? 2 : 0);
  if (style == 1) {
    m.albedo = pick(rng, {Vec3(0.33f, 0.12f, 0.07f), Vec3(0.22f, 0.09f, 0.06f),
                          Vec3(0.4f, 0.22f, 0.12f), Vec3(0.3f, 0.25f, 0.2f)});
  } else {
    m.albedo =
        pick(rng, {Vec3(0.62f, 0.6f, 0.54f), Vec3(0.56f, 0.46f, 0.32f), Vec3(0.6f, 0.46f, 0.22f),
                   Vec3(0.6f, 0.43f, 0.38f), Vec3(0.36f, 0.36f, 0.35f), Vec3(0.4f, 0.45f, 0.5f),
                   Vec3(0.42f, 0.5f, 0.38f), Vec3(0.5f, 0.5f, 0.48f), Vec3(0.7f, 0.68f, 0.64f)});
  }
  m.albedo *= uniform(rng, 0.8, 1.15);
  m.albedo2 = pick(rng, {Vec3(0.75f, 0.75f, 0.72f), Vec3(0.08f, 0.08f, 0.08f),
                         Vec3(0.25f, 0.14f, 0.07f), Vec3(0.5f, 0.5f, 0.5f)});
  m.reflectance = 0.15f + 0.45f * m.albedo.mean() + uniform(rng, -0.05, 0.05);
  m.texture_seed = static_cast<uint32_t>(rng.next_u64());
  m.param = {uniform(rng, 2.8, 3.6), uniform(rng, 0.9, 1.6),    uniform(rng, 1.2, 1.8),
             uniform(rng, 2.4, 4.0), static_cast<float>(style), chance(rng, 0.35) ? 1.0f : 0.0f};
  m.param[3] = std::max(m.param[3], m.param[1] + 0.8f);
  return m;
}

/// Horizontal ledges at floor lines, or balconies on some columns.
void add_facade_relief(
    StreetBuilder& b, core::KeyedRng& rng, const Primitive& house, int side, const Material& m) {
  const float floor_h = m.param[0], base = house.center.z() - house.size.z();
  const float front = house.center.y() - static_cast<float>(side) * house.size.y();
  const auto floors = static_cast<int>(2.0f * house.size.z() / floor_h);
  if (chance(rng, 0.35)) {
    const uint16_t trim = b.add_material(material(MaterialKind::kPlain, m.albedo2 * 0.9f, m.albedo2,
                                                  m.reflectance + 0.1f, 0.0f, m.texture_seed + 1u));
    for (int f = 1; f < floors; ++f) {
      b.add(make_box(Vec3(house.center.x(), front - side * 0.1f, base + f * floor_h - 0.05f),
                     Vec3(house.size.x(), 0.1f, 0.07f), 0.0f, trim));
    }
  } else if (chance(rng, 0.35) && floors >= 2) {
    const uint16_t slab = b.add_material(material(MaterialKind::kPlain, Vec3::Constant(0.45f),
                                                  Vec3::Constant(0.45f), 0.35f, 0.0f, 3u));
    const uint16_t rail =
        b.add_material(material(MaterialKind::kMetal, m.albedo2 * 0.8f, m.albedo2, 0.3f, 0.2f, 4u));
    const float width = 2.0f * house.size.x(), sp = m.param[3];
    const int n_cols = std::max(1, static_cast<int>((width - 0.8f) / sp));
    const float x_start = house.center.x() - house.size.x() + 0.5f * (width - n_cols * sp);
    for (int c = static_cast<int>(rng.uniform_index(2)); c < n_cols; c += 2) {
      const float xc = x_start + (static_cast<float>(c) + 0.5f) * sp;
      for (int f = 1; f < floors; ++f) {
        const float z = base + f * floor_h;
        b.add(make_box(Vec3(xc, front - side * 0.5f, z + 0.06f), Vec3(0.75f, 0.5f, 0.06f), 0.0f,
                       slab));
        b.add(make_box(Vec3(xc, front - side * 0.97f, z + 0.55f), Vec3(0.75f, 0.03f, 0.45f), 0.0f,
                       rail));
      }
    }
  }
}

/// Fence, hedge or low wall along the back of the sidewalk, in front of a set-back house.
void add_frontage(StreetBuilder& b, core::KeyedRng& rng, float x0, float x1, int side) {
  const float y = static_cast<float>(side) * (b.sidewalk_back(side) + 0.15f);
  const float z0 = b.road().kerb_height, len = x1 - x0;
  const double kind = rng.uniform();
  if (kind < 0.4) {  // hedge
    const uint16_t mat = b.add_material(material(MaterialKind::kFoliage, Vec3(0.05f, 0.14f, 0.04f),
                                                 Vec3(0.09f, 0.16f, 0.05f), 0.5f, 0.0f,
                                                 static_cast<uint32_t>(rng.next_u64())));
    const float h = uniform(rng, 0.7, 1.7);
    b.add(make_box(Vec3(0.5f * (x0 + x1), y, z0 + 0.5f * h), Vec3(0.5f * len, 0.35f, 0.5f * h),
                   0.0f, mat));
  } else if (kind < 0.75) {  // posts and two rails
    const uint16_t mat =
        b.add_material(material(MaterialKind::kMetal,
                                pick(rng, {Vec3(0.05f, 0.05f, 0.05f), Vec3(0.15f, 0.2f, 0.12f),
                                           Vec3(0.45f, 0.45f, 0.45f), Vec3(0.3f, 0.18f, 0.1f)}),
                                Vec3::Constant(0.3f), 0.25f, 0.1f, 5u));
    const float h = uniform(rng, 0.9, 1.5);
    for (float x = x0 + 0.1f; x < x1; x += 2.2f) {
      b.add(make_box(Vec3(x, y, z0 + 0.5f * h), Vec3(0.04f, 0.04f, 0.5f * h), 0.0f, mat));
    }
    for (const float zr : {0.35f * h, 0.92f * h}) {
      b.add(
          make_box(Vec3(0.5f * (x0 + x1), y, z0 + zr), Vec3(0.5f * len, 0.025f, 0.04f), 0.0f, mat));
    }
  } else {  // low wall
    const float g = uniform(rng, 0.3, 0.6);
    const uint16_t mat =
        b.add_material(material(MaterialKind::kPlain, Vec3(g, g * 0.97f, g * 0.92f),
                                Vec3::Constant(g), 0.25f + 0.3f * g, 0.0f, 6u));
    const float h = uniform(rng, 0.4, 0.9);
    b.add(make_box(Vec3(0.5f * (x0 + x1), y, z0 + 0.5f * h), Vec3(0.5f * len, 0.12f, 0.5f * h),
                   0.0f, mat));
  }
}

/// One building lot of width w starting at x on a side; returns false when left empty.
void add_house(StreetBuilder& b, core::KeyedRng& rng, float x, float w, int side) {
  const float setback = chance(rng, 0.5) ? 0.0f : uniform(rng, 0.8, 4.0);
  const float front = b.sidewalk_back(side) + setback;
  const float depth = uniform(rng, 8.0, 16.0);
  const float h = chance(rng, 0.3) ? uniform(rng, 5.5, 9.0) : uniform(rng, 9.0, 24.0);
  const float z0 = b.road().kerb_height;
  const Material m = facade_material(rng);
  const uint16_t mat = b.add_material(m);
  const Primitive house = make_box(Vec3(x + 0.5f * w, side * (front + 0.5f * depth), z0 + 0.5f * h),
                                   Vec3(0.5f * w, 0.5f * depth, 0.5f * h), 0.0f, mat);
  b.add(house);
  add_facade_relief(b, rng, house, side, m);
  if (setback > 1.2f && chance(rng, 0.7)) add_frontage(b, rng, x + 0.2f, x + w - 0.2f, side);
}

}  // namespace

void add_sidewalk_slabs(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  auto rng = b.rng(Stage::kSlabs, 0);
  const float g = uniform(rng, 0.38, 0.55);
  const uint16_t mat = b.add_material(
      material(MaterialKind::kKerbSlab, Vec3(g, g, g * 0.96f), Vec3::Constant(g), 0.35f, 0.0f, 8u));
  for (const int side : {-1, 1}) {
    const float y0 = b.kerb(side);
    for (float x = r.x_begin; x < r.x_end; x += kSlabChunk) {
      float a = x, e = std::min(x + kSlabChunk, r.x_end);
      for (const Crossing& c : r.crossings) {  // cut the slab where a cross street passes
        if (e > c.x0 && a < c.x1) {
          if (a < c.x0)
            e = c.x0;
          else
            a = c.x1;
        }
      }
      if (e - a < 0.05f) continue;
      b.add(make_box(Vec3(0.5f * (a + e), side * (y0 + 0.5f * kSlabDepth), 0.5f * r.kerb_height),
                     Vec3(0.5f * (e - a), 0.5f * kSlabDepth, 0.5f * r.kerb_height), 0.0f, mat));
    }
  }
}

void add_buildings(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  for (const int side : {-1, 1}) {
    uint64_t lot = 0;
    for (float x = r.x_begin; x < r.x_end; ++lot) {
      auto rng = b.rng(Stage::kBuildings, lot * 2 + (side > 0 ? 1 : 0));
      const float w = uniform(rng, 8.0, 26.0);
      if (chance(rng, 0.12)) {  // empty lot or alley
        const float gap = uniform(rng, 3.0, 12.0);
        if (chance(rng, 0.5) && !b.near_crossing(x, x + gap, 1.0f)) {
          add_frontage(b, rng, x + 0.2f, x + gap - 0.2f, side);
        }
        x += gap;
        continue;
      }
      if (b.near_crossing(x, x + w, 1.5f)) {
        x += 2.0f;
        continue;
      }
      add_house(b, rng, x, w, side);
      x += w;
    }
    // A back row of taller blocks fills the sky gaps between houses.
    for (float x = r.x_begin; x < r.x_end; ++lot) {
      auto rng = b.rng(Stage::kBackRow, lot * 2 + (side > 0 ? 1 : 0));
      const float w = uniform(rng, 15.0, 45.0);
      if (chance(rng, 0.6) && !b.near_crossing(x, x + w, 3.0f)) {
        const float y = b.sidewalk_back(side) + uniform(rng, 24.0, 40.0);
        const float h = uniform(rng, 14.0, 36.0), d = uniform(rng, 10.0, 20.0);
        const uint16_t mat = b.add_material(facade_material(rng));
        b.add(make_box(Vec3(x + 0.5f * w, side * (y + 0.5f * d), r.kerb_height + 0.5f * h),
                       Vec3(0.5f * w, 0.5f * d, 0.5f * h), 0.0f, mat));
      }
      x += w + uniform(rng, 0.0, 10.0);
    }
  }
}

}  // namespace calibformer::synth::detail
