#pragma once
/// @file One extrinsic from many per-frame estimates: a robust mean on SE(3). Each estimate T_i
/// is a tangent vector xi_i = (rho_i, phi_i) at the mean M (T_i = exp(xi_i) * M, the update of
/// refine/update.h), scaled per group by a robust spread (1.4826 x the median norm, floored), and
/// weighted by Huber's weight of its scaled norm; M moves by the weighted mean of the xi_i until
/// the step is negligible (iteratively reweighted least squares). Estimates whose scaled norm
/// exceeds `outlier_threshold` are flagged as outliers and the mean is solved again without them.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "calibformer/geometry/pose.h"

namespace calibformer::calibrate {

struct FusionOptions {
  double huber_k = 1.345;          ///< Huber's threshold, in robust spreads (95 % efficiency)
  double outlier_threshold = 3.0;  ///< scaled norm beyond which an estimate is an outlier
  double min_scale_m = 0.005;      ///< floors of the robust spreads (one estimate, or agreement)
  double min_scale_rad = 0.05 * M_PI / 180.0;
  int max_iterations = 50;
  /// @throws ConfigError naming the field.
  void validate() const;
};

struct FusionResult {
  geometry::Pose T = geometry::Pose::Identity();  ///< the robust mean
  std::vector<uint8_t> outlier;                   ///< one flag per estimate
  std::vector<double> weight;                     ///< final Huber weight (0 for outliers)
  int64_t inliers = 0;
  /// Standard deviation per camera axis of the inliers' xi about the mean: translation [m] and
  /// rotation [rad] (the spread of the per-frame estimates).
  Eigen::Vector3d spread_translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d spread_rotation_rad = Eigen::Vector3d::Zero();
  double scale_m = 0.0;  ///< the robust spreads the weights used
  double scale_rad = 0.0;
  int iterations = 0;
};

/// @throws c10::Error for an empty list.
FusionResult fuse_estimates(const std::vector<geometry::Pose>& estimates,
                            const FusionOptions& options = {});

}  // namespace calibformer::calibrate
