#pragma once
/// @file The projection rule shared by the LiDAR image, the calibration flow and the flow solve
/// (internal): which points a LiDAR image keeps and where they land.
#include <algorithm>

#include "calibformer/geometry/lidar_image.h"

namespace calibformer::geometry::detail {

/// Per-call constants: combined projection M = K [R | t] (row 2 is the depth row).
struct Projector {
  double m[3][4];
  double valid_w, valid_h, max_depth;

  Projector(const Pose& T, const LidarImageSpec& spec) {
    Eigen::Matrix<double, 3, 4> rt = T.matrix().topRows<3>();
    const Eigen::Matrix<double, 3, 4> km = spec.K * rt;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) m[i][j] = km(i, j);
    valid_w = spec.valid_width > 0 ? spec.valid_width : static_cast<double>(spec.width);
    valid_h = spec.valid_height > 0 ? spec.valid_height : static_cast<double>(spec.height);
    valid_w = std::min(valid_w, static_cast<double>(spec.width));
    valid_h = std::min(valid_h, static_cast<double>(spec.height));
    max_depth = spec.max_depth_m;
  }

  /// The continuous projection shifted by half a pixel (pixel i covers [i, i + 1)) and the depth.
  void project(const float* p, double* u, double* v, double* d) const {
    const double x = p[0], y = p[1], z = p[2];
    *d = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
    *u = (m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3]) / *d + 0.5;
    *v = (m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3]) / *d + 0.5;
  }

  /// Returns false for points to drop; else the shifted continuous pixel and depth.
  /// NaN/Inf fail the comparisons.
  bool keep(const float* p, double* u, double* v, double* depth) const {
    project(p, u, v, depth);
    return *depth > 0.0 && *depth <= max_depth && *u >= 0.0 && *u < valid_w && *v >= 0.0 &&
           *v < valid_h;
  }

  /// Returns false for points to drop; else the pixel and depth.
  bool operator()(const float* p, int64_t* px, int64_t* py, double* depth) const {
    double u = 0, v = 0;
    if (!keep(p, &u, &v, depth)) return false;
    *px = static_cast<int64_t>(u);  // u >= 0, so truncation is floor
    *py = static_cast<int64_t>(v);
    return true;
  }
};

}  // namespace calibformer::geometry::detail
