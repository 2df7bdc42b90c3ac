#include "calibformer/refine/visibility.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

namespace calibformer::refine {

namespace {

/// Min over +-k neighbours along one axis of a grid: `lines` lines of `length` cells, neighbours
/// `step` apart, lines `line_stride` apart.
void min_filter(const std::vector<float>& in,
                int lines,
                int length,
                int k,
                int step,
                int line_stride,
                std::vector<float>* out) {
  for (int l = 0; l < lines; ++l) {
    for (int i = 0; i < length; ++i) {
      float m = std::numeric_limits<float>::infinity();
      for (int d = std::max(0, i - k); d <= std::min(length - 1, i + k); ++d) {
        m = std::min(m, in[static_cast<size_t>(l * line_stride + d * step)]);
      }
      (*out)[static_cast<size_t>(l * line_stride + i * step)] = m;
    }
  }
}

}  // namespace

void VisibilityOptions::validate() const {
  auto check = [](bool ok, const char* field, double value, const char* expected) {
    if (!ok) throw ConfigError(str("refine.", field, " = ", value, ", expected ", expected));
  };
  check(cell_px >= 1.0 && cell_px <= 64.0, "occlusion_cell_px", cell_px, "in [1, 64]");
  check(window_cells >= 0 && window_cells <= 8, "occlusion_window_cells", window_cells,
        "in [0, 8]");
  check(relative_tolerance >= 0.0 && std::isfinite(relative_tolerance),
        "occlusion_relative_tolerance", relative_tolerance, ">= 0");
  check(absolute_tolerance_m >= 0.0 && std::isfinite(absolute_tolerance_m),
        "occlusion_absolute_tolerance_m", absolute_tolerance_m, ">= 0");
  check(min_depth_m > 0.0 && max_depth_m > min_depth_m && std::isfinite(max_depth_m), "max_depth_m",
        max_depth_m, "> min_depth_m > 0");
}

VisibilityOptions VisibilityOptions::for_ring_spacing(double ring_spacing_px) const {
  constexpr int kMaxWindowCells = 16;
  VisibilityOptions out = *this;
  if (!(ring_spacing_px > 0.0) || !std::isfinite(ring_spacing_px)) return out;
  const double needed = std::ceil(0.5 * ring_spacing_px / cell_px);
  out.window_cells =
      std::max(window_cells, static_cast<int>(std::min<double>(needed, kMaxWindowCells)));
  return out;
}

bool project_point(const camera::Camera& camera,
                   int width,
                   int height,
                   const Eigen::Vector3d& p,
                   double* u,
                   double* v) {
  if (camera.is_pinhole()) {
    if (!(p.z() > 0.0)) return false;
    *u = (camera.fx() * p.x() + camera.skew() * p.y()) / p.z() + camera.cx();
    *v = camera.fy() * p.y() / p.z() + camera.cy();
  } else {
    double uv[2];
    if (!camera.project(p.data(), uv)) return false;
    *u = uv[0];
    *v = uv[1];
  }
  return *u >= -0.5 && *u < width - 0.5 && *v >= -0.5 && *v < height - 0.5;
}

namespace {
/// The depth the z-buffer compares: z for a pinhole, the range for the wide lens models.
double depth_of(const camera::Camera& camera, const Eigen::Vector3d& p) {
  return camera.is_pinhole() ? p.z() : p.norm();
}

/// DepthBuffer::min_cos_in_image_ of a lens model's camera for a width x height buffer: the
/// cosine of the image's largest angle plus 1e-6 rad, far above the rounding of z / |p| (a
/// pinhole's K arithmetic needs no such bound; a buffer of another size than the camera's
/// takes none).
double min_cos_in_image(const camera::Camera& camera, int width, int height) {
  constexpr double kMarginRad = 1e-6;
  const double angle = camera.image_angle_rad() + kMarginRad;
  if (camera.is_pinhole() || width != camera.width() || height != camera.height() ||
      angle >= M_PI) {
    return -std::numeric_limits<double>::infinity();
  }
  return std::cos(angle);
}
}  // namespace

DepthBuffer::DepthBuffer(const std::vector<Eigen::Vector3f>& points,
                         const geometry::Pose& T_cam_lidar,
                         const camera::Camera& camera,
                         int width,
                         int height,
                         const VisibilityOptions& options)
    : camera_(camera),
      width_(width),
      height_(height),
      cols_(static_cast<int>(std::ceil(width / options.cell_px))),
      rows_(static_cast<int>(std::ceil(height / options.cell_px))),
      options_(options),
      min_cos_in_image_(min_cos_in_image(camera, width, height)) {
  constexpr float kEmpty = std::numeric_limits<float>::infinity();
  std::vector<float> cells(static_cast<size_t>(rows_) * static_cast<size_t>(cols_), kEmpty);
  const Eigen::Matrix3d R = T_cam_lidar.linear();
  const Eigen::Vector3d t = T_cam_lidar.translation();
  point_cell_.assign(points.size(), -1);
  point_depth_.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d q = R * points[i].cast<double>() + t;
    const double depth = depth_of(camera, q);
    const int32_t cell = cell_of(q, depth);
    if (cell < 0) continue;
    point_cell_[i] = cell;
    point_depth_[i] = depth;
    float& nearest = cells[static_cast<size_t>(cell)];
    nearest = std::min(nearest, static_cast<float>(depth));
  }
  // Separable min filter over the window: along rows, then along columns.
  std::vector<float> horizontal(cells.size(), kEmpty);
  min_filter(cells, rows_, cols_, options.window_cells, 1, cols_, &horizontal);
  nearest_.assign(cells.size(), kEmpty);
  min_filter(horizontal, cols_, rows_, options.window_cells, cols_, 1, &nearest_);
}

int32_t DepthBuffer::cell_of(const Eigen::Vector3d& p, double depth) const {
  if (depth < options_.min_depth_m || depth > options_.max_depth_m) return -1;
  if (p.z() < min_cos_in_image_ * depth) return -1;  // beyond the image's widest angle
  double u = 0.0, v = 0.0;
  if (!project_point(camera_, width_, height_, p, &u, &v)) return -1;
  const int c = std::min(cols_ - 1, static_cast<int>((u + 0.5) / options_.cell_px));
  const int r = std::min(rows_ - 1, static_cast<int>((v + 0.5) / options_.cell_px));
  return r * cols_ + c;
}

bool DepthBuffer::in_front(double depth, int32_t cell) const {
  const double nearest = nearest_[static_cast<size_t>(cell)];
  if (!std::isfinite(nearest)) return true;
  return depth <= (1.0 + options_.relative_tolerance) * nearest + options_.absolute_tolerance_m;
}

bool DepthBuffer::visible(const Eigen::Vector3d& p) const {
  const double depth = depth_of(camera_, p);
  const int32_t cell = cell_of(p, depth);
  return cell >= 0 && in_front(depth, cell);
}

bool DepthBuffer::visible_point(size_t i) const {
  const int32_t cell = point_cell_[i];
  return cell >= 0 && in_front(point_depth_[i], cell);
}

}  // namespace calibformer::refine
