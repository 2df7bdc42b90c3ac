#include "calibformer/synth/material.h"

#include <algorithm>
#include <cmath>

#include "noise_impl.h"

namespace calibformer::synth {
namespace {

using detail::band;
using detail::hash_unit;
using detail::value_noise2;
using detail::value_noise3;

Vec3 mix(const Vec3& a, const Vec3& b, float t) { return a + (b - a) * t; }

void blend(SurfaceSample* s, const SurfaceSample& other, float w) {
  if (w <= 0.0f) return;
  s->albedo = mix(s->albedo, other.albedo, w);
  s->reflectance += (other.reflectance - s->reflectance) * w;
  s->specular += (other.specular - s->specular) * w;
  s->dropout += (other.dropout - s->dropout) * w;
}

SurfaceSample glass(float brightness) {
  return {Vec3(0.025f, 0.032f, 0.04f) * brightness, 0.05f, 0.5f, 0.6f};
}

/// Wall colour (plaster, brick or panels) at facade coordinates (u along the wall, h up) [m].
Vec3 wall_colour(const Material& m, float u, float h, float fp) {
  const uint32_t seed = m.texture_seed;
  const float stains = 0.88f + 0.24f * value_noise2(u * 0.5f, h * 0.5f, seed);
  const int style = static_cast<int>(m.param[4]);
  if (style == 1) {  // brick: 0.24 x 0.075 m bricks in running bond, pale mortar
    const float row_f = h / 0.077f;
    const auto row = static_cast<int32_t>(std::floor(row_f));
    const float col_f = u / 0.25f + (row % 2 == 0 ? 0.0f : 0.5f);
    const auto col = static_cast<int32_t>(std::floor(col_f));
    const float tone = 0.8f + 0.4f * hash_unit(col, row, 7, seed);
    const float mortar_w = std::min(1.0f, 0.012f / std::max(fp, 1e-4f));
    const bool mortar =
        (row_f - static_cast<float>(row)) < 0.16f || (col_f - static_cast<float>(col)) < 0.05f;
    const float detail = std::clamp((0.06f - fp) / 0.04f, 0.0f, 1.0f);  // fade when sub-pixel
    const Vec3 brick = m.albedo * (1.0f + (tone - 1.0f) * detail);
    const Vec3 mortar_rgb(0.55f, 0.53f, 0.5f);
    const Vec3 mean = mix(m.albedo, mortar_rgb, 0.2f);
    const Vec3 sharp = mortar ? mix(brick, mortar_rgb, mortar_w) : brick;
    return mix(mean, sharp, detail) * stains;
  }
  if (style == 2) {  // concrete panels with dark joints
    const float pu = u / 1.5f - std::floor(u / 1.5f),
                ph = h / m.param[0] - std::floor(h / m.param[0]);
    const float joint =
        std::max(band(pu * 1.5f, 0.0f, 0.025f, fp), band(ph * m.param[0], 0.0f, 0.025f, fp));
    return mix(m.albedo, m.albedo * 0.55f, joint) * stains;
  }
  return m.albedo * stains;
}

/// Where a facade point lies in the window grid.
struct FacadeCell {
  int col = 0;
  int n_cols = 1;
  int level = 0;     ///< floor index, 0 = ground floor
  float uc = 0.0f;   ///< offset from the column centre [m]
  float hv = 0.0f;   ///< height above the floor line [m]
  float lit = 0.0f;  ///< per-window random interior brightness in [0, 1)
  int32_t wall_id = 0;
};

bool locate_cell(
    const Material& m, const Primitive& prim, float u, float width, float h, FacadeCell* c) {
  const float floor_h = m.param[0], sp = m.param[3];
  c->n_cols = std::max(1, static_cast<int>((width - 0.8f) / sp));
  const float cu = (u - 0.5f * (width - static_cast<float>(c->n_cols) * sp)) / sp;
  c->col = static_cast<int>(std::floor(cu));
  if (cu < 0.0f || c->col >= c->n_cols) return false;
  c->uc = (cu - static_cast<float>(c->col)) * sp - 0.5f * sp;
  c->level = static_cast<int>(std::floor(h / floor_h));
  c->hv = h - static_cast<float>(c->level) * floor_h;
  c->wall_id = static_cast<int32_t>(std::lround(prim.center.x() * 7.0f + prim.center.y()));
  c->lit = hash_unit(c->col, c->level, c->wall_id, m.texture_seed);
  return true;
}

/// Window (frame, pane, mullion), shop front or door of one cell, blended over the wall.
void draw_opening(SurfaceSample* s, const Material& m, const FacadeCell& c, float fp) {
  const float floor_h = m.param[0], ww = m.param[1], wh = m.param[2], sp = m.param[3];
  const bool shop = c.level == 0 && m.param[5] > 0.5f;
  float sill = 0.6f * (floor_h - wh), top = sill + wh, half_w = 0.5f * ww;
  if (c.level == 0) {
    const auto door_col = static_cast<int>(hash_unit(c.wall_id, 3, 1, m.texture_seed) * c.n_cols);
    if (c.col == door_col) {  // door: dark wood, with a pale frame
      const float frame = band(c.uc, -0.62f, 0.62f, fp) * band(c.hv, 0.0f, 2.32f, fp);
      const float door = band(c.uc, -0.52f, 0.52f, fp) * band(c.hv, 0.0f, 2.2f, fp);
      blend(s, {m.albedo2 * 0.8f, 0.4f, 0.0f, 0.0f}, frame);
      blend(s, {Vec3(0.09f, 0.05f, 0.03f) * (0.6f + c.lit), 0.15f, 0.1f, 0.0f}, door);
      return;
    }
    sill = shop ? 0.45f : 1.0f;
    top = shop ? 2.7f : std::min(floor_h - 0.3f, 1.0f + wh);
    half_w = shop ? 0.5f * sp - 0.22f : half_w;
  }
  const float outer =
      band(c.uc, -half_w - 0.07f, half_w + 0.07f, fp) * band(c.hv, sill - 0.07f, top + 0.07f, fp);
  const float inner = band(c.uc, -half_w, half_w, fp) * band(c.hv, sill, top, fp);
  blend(s, {m.albedo2, 0.5f, 0.1f, 0.0f}, outer);
  SurfaceSample pane = glass(0.6f + 2.5f * c.lit * c.lit);
  if (shop) pane.albedo += Vec3(0.05f, 0.045f, 0.03f) * c.lit;
  blend(s, pane, inner);
  const float mullion = band(c.uc, -0.03f, 0.03f, fp) * inner * (ww > 1.2f ? 1.0f : 0.0f);
  blend(s, {m.albedo2, 0.5f, 0.1f, 0.0f}, mullion);
}

SurfaceSample facade(const Material& m, const Primitive& prim, const Hit& hit, float fp) {
  const int axis = hit.face / 2;
  if (axis == 2) {  // flat roof: tar paper and gravel
    const float n = value_noise2(hit.local.x() * 0.8f, hit.local.y() * 0.8f, m.texture_seed + 5u);
    return {Vec3(0.09f, 0.085f, 0.08f) * (0.8f + 0.4f * n), 0.12f, 0.0f, 0.0f};
  }
  // Facade coordinates: u along the wall from its left edge, h up from the bottom [m].
  const float u = axis == 0 ? hit.local.y() + prim.size.y() : hit.local.x() + prim.size.x();
  const float width = 2.0f * (axis == 0 ? prim.size.y() : prim.size.x());
  const float h = hit.local.z() + prim.size.z();
  SurfaceSample s{wall_colour(m, u, h, fp), m.reflectance, 0.0f, 0.0f};
  if (h > 2.0f * prim.size.z() - 0.45f) {  // cornice
    blend(&s, {m.albedo2 * 0.9f, m.reflectance + 0.1f, 0.0f, 0.0f}, 1.0f);
    return s;
  }
  FacadeCell cell;
  if (locate_cell(m, prim, u, width, h, &cell)) draw_opening(&s, m, cell, fp);
  return s;
}

SurfaceSample car_body(const Material& m, const Primitive& prim, const Hit& hit, float fp) {
  const Vec3& l = hit.local;
  const float hy = prim.size.y(), hz = prim.size.z();
  SurfaceSample s{m.albedo, m.reflectance, m.specular, 0.0f};
  const int axis = hit.face / 2;
  if (axis == 2) return s;
  blend(&s, {Vec3::Constant(0.04f), 0.08f, 0.05f, 0.0f}, band(l.z(), -hz, -hz + 0.16f, fp));
  if (axis != 0) return s;
  const bool front = hit.face == 1;
  const float ay = std::abs(l.y());
  const float plate = band(l.y(), -0.26f, 0.26f, fp) * band(l.z(), -hz + 0.2f, -hz + 0.31f, fp);
  const float light =
      band(ay, hy - 0.34f, hy - 0.06f, fp) * band(l.z(), hz - 0.22f, hz - 0.06f, fp);
  if (front) {
    blend(&s, {Vec3::Constant(0.03f), 0.1f, 0.1f, 0.0f},
          band(ay, 0.0f, hy - 0.42f, fp) * band(l.z(), hz - 0.24f, hz - 0.08f, fp));
    blend(&s, {Vec3(0.85f, 0.85f, 0.8f), 0.7f, 0.5f, 0.0f}, light);
  } else {
    blend(&s, {Vec3(0.55f, 0.02f, 0.02f), 0.6f, 0.4f, 0.0f}, light);
  }
  blend(&s, {Vec3(0.85f, 0.85f, 0.82f), 0.9f, 0.1f, 0.0f}, plate);
  return s;
}

SurfaceSample car_cabin(const Material& m, const Primitive& prim, const Hit& hit, float fp) {
  const Vec3& l = hit.local;
  const SurfaceSample paint{m.albedo, m.reflectance, m.specular, 0.0f};
  const int axis = hit.face / 2;
  if (axis == 2) return paint;
  SurfaceSample s = glass(0.8f);
  s.specular = 0.6f;
  float pillar;
  if (axis == 1) {
    const float hx = prim.size.x();
    pillar =
        std::max({1.0f - band(l.x(), -hx + 0.12f, hx - 0.1f, fp), band(l.x(), -0.06f, 0.06f, fp),
                  1.0f - band(l.z(), -prim.size.z() + 0.06f, prim.size.z() - 0.04f, fp)});
  } else {
    pillar = 1.0f - band(l.y(), -prim.size.y() + 0.09f, prim.size.y() - 0.09f, fp);
  }
  blend(&s, paint, pillar);
  return s;
}

SurfaceSample sign_face(
    const Material& m, const Primitive& prim, const Hit& hit, const Vec3& p, float fp) {
  const SurfaceSample back{Vec3::Constant(0.35f), 0.3f, 0.1f, 0.0f};
  const int style = static_cast<int>(m.param[0]);
  const Vec3 white(0.85f, 0.85f, 0.85f);
  SurfaceSample s{white, 0.95f, 0.05f, 0.0f};
  if (prim.kind == PrimitiveKind::kCylinder) {
    if (hit.face != 1 || hit.local.x() > 0.0f) return back;
    const float r = prim.size.x();
    const float dy = (p.y() - prim.center.y()) / r, dz = (p.z() - prim.center.z()) / r;
    const float rho = std::sqrt(dy * dy + dz * dz);
    if (style == 0) {  // red ring, white centre, dark figure
      blend(&s, {Vec3(0.5f, 0.02f, 0.02f), 0.75f, 0.05f, 0.0f}, band(rho, 0.76f, 1.01f, fp / r));
      blend(&s, {Vec3::Constant(0.03f), 0.2f, 0.0f, 0.0f},
            band(dy, -0.35f, 0.35f, fp / r) * band(dz, -0.22f, 0.22f, fp / r) *
                (std::abs(dy) > 0.06f ? 1.0f : 0.0f));
    } else {  // blue disc with a white bar
      s = {Vec3(0.02f, 0.09f, 0.42f), 0.7f, 0.05f, 0.0f};
      blend(&s, {white, 0.95f, 0.05f, 0.0f},
            band(dy, -0.6f, 0.6f, fp / r) * band(dz, -0.12f, 0.12f, fp / r));
    }
    return s;
  }
  if (hit.face != 0) return back;
  const float u = hit.local.y() / prim.size.y(), v = hit.local.z() / prim.size.z();
  const float fu = fp / prim.size.y();
  if (style == 2) {  // blue rectangle with white border and a white block
    s = {white, 0.95f, 0.05f, 0.0f};
    blend(&s, {Vec3(0.02f, 0.1f, 0.45f), 0.7f, 0.05f, 0.0f},
          band(u, -0.86f, 0.86f, fu) * band(v, -0.86f, 0.86f, fu));
    blend(&s, {white, 0.95f, 0.05f, 0.0f},
          band(u, -0.35f, 0.3f, fu) * band(v, -0.6f, 0.6f, fu) *
              (u > -0.1f && v < 0.1f ? 0.0f : 1.0f));
  } else {  // white plate, yellow diamond
    const float d = std::abs(u) + std::abs(v);
    blend(&s, {Vec3(0.85f, 0.6f, 0.02f), 0.9f, 0.05f, 0.0f}, band(d, -1.0f, 0.62f, fu));
  }
  return s;
}

}  // namespace

SurfaceSample sample_material(
    const Material& m, const Primitive& prim, const Hit& hit, const Vec3& p, float footprint) {
  const uint32_t seed = m.texture_seed;
  switch (m.kind) {
    case MaterialKind::kFacade:
      return facade(m, prim, hit, footprint);
    case MaterialKind::kCarBody:
      return car_body(m, prim, hit, footprint);
    case MaterialKind::kCarCabin:
      return car_cabin(m, prim, hit, footprint);
    case MaterialKind::kSign:
      return sign_face(m, prim, hit, p, footprint);
    case MaterialKind::kTire: {
      const bool rim = hit.face == 1 && hit.local.y() < 0.6f * prim.size.x();
      if (rim) return {Vec3::Constant(0.45f), 0.4f, 0.3f, 0.0f};
      return {Vec3::Constant(0.025f), 0.05f, 0.02f, 0.0f};
    }
    case MaterialKind::kFoliage: {
      const float fade = std::clamp((0.15f - footprint) / 0.1f, 0.0f, 1.0f);  // leaves < pixel
      const float leaves =
          fade > 0.0f
              ? 0.5f + (value_noise3(p.x() * 9.0f, p.y() * 9.0f, p.z() * 9.0f, seed + 2u) - 0.5f) *
                           fade
              : 0.5f;
      const float clump =
          0.65f * value_noise3(p.x() * 2.5f, p.y() * 2.5f, p.z() * 2.5f, seed) + 0.35f * leaves;
      const float tint = value_noise3(p.x() * 0.4f, p.y() * 0.4f, p.z() * 0.4f, seed + 9u);
      const Vec3 c = mix(m.albedo, m.albedo2, tint) * (0.45f + 0.9f * clump);
      return {c, m.reflectance * (0.7f + 0.6f * clump), 0.0f, 0.12f};
    }
    case MaterialKind::kBark: {
      const float n = value_noise3(p.x() * 6.0f, p.y() * 6.0f, p.z() * 1.2f, seed);
      return {m.albedo * (0.65f + 0.6f * n), m.reflectance, 0.0f, 0.0f};
    }
    case MaterialKind::kKerbSlab:
    case MaterialKind::kGround:
    case MaterialKind::kMetal:
    case MaterialKind::kPlain: {
      const float n = value_noise3(p.x() * 2.0f, p.y() * 2.0f, p.z() * 2.0f, seed);
      return {m.albedo * (0.88f + 0.24f * n), m.reflectance, m.specular, 0.0f};
    }
  }
  return {m.albedo, m.reflectance, m.specular, 0.0f};
}

}  // namespace calibformer::synth
