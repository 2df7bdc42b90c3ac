#pragma once
/// @file Root configuration: one struct per component, composed into CalibConfig.
#include <cstdint>

#include "calibformer/config/model_config.h"
#include "calibformer/config/train_config.h"

namespace calibformer::config {

/// Input geometry (paper Sec. IV-B): pad to pad_width x pad_height, resize to net size.
struct InputConfig {
  int64_t pad_width = 1280;   ///< padded image width [px]
  int64_t pad_height = 384;   ///< padded image height [px]
  int64_t net_width = 512;    ///< network input width [px], divisible by 32
  int64_t net_height = 256;   ///< network input height [px], divisible by 32
  double max_depth_m = 80.0;  ///< LiDAR depth normalisation / clipping [m]
  void validate() const;
};

/// L = lambda_t L_t + lambda_r L_r + lambda_p L_p (paper Eq. 5) + lambda_match L_match (ours,
/// off in the paper's config; docs/training.md "Auxiliary matching loss").
struct LossConfig {
  double lambda_t = 2.0;        ///< SmoothL1 translation weight
  double lambda_r = 1.0;        ///< geodesic quaternion distance weight
  double lambda_p = 0.5;        ///< point-distance weight
  double smooth_l1_beta = 1.0;  ///< SmoothL1 transition [m]
  int64_t num_points = 2048;    ///< points per sample for L_p
  /// Weight of the cross-entropy of the correlation windows against the calibration flow
  /// (not in the paper: 0 keeps the paper's loss).
  double lambda_match = 0.0;
  void validate() const;
};

/// The effective configuration of a run; saved into every checkpoint.
struct CalibConfig {
  InputConfig input;
  ModelConfig model;
  LossConfig loss;
  DataConfig data;
  TrainConfig train;
  /// Validates every section and the constraints between them.
  /// @throws ConfigError
  void validate() const;
};

}  // namespace calibformer::config
