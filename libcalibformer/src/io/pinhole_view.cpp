#include "calibformer/io/pinhole_view.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "calibformer/core/check.h"

namespace calibformer::io {

camera::Camera virtual_pinhole(const camera::Camera& camera) {
  if (camera.is_pinhole()) return camera;
  const double half_width = 0.5 * camera.width();
  const double f =
      std::max(camera.fx(), half_width / std::tan(kPinholeViewMaxHalfFovDeg * M_PI / 180.0));
  Eigen::Matrix3d K;
  K << f, 0.0, camera.cx(), 0.0, f, camera.cy(), 0.0, 0.0, 1.0;
  return camera::Camera::pinhole(K, camera.width(), camera.height());
}

cv::Mat remap_to_pinhole(const cv::Mat& rgb,
                         const camera::Camera& camera,
                         const camera::Camera& pinhole) {
  CALIBFORMER_CHECK(
      rgb.type() == CV_8UC3 && rgb.cols == camera.width() && rgb.rows == camera.height(),
      "remap_to_pinhole: expected a CV_8UC3 image of ", camera.width(), "x", camera.height(),
      " px, got ", rgb.cols, "x", rgb.rows);
  cv::Mat map_x(pinhole.height(), pinhole.width(), CV_32FC1, cv::Scalar(-1.0f));
  cv::Mat map_y(pinhole.height(), pinhole.width(), CV_32FC1, cv::Scalar(-1.0f));
  const Eigen::Matrix3d K_inv = pinhole.K().inverse();
  for (int v = 0; v < pinhole.height(); ++v) {
    for (int u = 0; u < pinhole.width(); ++u) {
      const Eigen::Vector3d ray = K_inv * Eigen::Vector3d(u, v, 1.0);
      Eigen::Vector2d uv;
      if (!camera.project_to_image(ray, &uv)) continue;
      map_x.at<float>(v, u) = static_cast<float>(uv.x());
      map_y.at<float>(v, u) = static_cast<float>(uv.y());
    }
  }
  cv::Mat out;
  cv::remap(rgb, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

}  // namespace calibformer::io
