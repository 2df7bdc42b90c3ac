#include "calibformer/geometry/perturbation.h"

#include <cmath>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

namespace calibformer::geometry {

void PerturbationRange::validate() const {
  if (!std::isfinite(max_translation_m) || max_translation_m < 0 ||
      max_translation_m > kMaxTranslationM) {
    throw ConfigError(str("perturbation.max_translation_m = ", max_translation_m,
                          ", expected a value in [0, ", kMaxTranslationM, "] m"));
  }
  if (!std::isfinite(max_rotation_rad) || max_rotation_rad < 0 || max_rotation_rad > M_PI) {
    throw ConfigError(str("perturbation.max_rotation = ", max_rotation_rad * 180.0 / M_PI,
                          " deg, expected a value in [0, 180] deg"));
  }
}

namespace {
Eigen::Vector3d uniform_direction(core::KeyedRng& rng) {
  const double z = rng.uniform(-1.0, 1.0);
  const double phi = rng.uniform(0.0, 2.0 * M_PI);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}
}  // namespace

Pose sample_perturbation(const PerturbationRange& range, core::KeyedRng& rng) {
  const double r = range.max_rotation_rad;
  const double t = range.max_translation_m;
  if (range.kind == PerturbationKind::kEulerUniform) {
    Eigen::Vector3d euler, trans;
    for (int i = 0; i < 3; ++i) euler[i] = rng.uniform(-r, r);
    for (int i = 0; i < 3; ++i) trans[i] = rng.uniform(-t, t);
    return pose_from_rt(rotation_from_euler(euler), trans);
  }
  const Eigen::Vector3d axis = uniform_direction(rng);
  const double angle = rng.uniform(0.0, r);
  const Eigen::Vector3d dir = uniform_direction(rng);
  const double length = rng.uniform(0.0, t);
  return pose_from_rt(rotation_from_axis_angle(axis * angle), dir * length);
}

Pose sample_perturbation(const PerturbationRange& range,
                         uint64_t seed,
                         uint64_t key0,
                         uint64_t key1) {
  core::KeyedRng rng(seed, {key0, key1});
  return sample_perturbation(range, rng);
}

}  // namespace calibformer::geometry
