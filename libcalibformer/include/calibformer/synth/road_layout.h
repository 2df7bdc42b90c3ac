#pragma once
/// @file The street's cross-section along x: lanes, parking lanes, kerbs, sidewalks, cross
/// streets, and the ground texture (asphalt, lane paint, zebra crossings, paving, verges).
#include <vector>

#include "calibformer/synth/material.h"

namespace calibformer::synth {

/// A cross street: a gap in the kerbs and buildings spanning x in [x0, x1] [m].
struct Crossing {
  float x0 = 0.0f;
  float x1 = 0.0f;
};

/// Road cross-section (world frame: road along +x, y left). From right to left:
/// right sidewalk | kerb y_right | parking | lanes (ego direction) | centre line y = 0 |
/// lanes (oncoming) | parking | kerb y_left | left sidewalk.
struct RoadLayout {
  int lanes_per_direction = 1;
  float lane_width = 3.3f;      ///< [m]
  float parking_right = 0.0f;   ///< width of the right parking lane [m], 0 if none
  float parking_left = 0.0f;    ///< [m]
  float sidewalk_right = 3.0f;  ///< [m]
  float sidewalk_left = 3.0f;   ///< [m]
  float kerb_height = 0.14f;    ///< sidewalk height above the road [m]
  float line_width = 0.13f;     ///< lane paint width [m]
  float dash_length = 3.0f;     ///< [m]
  float dash_gap = 6.0f;        ///< [m]
  float x_begin = -100.0f;      ///< extent of the modelled street [m]
  float x_end = 300.0f;
  std::vector<Crossing> crossings;
  Vec3 asphalt{0.1f, 0.1f, 0.1f};  ///< linear RGB
  float asphalt_reflectance = 0.1f;
  Vec3 paving{0.38f, 0.37f, 0.35f};
  Vec3 verge{0.12f, 0.2f, 0.06f};  ///< beyond the sidewalk: grass or gravel
  float verge_reflectance = 0.45f;
  uint32_t texture_seed = 0;

  float y_right() const { return -(parking_right + lanes_per_direction * lane_width); }
  float y_left() const { return parking_left + lanes_per_direction * lane_width; }
  /// The crossing containing x, or nullptr.
  const Crossing* crossing_at(float x) const;
};

/// Ground texture at world (x, y) [m]. `raised` is true on a sidewalk slab's top face, false on
/// the z = 0 plane; footprint [m] is the pixel size there.
SurfaceSample sample_ground(const RoadLayout& road, float x, float y, bool raised, float footprint);

}  // namespace calibformer::synth
