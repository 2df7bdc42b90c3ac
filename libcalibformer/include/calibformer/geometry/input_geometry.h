#pragma once
/// @file The paper's input geometry: pad the image on the right and bottom to pad_width x
/// pad_height (cx, cy unchanged), then resize to net_width x net_height. Intrinsics scale
/// anisotropically with the resize's pixel-centre convention: f' = s f, c' = s (c + 0.5) - 0.5.
#include <cstdint>

#include "calibformer/geometry/lidar_image.h"

namespace calibformer::geometry {

struct InputGeometry {
  int64_t pad_width = 1280;  ///< padded size [px]; images larger than this are rejected
  int64_t pad_height = 384;
  int64_t net_width = 512;  ///< network input size [px]
  int64_t net_height = 256;
  double max_depth_m = 80.0;
  /// @throws ConfigError when a size is <= 0.
  void validate() const;
};

/// K after resizing by factors (sx, sy) with OpenCV's pixel-centre convention.
Eigen::Matrix3d scale_intrinsics(const Eigen::Matrix3d& K, double sx, double sy);

/// How an image of any size enters the network (docs/calibrate.md "Any camera size"): one that
/// fits pad_width x pad_height is used as it is; a larger one is first scaled down uniformly, by
/// s = min(pad_width / width, pad_height / height), to round(s width) x round(s height) px
/// (OpenCV INTER_AREA), with K scaled by the resize's exact factors (pixel-centre convention).
/// The padding and the network resize then follow as for any image.
struct FittedImage {
  int64_t width = 0, height = 0;        ///< size after the pre-scale [px]
  double scale_x = 1.0, scale_y = 1.0;  ///< width / original width, height / original height
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  ///< intrinsics of the pre-scaled image
  bool scaled = false;                              ///< the image was larger than the padded size
};
/// @throws ConfigError when a size is <= 0.
FittedImage fit_image(const InputGeometry& geometry,
                      const Eigen::Matrix3d& K,
                      int64_t width,
                      int64_t height);

/// LiDAR-image spec for the network input of an image of size (width, height) with intrinsics K.
/// @throws ConfigError when the image is larger than the padded size.
LidarImageSpec network_lidar_spec(const InputGeometry& geometry,
                                  const Eigen::Matrix3d& K,
                                  int64_t width,
                                  int64_t height);

/// network_lidar_spec of an image of any size: after fit_image's pre-scale.
LidarImageSpec fitted_lidar_spec(const InputGeometry& geometry,
                                 const Eigen::Matrix3d& K,
                                 int64_t width,
                                 int64_t height);

/// Spec for projecting into the full-size image itself (no padding, no resize).
LidarImageSpec full_image_spec(const Eigen::Matrix3d& K,
                               int64_t width,
                               int64_t height,
                               double max_depth_m = 80.0);

}  // namespace calibformer::geometry
