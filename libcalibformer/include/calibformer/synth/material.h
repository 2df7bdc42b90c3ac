#pragma once
/// @file Surface materials: procedural colour (camera) and reflectance (LiDAR) of a hit point.
/// The camera and the LiDAR read the same SurfaceSample, so paint, windows and sign faces make
/// edges that both sensors see.
#include <array>
#include <cstdint>

#include "calibformer/synth/primitives.h"

namespace calibformer::synth {

enum class MaterialKind : uint8_t {
  kGround,    ///< z = 0 plane: road, markings, crossings (pattern from RoadLayout)
  kKerbSlab,  ///< raised sidewalk: top face from RoadLayout, sides are kerb stone
  kFacade,    ///< wall with a grid of windows, doors, shop fronts, optional bricks
  kCarBody,   ///< paint; lights and number plates on the front (+x) and back (-x) faces
  kCarCabin,  ///< glass with pillars, painted roof
  kTire,      ///< black rubber, silver rim on the caps
  kFoliage,   ///< leaves (noisy green), porous for the LiDAR
  kBark,      ///< tree trunks
  kMetal,     ///< poles, arms, railings
  kSign,      ///< retroreflective sign face on the -x side (facing oncoming ego traffic)
  kPlain,     ///< uniform colour with mild noise (clothes, walls, bins, roofs)
};

/// Parameters of a material. `param` meaning per kind:
/// kFacade: floor height [m], window width [m], window height [m], column spacing [m],
///          wall style (0 plaster, 1 brick, 2 panels), shop front (0/1).
/// kSign:   style (0 red ring, 1 blue disc, 2 blue rectangle, 3 yellow diamond-like).
struct Material {
  MaterialKind kind = MaterialKind::kPlain;
  Vec3 albedo{0.5f, 0.5f, 0.5f};   ///< main colour, linear RGB in [0, 1]
  Vec3 albedo2{0.9f, 0.9f, 0.9f};  ///< secondary colour (window frames, sign symbols)
  float reflectance = 0.2f;        ///< LiDAR reflectance of the main surface, in [0, 1]
  float specular = 0.0f;           ///< share of mirrored sky light in [0, 1] (paint, glass)
  uint32_t texture_seed = 0;       ///< decorrelates the noise of similar materials
  std::array<float, 6> param{};
};

/// What a sensor sees at a hit point.
struct SurfaceSample {
  Vec3 albedo{0.5f, 0.5f, 0.5f};  ///< linear RGB
  float reflectance = 0.2f;       ///< LiDAR reflectance in [0, 1] before range/incidence falloff
  float specular = 0.0f;          ///< mirrored sky share
  float dropout = 0.0f;           ///< extra probability that the LiDAR gets no return (glass)
};

/// Samples a primitive's material (every kind except kGround and a kerb slab's top face, which
/// need the road layout; see sample_ground).
/// @param prim the primitive that was hit
/// @param hit  the hit, with local coordinates and face
/// @param p    the world hit point [m]
/// @param footprint size of a pixel at the hit [m], to fade textures finer than a pixel
SurfaceSample sample_material(
    const Material& m, const Primitive& prim, const Hit& hit, const Vec3& p, float footprint);

}  // namespace calibformer::synth
