#include "calibformer/geometry/input_geometry.h"

#include <algorithm>
#include <cmath>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

namespace calibformer::geometry {

void InputGeometry::validate() const {
  const auto positive = [](const char* name, int64_t v) {
    if (v <= 0) throw ConfigError(str("input.", name, " = ", v, ", expected > 0"));
  };
  positive("pad_width", pad_width);
  positive("pad_height", pad_height);
  positive("net_width", net_width);
  positive("net_height", net_height);
  if (!(max_depth_m > 0)) {
    throw ConfigError(str("input.max_depth_m = ", max_depth_m, ", expected > 0"));
  }
}

Eigen::Matrix3d scale_intrinsics(const Eigen::Matrix3d& K, double sx, double sy) {
  Eigen::Matrix3d out = K;
  out(0, 0) = sx * K(0, 0);
  out(0, 1) = sx * K(0, 1);
  out(0, 2) = sx * (K(0, 2) + 0.5) - 0.5;
  out(1, 1) = sy * K(1, 1);
  out(1, 2) = sy * (K(1, 2) + 0.5) - 0.5;
  return out;
}

FittedImage fit_image(const InputGeometry& g,
                      const Eigen::Matrix3d& K,
                      int64_t width,
                      int64_t height) {
  if (width <= 0 || height <= 0) {
    throw ConfigError(str("image of ", width, "x", height, " px, expected a positive size"));
  }
  FittedImage out;
  out.width = width;
  out.height = height;
  out.K = K;
  if (width <= g.pad_width && height <= g.pad_height) return out;
  const double s = std::min(static_cast<double>(g.pad_width) / static_cast<double>(width),
                            static_cast<double>(g.pad_height) / static_cast<double>(height));
  // round(s * n) never exceeds the padded size: s * n <= pad and pad is an integer.
  out.width = std::clamp<int64_t>(std::llround(s * static_cast<double>(width)), 1, g.pad_width);
  out.height = std::clamp<int64_t>(std::llround(s * static_cast<double>(height)), 1, g.pad_height);
  out.scale_x = static_cast<double>(out.width) / static_cast<double>(width);
  out.scale_y = static_cast<double>(out.height) / static_cast<double>(height);
  out.K = scale_intrinsics(K, out.scale_x, out.scale_y);
  out.scaled = true;
  return out;
}

LidarImageSpec network_lidar_spec(const InputGeometry& g,
                                  const Eigen::Matrix3d& K,
                                  int64_t width,
                                  int64_t height) {
  if (width > g.pad_width || height > g.pad_height) {
    throw ConfigError(str("image of ", width, "x", height,
                          " px is larger than the padded "
                          "input size ",
                          g.pad_width, "x", g.pad_height));
  }
  const double sx = static_cast<double>(g.net_width) / static_cast<double>(g.pad_width);
  const double sy = static_cast<double>(g.net_height) / static_cast<double>(g.pad_height);
  LidarImageSpec spec;
  spec.K = scale_intrinsics(K, sx, sy);
  spec.width = g.net_width;
  spec.height = g.net_height;
  spec.valid_width = sx * static_cast<double>(width);
  spec.valid_height = sy * static_cast<double>(height);
  spec.max_depth_m = g.max_depth_m;
  return spec;
}

LidarImageSpec fitted_lidar_spec(const InputGeometry& g,
                                 const Eigen::Matrix3d& K,
                                 int64_t width,
                                 int64_t height) {
  const FittedImage fit = fit_image(g, K, width, height);
  return network_lidar_spec(g, fit.K, fit.width, fit.height);
}

LidarImageSpec full_image_spec(const Eigen::Matrix3d& K,
                               int64_t width,
                               int64_t height,
                               double max_depth_m) {
  LidarImageSpec spec;
  spec.K = K;
  spec.width = width;
  spec.height = height;
  spec.max_depth_m = max_depth_m;
  return spec;
}

}  // namespace calibformer::geometry
