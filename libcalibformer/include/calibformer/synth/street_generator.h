#pragma once
/// @file Procedural street scenes: road with lane markings and kerbs, sidewalks, building
/// facades with windows and doors, poles, street lights, traffic signs, trees, fences, hedges,
/// parked and moving cars, pedestrians. All random draws are keyed on (seed, sequence, stage,
/// element) with core::KeyedRng, so a scene never depends on thread order or on other sequences.
#include <cstdint>

#include "calibformer/synth/scene.h"
#include "calibformer/synth/trajectory.h"

namespace calibformer::synth {

/// One sequence's world: the scene and the ego vehicle's path through it.
struct SynthWorld {
  Scene scene;
  EgoTrajectory ego;
};

/// Generates the street of sequence `sequence` for a drive of `duration_s` seconds.
/// The street extends far enough behind and ahead of the drive for a 120 m LiDAR range.
SynthWorld generate_street(uint64_t seed, uint64_t sequence, double duration_s);

}  // namespace calibformer::synth
