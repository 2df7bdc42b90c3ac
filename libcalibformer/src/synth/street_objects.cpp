/// Trees, street lights, traffic signs, pedestrians, bins and bollards on the sidewalks.
#include <cmath>

#include "street_builder_impl.h"

namespace calibformer::synth::detail {
namespace {

const Vec3 kUp = Vec3::UnitZ();

uint16_t metal(StreetBuilder& b, const Vec3& colour) {
  return b.add_material(
      material(MaterialKind::kMetal, colour, colour, 0.3f + 0.3f * colour.mean(), 0.2f, 21u));
}

void add_tree(
    StreetBuilder& b, core::KeyedRng& rng, float x, float y, uint16_t bark, uint16_t leaves) {
  const float z0 = b.road().kerb_height;
  const float trunk_h = uniform(rng, 1.8, 3.4), trunk_r = uniform(rng, 0.1, 0.25);
  const float rxy = uniform(rng, 1.0, 2.3), rz = uniform(rng, 1.2, 2.8);
  b.add(make_cylinder(Vec3(x, y, z0 + 0.5f * (trunk_h + 0.5f * rz)), kUp, trunk_r,
                      0.5f * (trunk_h + 0.5f * rz), bark));
  const Vec3 radii(rxy * uniform(rng, 0.85, 1.15), rxy * uniform(rng, 0.85, 1.15), rz);
  b.add(make_ellipsoid(Vec3(x, y, z0 + trunk_h + 0.75f * rz), radii, leaves));
  if (chance(rng, 0.5)) {  // a second lobe makes crowns less regular
    const Vec3 off(uniform(rng, -0.6, 0.6) * rxy, uniform(rng, -0.6, 0.6) * rxy, 0.3f * rz);
    b.add(make_ellipsoid(Vec3(x, y, z0 + trunk_h + 0.75f * rz) + off, radii * 0.7f, leaves));
  }
}

void add_street_light(
    StreetBuilder& b, core::KeyedRng& rng, float x, int side, uint16_t mat, uint16_t lamp) {
  const float z0 = b.road().kerb_height, y = side * (b.kerb(side) + 0.5f);
  const float h = uniform(rng, 6.5, 9.0), arm = uniform(rng, 1.0, 2.2);
  b.add(make_cylinder(Vec3(x, y, z0 + 0.5f * h), kUp, 0.085f, 0.5f * h, mat));
  b.add(make_box(Vec3(x, y - side * 0.5f * arm, z0 + h - 0.05f), Vec3(0.05f, 0.5f * arm, 0.04f),
                 0.0f, mat));
  b.add(make_box(Vec3(x, y - side * arm, z0 + h - 0.12f), Vec3(0.22f, 0.35f, 0.08f), 0.0f, lamp));
}

void add_sign(StreetBuilder& b, core::KeyedRng& rng, float x, int side, uint16_t pole) {
  const float z0 = b.road().kerb_height, y = side * (b.kerb(side) + uniform(rng, 0.3, 0.7));
  const float h = uniform(rng, 2.0, 2.7);
  Material m;
  m.kind = MaterialKind::kSign;
  m.param[0] = static_cast<float>(rng.uniform_index(4));
  const uint16_t face = b.add_material(m);
  b.add(make_cylinder(Vec3(x, y, z0 + 0.5f * h), kUp, 0.035f, 0.5f * h, pole));
  if (m.param[0] < 1.5f) {
    const float r = uniform(rng, 0.3, 0.4);
    b.add(make_cylinder(Vec3(x - 0.05f, y, z0 + h + r - 0.1f), Vec3::UnitX(), r, 0.012f, face));
  } else {
    const float s = uniform(rng, 0.28, 0.4);
    b.add(make_box(Vec3(x - 0.05f, y, z0 + h + s - 0.1f),
                   Vec3(0.012f, s, s * uniform(rng, 1.0, 1.4)), 0.0f, face));
  }
}

void add_pedestrian(StreetBuilder& b, core::KeyedRng& rng, float x, float y) {
  const float z0 = b.road().kerb_height, s = uniform(rng, 0.85, 1.1), yaw = uniform(rng, -3.2, 3.2);
  const auto cloth = [&]() {
    const Vec3 c =
        pick(rng, {Vec3(0.03f, 0.03f, 0.04f), Vec3(0.05f, 0.08f, 0.2f), Vec3(0.35f, 0.05f, 0.05f),
                   Vec3(0.5f, 0.5f, 0.48f), Vec3(0.2f, 0.15f, 0.1f), Vec3(0.1f, 0.25f, 0.12f)});
    return b.add_material(material(MaterialKind::kPlain, c, c, 0.15f + 0.4f * c.mean(), 0.0f, 31u));
  };
  const uint16_t legs = cloth(), torso = cloth();
  const Vec3 skin_rgb =
      pick(rng, {Vec3(0.6f, 0.42f, 0.32f), Vec3(0.35f, 0.22f, 0.15f), Vec3(0.18f, 0.1f, 0.07f)});
  const uint16_t skin =
      b.add_material(material(MaterialKind::kPlain, skin_rgb, skin_rgb, 0.3f, 0.0f, 32u));
  b.add(make_box(Vec3(x, y, z0 + 0.43f * s), Vec3(0.11f, 0.18f, 0.43f) * s, yaw, legs));
  b.add(make_box(Vec3(x, y, z0 + 1.16f * s), Vec3(0.13f, 0.22f, 0.3f) * s, yaw, torso));
  b.add(make_ellipsoid(Vec3(x, y, z0 + 1.58f * s), Vec3(0.1f, 0.1f, 0.12f) * s, skin));
}

void add_street_lights(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  auto rng = b.rng(Stage::kLights, 0);
  const uint16_t pole =
      metal(b, pick(rng, {Vec3::Constant(0.3f), Vec3::Constant(0.05f), Vec3(0.12f, 0.2f, 0.14f)}));
  const uint16_t lamp = b.add_material(
      material(MaterialKind::kPlain, Vec3(0.7f, 0.7f, 0.65f), Vec3::Zero(), 0.6f, 0.3f, 22u));
  const int light_sides = static_cast<int>(rng.uniform_index(3));  // 0 right, 1 left, 2 both
  const float spacing = uniform(rng, 22.0, 38.0);
  uint64_t i = 0;
  for (float x = r.x_begin + uniform(rng, 0.0, spacing); x < r.x_end; x += spacing) {
    for (const int side : {-1, 1}) {
      if ((light_sides == 0 && side > 0) || (light_sides == 1 && side < 0)) continue;
      auto l_rng = b.rng(Stage::kLights, ++i);
      const float xs = x + (side > 0 ? 6.0f : 0.0f);  // staggered across the street
      if (!b.near_crossing(xs, xs, 1.0f)) add_street_light(b, l_rng, xs, side, pole, lamp);
    }
  }
}

void add_signs(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  const uint16_t pole = metal(b, Vec3::Constant(0.4f));
  for (uint64_t k = 0; k < 14; ++k) {
    auto rng = b.rng(Stage::kSigns, k);
    const float x = uniform(rng, r.x_begin + 100.0, r.x_end - 60.0);
    const int side = chance(rng, 0.75) ? -1 : 1;
    if (chance(rng, 0.4) || b.near_crossing(x, x, 2.0f)) continue;
    add_sign(b, rng, x, side, pole);
  }
}

void add_pedestrians(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  for (uint64_t k = 0; k < 10; ++k) {
    auto rng = b.rng(Stage::kPedestrians, k);
    const float x = uniform(rng, r.x_begin + 120.0, r.x_end - 80.0);
    const int side = chance(rng, 0.5) ? -1 : 1;
    if (chance(rng, 0.5) || b.near_crossing(x, x, 1.0f)) continue;
    const float width = side > 0 ? r.sidewalk_left : r.sidewalk_right;
    const float from_kerb = uniform(rng, 0.8, width - 0.3);
    add_pedestrian(b, rng, x, side * (b.kerb(side) + from_kerb));
  }
}

/// Litter bins and bollards near the kerb.
void add_clutter(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  for (uint64_t k = 0; k < 12; ++k) {
    auto rng = b.rng(Stage::kClutter, k);
    const float x = uniform(rng, r.x_begin + 100.0, r.x_end - 60.0);
    const int side = chance(rng, 0.5) ? -1 : 1;
    if (chance(rng, 0.3) || b.near_crossing(x, x, 1.0f)) continue;
    const bool bin = chance(rng, 0.5);
    const float rad = bin ? uniform(rng, 0.25, 0.35) : 0.09f, h = bin ? 1.05f : 0.9f;
    const Vec3 colour =
        bin ? pick(rng, {Vec3(0.1f, 0.2f, 0.1f), Vec3(0.3f, 0.3f, 0.3f), Vec3(0.4f, 0.25f, 0.03f)})
            : Vec3::Constant(0.2f);
    b.add(make_cylinder(Vec3(x, side * (b.kerb(side) + 0.35f), r.kerb_height + 0.5f * h), kUp, rad,
                        0.5f * h, metal(b, colour)));
  }
}

}  // namespace

void add_vegetation(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  auto rng = b.rng(Stage::kTrees, 0);
  const uint16_t bark = b.add_material(
      material(MaterialKind::kBark, Vec3(0.13f, 0.09f, 0.06f), Vec3::Zero(), 0.3f, 0.0f, 41u));
  const float g = uniform(rng, 0.7, 1.2);
  const uint16_t leaves = b.add_material(
      material(MaterialKind::kFoliage, Vec3(0.06f, 0.15f, 0.035f) * g,
               Vec3(0.14f, 0.17f, 0.05f) * g, 0.5f, 0.0f, static_cast<uint32_t>(rng.next_u64())));
  for (const int side : {-1, 1}) {
    auto side_rng = b.rng(Stage::kTrees, side > 0 ? 2 : 1);
    if (!chance(side_rng, 0.7)) continue;
    const float spacing = uniform(side_rng, 7.0, 16.0);
    const float offset = uniform(side_rng, 0.7, 1.2);
    uint64_t i = 0;
    for (float x = r.x_begin + uniform(side_rng, 0.0, spacing); x < r.x_end; x += spacing, ++i) {
      auto t_rng = b.rng(Stage::kTrees, 16 + 2 * i + (side > 0 ? 1 : 0));
      if (chance(t_rng, 0.2) || b.near_crossing(x - 3.0f, x + 3.0f, 1.0f)) continue;
      add_tree(b, t_rng, x + uniform(t_rng, -1.0, 1.0), side * (b.kerb(side) + offset), bark,
               leaves);
    }
  }
}

void add_street_furniture(StreetBuilder& b) {
  add_street_lights(b);
  add_signs(b);
  add_pedestrians(b);
  add_clutter(b);
}

}  // namespace calibformer::synth::detail
