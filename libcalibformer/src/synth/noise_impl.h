#pragma once
/// @file Integer-hash value noise for procedural textures. Pure functions of their arguments, so
/// the texture of a point never depends on thread order.
#include <cmath>
#include <cstdint>

namespace calibformer::synth::detail {

inline uint32_t hash_u32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7FEB352Du;
  x ^= x >> 15;
  x *= 0x846CA68Bu;
  x ^= x >> 16;
  return x;
}

inline uint32_t hash3i(int32_t x, int32_t y, int32_t z, uint32_t seed) {
  uint32_t h = hash_u32(seed ^ 0x9E3779B9u);
  h = hash_u32(h ^ static_cast<uint32_t>(x));
  h = hash_u32(h ^ static_cast<uint32_t>(y) * 0x85EBCA6Bu);
  return hash_u32(h ^ static_cast<uint32_t>(z) * 0xC2B2AE35u);
}

/// Uniform in [0, 1) from an integer lattice point.
inline float hash_unit(int32_t x, int32_t y, int32_t z, uint32_t seed) {
  return static_cast<float>(hash3i(x, y, z, seed) >> 8) * (1.0f / 16777216.0f);
}

inline float smooth(float t) { return t * t * (3.0f - 2.0f * t); }
inline float lerp(float a, float b, float t) { return a + (b - a) * t; }

/// Smooth value noise in [0, 1) on a unit lattice in the plane.
inline float value_noise2(float x, float y, uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  const float tx = smooth(x - fx), ty = smooth(y - fy);
  const float a = hash_unit(ix, iy, 0, seed), b = hash_unit(ix + 1, iy, 0, seed);
  const float c = hash_unit(ix, iy + 1, 0, seed), d = hash_unit(ix + 1, iy + 1, 0, seed);
  return lerp(lerp(a, b, tx), lerp(c, d, tx), ty);
}

/// Smooth value noise in [0, 1) on a unit lattice in space.
inline float value_noise3(float x, float y, float z, uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const auto ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  const auto iz = static_cast<int32_t>(fz);
  const float tx = smooth(x - fx), ty = smooth(y - fy), tz = smooth(z - fz);
  float v[2];
  for (int k = 0; k < 2; ++k) {
    const float a = hash_unit(ix, iy, iz + k, seed), b = hash_unit(ix + 1, iy, iz + k, seed);
    const float c = hash_unit(ix, iy + 1, iz + k, seed);
    const float d = hash_unit(ix + 1, iy + 1, iz + k, seed);
    v[k] = lerp(lerp(a, b, tx), lerp(c, d, tx), ty);
  }
  return lerp(v[0], v[1], tz);
}

/// Two-octave planar noise in [0, 1) with the fine octave faded out where the pixel footprint
/// [same units as x, y] exceeds its period (a cheap texture filter against aliasing).
inline float fbm2(float x, float y, uint32_t seed, float footprint) {
  const float coarse = value_noise2(x, y, seed);
  const float fade = footprint > 0.25f ? 0.0f : 1.0f - footprint * 4.0f;
  const float fine = value_noise2(x * 4.0f, y * 4.0f, seed + 1u);
  return coarse * 0.7f + 0.15f + (fine - 0.5f) * 0.3f * fade;
}

/// 1 inside a band [a, b] of coordinate u, 0 outside, with the pixel footprint `fp` as the width
/// of a linear ramp (anti-aliased box).
inline float band(float u, float a, float b, float fp) {
  const float w = fp > 1e-4f ? fp : 1e-4f;
  float lo = (u - a) / w + 0.5f, hi = (b - u) / w + 0.5f;
  lo = lo < 0.0f ? 0.0f : (lo > 1.0f ? 1.0f : lo);
  hi = hi < 0.0f ? 0.0f : (hi > 1.0f ? 1.0f : hi);
  return lo < hi ? lo : hi;
}

}  // namespace calibformer::synth::detail
