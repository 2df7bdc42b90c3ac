#pragma once
/// @file The paper's input geometry: pad the image on the right and bottom to pad_width x
/// pad_height (cx, cy unchanged), then resize to net_width x net_height. Intrinsics scale
/// anisotropically with the resize's pixel-centre convention: f' = s f, c' = s (c + 0.5) - 0.5.
#include <cstdint>

#include "calibformer/geometry/lidar_image.h"

namespace calibformer::geometry {

struct InputGeometry {
  int64_t pad_width = 1280;   ///< padded size [px]; images larger than this are rejected
  int64_t pad_height = 384;
  int64_t net_width = 512;    ///< network input size [px]
  int64_t net_height = 256;
  double max_depth_m = 80.0;
  /// @throws ConfigError when a size is <= 0.
  void validate() const;
};

/// K after resizing by factors (sx, sy) with OpenCV's pixel-centre convention.
Eigen::Matrix3d scale_intrinsics(const Eigen::Matrix3d& K, double sx, double sy);

/// LiDAR-image spec for the network input of an image of size (width, height) with intrinsics K.
/// @throws ConfigError when the image is larger than the padded size.
LidarImageSpec network_lidar_spec(const InputGeometry& geometry, const Eigen::Matrix3d& K,
                                  int64_t width, int64_t height);

/// Spec for projecting into the full-size image itself (no padding, no resize).
LidarImageSpec full_image_spec(const Eigen::Matrix3d& K, int64_t width, int64_t height,
                               double max_depth_m = 80.0);

}  // namespace calibformer::geometry
