#pragma once
/// @file Projection of a LiDAR scan into the network's 2-channel LiDAR image
/// (channel 0: depth / max_depth, channel 1: intensity; 0 where no point lands).
/// Pixel convention: pixel centres at integer coordinates (as K and OpenCV use), so a point at
/// continuous (u, v) belongs to pixel (floor(u + 0.5), floor(v + 0.5)). A z-buffer keeps the
/// nearest point; on equal depth the earlier point in the scan wins. Points with depth <= 0,
/// depth > max_depth, non-finite coordinates, or outside the valid region are dropped.
#include <cstdint>

#include "calibformer/geometry/pose.h"

namespace calibformer::geometry {

struct LidarImageSpec {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  ///< intrinsics of the target image [px]
  int64_t width = 0;                                ///< target image width [px]
  int64_t height = 0;                               ///< target image height [px]
  /// Continuous extent of the valid (non-padding) region in target pixels: a point is kept when
  /// u + 0.5 < valid_width and v + 0.5 < valid_height. Defaults (<= 0) mean the whole image.
  double valid_width = 0.0;
  double valid_height = 0.0;
  double max_depth_m = 80.0;  ///< depth normaliser and cut-off [m]
};

/// Tight CPU loop. points: N x 4 float32 rows (x, y, z, reflectance) in the LiDAR frame.
/// out: 2 * height * width floats (channel-major), written completely (zeros where no point
/// lands). Needs no other memory, so a loader thread can write straight into a batch tensor.
void project_lidar_image(const float* points,
                         int64_t num_points,
                         const Pose& T_cam_lidar,
                         const LidarImageSpec& spec,
                         float* out);

/// Counts points with depth in (0, max_depth] that fall in the image (before any z-buffer).
int64_t count_points_in_image(const float* points,
                              int64_t num_points,
                              const Pose& T_cam_lidar,
                              const LidarImageSpec& spec);

/// Counts points with depth in (0, max_depth] whose continuous projection lies in the rectangle
/// [0, width) x [0, height), the naive rule of most KITTI scripts (it treats pixel centres as
/// sitting at i + 0.5, so it differs from count_points_in_image on the border by half a pixel).
int64_t count_points_in_rectangle(const float* points,
                                  int64_t num_points,
                                  const Pose& T_cam_lidar,
                                  const LidarImageSpec& spec);

}  // namespace calibformer::geometry
