#include "calibformer/geometry/lidar_image.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "projector_impl.h"

namespace calibformer::geometry {
using detail::Projector;

void project_lidar_image(const float* points,
                         int64_t num_points,
                         const Pose& T_cam_lidar,
                         const LidarImageSpec& spec,
                         float* out) {
  const Projector proj(T_cam_lidar, spec);
  const int64_t plane = spec.width * spec.height;
  float* depth = out;
  float* intensity = out + plane;
  std::fill(depth, depth + plane, std::numeric_limits<float>::infinity());
  std::fill(intensity, intensity + plane, 0.0f);
  int64_t px = 0, py = 0;
  double d = 0.0;
  for (int64_t i = 0; i < num_points; ++i) {
    const float* p = points + 4 * i;
    if (!proj(p, &px, &py, &d)) continue;
    const int64_t idx = py * spec.width + px;
    const auto df = static_cast<float>(d);
    if (df < depth[idx]) {  // strict: on equal depth the earlier point stays
      depth[idx] = df;
      intensity[idx] = p[3];
    }
  }
  const auto inv = static_cast<float>(1.0 / spec.max_depth_m);
  for (int64_t i = 0; i < plane; ++i) {
    depth[i] = std::isinf(depth[i]) ? 0.0f : depth[i] * inv;
  }
}

int64_t count_points_in_image(const float* points,
                              int64_t num_points,
                              const Pose& T_cam_lidar,
                              const LidarImageSpec& spec) {
  const Projector proj(T_cam_lidar, spec);
  int64_t count = 0, px = 0, py = 0;
  double d = 0.0;
  for (int64_t i = 0; i < num_points; ++i) count += proj(points + 4 * i, &px, &py, &d) ? 1 : 0;
  return count;
}

int64_t count_points_in_rectangle(const float* points,
                                  int64_t num_points,
                                  const Pose& T_cam_lidar,
                                  const LidarImageSpec& spec) {
  // Shifting the principal point by -0.5 px turns the centre rule (u - 0.5) + 0.5 in [0, W) into
  // the rectangle rule u in [0, W).
  LidarImageSpec shifted = spec;
  shifted.K(0, 2) -= 0.5;
  shifted.K(1, 2) -= 0.5;
  return count_points_in_image(points, num_points, T_cam_lidar, shifted);
}

}  // namespace calibformer::geometry
