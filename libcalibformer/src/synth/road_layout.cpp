#include "calibformer/synth/road_layout.h"

#include <algorithm>
#include <cmath>

#include "noise_impl.h"

namespace calibformer::synth {
namespace {

using detail::band;
using detail::fbm2;
using detail::hash_unit;
using detail::value_noise2;

float wrap(float x, float period) { return x - period * std::floor(x / period); }

const Vec3 kPaint(0.72f, 0.72f, 0.68f);
constexpr float kPaintReflectance = 0.8f;

SurfaceSample asphalt(const RoadLayout& road, float x, float y, float fp) {
  const float n = fbm2(x * 0.4f, y * 0.4f, road.texture_seed, fp * 0.4f);
  const float patch = value_noise2(x * 0.04f, y * 0.15f, road.texture_seed + 3u);
  const float repair = patch > 0.72f ? 0.75f : 1.0f;
  return {road.asphalt * ((0.75f + 0.5f * n) * repair),
          road.asphalt_reflectance * (0.8f + 0.4f * n), 0.0f, 0.0f};
}

/// Dashed line pattern along x.
float dashes(const RoadLayout& road, float x, float fp) {
  return band(wrap(x, road.dash_length + road.dash_gap), 0.0f, road.dash_length, fp);
}

/// Coverage in [0, 1] of lane paint at (x, y) on the main road, away from crossings.
float lane_paint(const RoadLayout& road, float x, float y, float fp) {
  const float lw = road.line_width;
  const int n = road.lanes_per_direction;
  float w = 0.0f;
  if (n == 1) {
    w = band(y, -0.5f * lw, 0.5f * lw, fp) * dashes(road, x, fp);
  } else {
    w = std::max(band(y, 0.08f, 0.08f + lw, fp), band(y, -0.08f - lw, -0.08f, fp));
    for (int k = 1; k < n; ++k) {
      const float yk = static_cast<float>(k) * road.lane_width;
      w = std::max(w, std::max(band(y, yk - 0.5f * lw, yk + 0.5f * lw, fp),
                               band(y, -yk - 0.5f * lw, -yk + 0.5f * lw, fp)) *
                          dashes(road, x + 1.5f, fp));
    }
  }
  const float edge = static_cast<float>(n) * road.lane_width;
  const float er = road.parking_right > 0.0f ? -edge : road.y_right() + 0.3f;
  const float el = road.parking_left > 0.0f ? edge : road.y_left() - 0.3f;
  w = std::max(w, band(y, er - 0.5f * lw, er + 0.5f * lw, fp));
  w = std::max(w, band(y, el - 0.5f * lw, el + 0.5f * lw, fp));
  const bool in_parking =
      (road.parking_right > 0.0f && y < -edge) || (road.parking_left > 0.0f && y > edge);
  if (in_parking) w = std::max(w, band(wrap(x, 5.6f), 0.0f, 0.1f, fp));
  return w;
}

/// Zebra crossings and stop lines next to each cross street.
float crossing_paint(const RoadLayout& road, float x, float y, float fp) {
  float w = 0.0f;
  const float stripes = band(wrap(y + 0.25f, 1.0f), 0.0f, 0.5f, fp);
  for (const Crossing& c : road.crossings) {
    w = std::max(w, band(x, c.x0 - 4.5f, c.x0 - 1.0f, fp) * stripes);
    w = std::max(w, band(x, c.x1 + 1.0f, c.x1 + 4.5f, fp) * stripes);
    w = std::max(w, band(x, c.x0 - 6.0f, c.x0 - 5.5f, fp) * (y < 0.0f ? 1.0f : 0.0f));
  }
  return w;
}

SurfaceSample sidewalk(const RoadLayout& road, float x, float y, float fp) {
  const bool left = y > 0.0f;
  const float from_kerb = left ? y - road.y_left() : road.y_right() - y;
  const float width = left ? road.sidewalk_left : road.sidewalk_right;
  if (from_kerb > width) {  // verge: grass or gravel
    const float n = fbm2(x * 1.3f, y * 1.3f, road.texture_seed + 11u, fp * 1.3f);
    return {road.verge * (0.55f + 0.9f * n), road.verge_reflectance * (0.7f + 0.6f * n), 0.0f,
            0.0f};
  }
  const float tu = x / 0.4f, tv = from_kerb / 0.4f;
  const auto iu = static_cast<int32_t>(std::floor(tu)), iv = static_cast<int32_t>(std::floor(tv));
  const float detail = std::clamp((0.05f - fp) / 0.03f, 0.0f, 1.0f);
  const float tone = 1.0f + (0.18f * hash_unit(iu, iv, 1, road.texture_seed) - 0.09f) * detail;
  const float joint = std::max(band((tu - static_cast<float>(iu)) * 0.4f, 0.0f, 0.012f, fp),
                               band((tv - static_cast<float>(iv)) * 0.4f, 0.0f, 0.012f, fp));
  const float stains = 0.85f + 0.3f * value_noise2(x * 0.3f, y * 0.3f, road.texture_seed + 13u);
  const Vec3 c = road.paving * (tone * stains * (1.0f - 0.35f * joint));
  const float kerb_stone = band(from_kerb, -1.0f, 0.15f, fp);  // the kerb's own top edge
  return {c * (1.0f + 0.25f * kerb_stone), 0.3f + 0.05f * kerb_stone, 0.0f, 0.0f};
}

}  // namespace

const Crossing* RoadLayout::crossing_at(float x) const {
  for (const Crossing& c : crossings) {
    if (x >= c.x0 && x <= c.x1) return &c;
  }
  return nullptr;
}

SurfaceSample sample_ground(
    const RoadLayout& road, float x, float y, bool raised, float footprint) {
  if (raised) return sidewalk(road, x, y, footprint);
  SurfaceSample s = asphalt(road, x, y, footprint);
  const Crossing* c = road.crossing_at(x);
  if (c != nullptr) {  // the cross street's dashed centre line runs along y
    const float xm = 0.5f * (c->x0 + c->x1);
    const float w =
        band(x, xm - 0.07f, xm + 0.07f, footprint) *
        band(wrap(y, road.dash_length + road.dash_gap), 0.0f, road.dash_length, footprint);
    s.albedo += (kPaint - s.albedo) * w;
    s.reflectance += (kPaintReflectance - s.reflectance) * w;
    return s;
  }
  if (y < road.y_right() || y > road.y_left()) {  // under a sidewalk slab: never seen
    return {road.verge * 0.5f, 0.2f, 0.0f, 0.0f};
  }
  float w = std::max(lane_paint(road, x, y, footprint), crossing_paint(road, x, y, footprint));
  bool near_crossing = false;
  for (const Crossing& cr : road.crossings) {
    near_crossing = near_crossing || (x > cr.x0 - 6.5f && x < cr.x1 + 5.0f);
  }
  if (near_crossing)
    w = std::max(crossing_paint(road, x, y, footprint), w * (std::abs(y) < 0.3f ? 0.0f : 1.0f));
  const float wear = 0.8f + 0.2f * value_noise2(x * 2.0f, y * 2.0f, road.texture_seed + 7u);
  s.albedo += (kPaint * wear - s.albedo) * w;
  s.reflectance += (kPaintReflectance * wear - s.reflectance) * w;
  return s;
}

}  // namespace calibformer::synth
