#pragma once
/// @file Random extrinsic deviations dT, applied on the camera side: T_init = dT * T_cam_lidar.
#include <cstdint>

#include "calibformer/core/keyed_rng.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::geometry {

enum class PerturbationKind {
  kEulerUniform,  ///< LCCNet: rx, ry, rz ~ U[-r, r], tx, ty, tz ~ U[-t, t] (the paper's protocol)
  kAxisAngle,     ///< uniform direction, magnitude ~ U[0, r]; translation likewise in [0, t]
};

struct PerturbationRange {
  /// Largest translation bound [m]: LCCNet's widest range is 1.5 m; beyond 10 m a point cloud
  /// leaves any camera's view, so a larger value is a unit mistake (cm given as m).
  static constexpr double kMaxTranslationM = 10.0;
  double max_translation_m = 0.5;  ///< t: per-axis bound (Euler) or norm bound (axis-angle)
  double max_rotation_rad = 0.0872664625997164788;  ///< r = 5 deg by default
  PerturbationKind kind = PerturbationKind::kEulerUniform;
  /// @throws ConfigError when a bound is negative or not finite, translation > kMaxTranslationM
  /// or rotation > pi.
  void validate() const;
};

/// Draws dT from `rng`; the six numbers are drawn in the order rx, ry, rz, tx, ty, tz (Euler) or
/// axis, angle, direction, length (axis-angle).
Pose sample_perturbation(const PerturbationRange& range, core::KeyedRng& rng);

/// Convenience: a fresh KeyedRng(seed, {keys...}) per sample, so sample i never depends on others.
Pose sample_perturbation(const PerturbationRange& range,
                         uint64_t seed,
                         uint64_t key0,
                         uint64_t key1 = 0);

}  // namespace calibformer::geometry
