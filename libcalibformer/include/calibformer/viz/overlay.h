#pragma once
/// @file Visualisation: LiDAR points drawn over camera images, coloured by depth.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::viz {

struct OverlayOptions {
  double max_depth_m = 80.0;  ///< colour scale and cut-off [m]
  int radius_px = 1;          ///< dot radius; 0 draws single pixels
  double near_depth_m = 3.0;  ///< depth mapped to the "near" end of the colour map [m]
};

/// Colour (RGB) of a depth on a perceptual near-red .. far-blue scale.
cv::Vec3b depth_colour(double depth_m, const OverlayOptions& options);

/// Draws the points of `points` (N x 4 float32 rows x, y, z, r in the LiDAR frame) projected with
/// K and T_cam_lidar over a copy of `rgb` (CV_8UC3). Far points are drawn first, so near ones
/// stay on top. Points behind the camera, beyond max depth or non-finite are skipped.
cv::Mat draw_lidar_overlay(const cv::Mat& rgb,
                           const float* points,
                           int64_t num_points,
                           const Eigen::Matrix3d& K,
                           const geometry::Pose& T_cam_lidar,
                           const OverlayOptions& options = {});

/// The same through a camera of any lens model (camera.h): a pinhole draws exactly as the K
/// overload; the other models project through their lens, depth being the range, and skip
/// points outside their field of view.
cv::Mat draw_lidar_overlay(const cv::Mat& rgb,
                           const float* points,
                           int64_t num_points,
                           const camera::Camera& camera,
                           const geometry::Pose& T_cam_lidar,
                           const OverlayOptions& options = {});

/// Puts a text label (white on a dark box) at the top-left corner of `rgb`, in place.
void draw_label(cv::Mat& rgb, const std::string& text);

/// Tiles images (all CV_8UC3) into a grid with `columns` columns; each is resized to the first
/// image's size. An empty list gives an empty Mat.
cv::Mat tile_images(const std::vector<cv::Mat>& images, int columns);

}  // namespace calibformer::viz
