#include "calibformer/viz/overlay.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/imgproc.hpp>

namespace calibformer::viz {

cv::Vec3b depth_colour(double depth_m, const OverlayOptions& options) {
  // Log-scaled depth in [0, 1], then a turbo-like ramp red -> yellow -> green -> cyan -> blue.
  const double lo = std::log(options.near_depth_m), hi = std::log(options.max_depth_m);
  double x = (std::log(std::max(depth_m, options.near_depth_m)) - lo) / (hi - lo);
  x = std::clamp(x, 0.0, 1.0);
  const auto ramp = [](double v) { return static_cast<uchar>(std::clamp(v, 0.0, 1.0) * 255.0); };
  const double r = 1.5 - std::abs(4.0 * x - 0.5);
  const double g = 1.5 - std::abs(4.0 * x - 2.0);
  const double b = 1.5 - std::abs(4.0 * x - 3.5);
  return {ramp(r), ramp(g), ramp(b)};
}

namespace {
struct Dot {
  double depth;
  cv::Point pixel;
};

/// Draws the dots far to near, so near ones stay on top.
void draw_dots(std::vector<Dot> dots, const OverlayOptions& options, cv::Mat* out) {
  std::sort(dots.begin(), dots.end(), [](const Dot& a, const Dot& b) { return a.depth > b.depth; });
  for (const auto& d : dots) {
    const cv::Vec3b c = depth_colour(d.depth, options);
    if (options.radius_px <= 0) {
      out->at<cv::Vec3b>(d.pixel) = c;
    } else {
      cv::circle(*out, d.pixel, options.radius_px, cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
    }
  }
}
}  // namespace

cv::Mat draw_lidar_overlay(const cv::Mat& rgb,
                           const float* points,
                           int64_t num_points,
                           const Eigen::Matrix3d& K,
                           const geometry::Pose& T_cam_lidar,
                           const OverlayOptions& options) {
  cv::Mat out = rgb.clone();
  std::vector<Dot> dots;
  const Eigen::Matrix3d r = T_cam_lidar.linear();
  const Eigen::Vector3d t = T_cam_lidar.translation();
  for (int64_t i = 0; i < num_points; ++i) {
    const Eigen::Vector3d p(points[4 * i], points[4 * i + 1], points[4 * i + 2]);
    const Eigen::Vector3d c = r * p + t;
    if (!(c.z() > 0.0 && c.z() <= options.max_depth_m)) continue;
    const Eigen::Vector3d uv = K * c;
    const double u = std::floor(uv.x() / c.z() + 0.5), v = std::floor(uv.y() / c.z() + 0.5);
    if (!(u >= 0 && u < out.cols && v >= 0 && v < out.rows)) continue;
    dots.push_back({c.z(), cv::Point(static_cast<int>(u), static_cast<int>(v))});
  }
  draw_dots(std::move(dots), options, &out);
  return out;
}

cv::Mat draw_lidar_overlay(const cv::Mat& rgb,
                           const float* points,
                           int64_t num_points,
                           const camera::Camera& camera,
                           const geometry::Pose& T_cam_lidar,
                           const OverlayOptions& options) {
  if (camera.is_pinhole()) {
    return draw_lidar_overlay(rgb, points, num_points, camera.K(), T_cam_lidar, options);
  }
  cv::Mat out = rgb.clone();
  std::vector<Dot> dots;
  for (int64_t i = 0; i < num_points; ++i) {
    const Eigen::Vector3d p(points[4 * i], points[4 * i + 1], points[4 * i + 2]);
    const Eigen::Vector3d c = T_cam_lidar * p;
    const double range = c.norm();
    double uv[2];
    if (!(range > 0.0 && range <= options.max_depth_m) || !camera.project(c.data(), uv)) continue;
    const double u = std::floor(uv[0] + 0.5), v = std::floor(uv[1] + 0.5);
    if (!(u >= 0 && u < out.cols && v >= 0 && v < out.rows)) continue;
    dots.push_back({range, cv::Point(static_cast<int>(u), static_cast<int>(v))});
  }
  draw_dots(std::move(dots), options, &out);
  return out;
}

void draw_label(cv::Mat& rgb, const std::string& text) {
  int baseline = 0;
  const double scale = std::max(0.4, rgb.rows / 600.0);
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  cv::rectangle(rgb, cv::Rect(0, 0, size.width + 8, size.height + baseline + 8),
                cv::Scalar(20, 20, 20), cv::FILLED);
  cv::putText(rgb, text, cv::Point(4, size.height + 4), cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

cv::Mat tile_images(const std::vector<cv::Mat>& images, int columns) {
  if (images.empty()) return {};
  columns = std::max(1, std::min<int>(columns, static_cast<int>(images.size())));
  const int rows = (static_cast<int>(images.size()) + columns - 1) / columns;
  const cv::Size cell = images.front().size();
  cv::Mat sheet(cell.height * rows, cell.width * columns, CV_8UC3, cv::Scalar(0, 0, 0));
  for (size_t i = 0; i < images.size(); ++i) {
    cv::Mat resized;
    cv::resize(images[i], resized, cell, 0, 0, cv::INTER_AREA);
    const int col = static_cast<int>(i) % columns, row = static_cast<int>(i) / columns;
    resized.copyTo(sheet(cv::Rect(col * cell.width, row * cell.height, cell.width, cell.height)));
  }
  return sheet;
}

}  // namespace calibformer::viz
