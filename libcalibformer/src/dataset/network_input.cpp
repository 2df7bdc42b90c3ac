#include "calibformer/dataset/network_input.h"

#include <c10/util/StringUtil.h>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/error.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/pinhole_view.h"

namespace calibformer::dataset {

cv::Mat pad_and_resize(const cv::Mat& rgb, const geometry::InputGeometry& g) {
  TORCH_CHECK(rgb.type() == CV_8UC3, "pad_and_resize: expected a CV_8UC3 image");
  if (rgb.cols > g.pad_width || rgb.rows > g.pad_height) {
    throw ConfigError(c10::str("image of ", rgb.cols, "x", rgb.rows,
                               " px is larger than the padded "
                               "input size ",
                               g.pad_width, "x", g.pad_height));
  }
  cv::Mat padded;
  cv::copyMakeBorder(rgb, padded, 0, static_cast<int>(g.pad_height) - rgb.rows, 0,
                     static_cast<int>(g.pad_width) - rgb.cols, cv::BORDER_CONSTANT,
                     cv::Scalar(0, 0, 0));
  cv::Mat out;
  cv::resize(padded, out, cv::Size(static_cast<int>(g.net_width), static_cast<int>(g.net_height)),
             0, 0, cv::INTER_AREA);
  return out;
}

NetworkImage fit_network_image(const cv::Mat& rgb,
                               const Eigen::Matrix3d& K,
                               const geometry::InputGeometry& g) {
  TORCH_CHECK(rgb.type() == CV_8UC3, "fit_network_image: expected a CV_8UC3 image");
  NetworkImage out;
  out.fit = geometry::fit_image(g, K, rgb.cols, rgb.rows);
  if (out.fit.scaled) {
    cv::Mat scaled;
    cv::resize(rgb, scaled,
               cv::Size(static_cast<int>(out.fit.width), static_cast<int>(out.fit.height)), 0, 0,
               cv::INTER_AREA);
    out.rgb = pad_and_resize(scaled, g);
  } else {
    out.rgb = pad_and_resize(rgb, g);
  }
  out.spec = geometry::fitted_lidar_spec(g, K, rgb.cols, rgb.rows);
  return out;
}

NetworkImage read_network_image(const std::filesystem::path& path,
                                const Eigen::Matrix3d& K,
                                const geometry::InputGeometry& g,
                                int64_t expected_width,
                                int64_t expected_height) {
  const cv::Mat rgb = io::read_image_rgb(path);
  if (expected_width > 0 && (rgb.cols != expected_width || rgb.rows != expected_height)) {
    throw FormatError(c10::str(path.string(), ": decoded size ", rgb.cols, "x", rgb.rows,
                               " differs from the sequence's ", expected_width, "x",
                               expected_height, " (its PNG header, or its first frame's)"));
  }
  return fit_network_image(rgb, K, g);
}

NetworkImage read_network_image(const std::filesystem::path& path,
                                const camera::Camera& camera,
                                const geometry::InputGeometry& g) {
  if (camera.is_pinhole()) return read_network_image(path, camera.K(), g);
  const cv::Mat rgb = io::read_image_rgb(path);
  if (rgb.cols != camera.width() || rgb.rows != camera.height()) {
    throw FormatError(c10::str(path.string(), ": image is ", rgb.cols, "x", rgb.rows, " px, the ",
                               camera::to_string(camera.model()), " calibration's ", camera.width(),
                               "x", camera.height(), " px"));
  }
  const camera::Camera pinhole = io::virtual_pinhole(camera);
  return fit_network_image(io::remap_to_pinhole(rgb, camera, pinhole), pinhole.K(), g);
}

void image_to_tensor(const cv::Mat& rgb, float* out) {
  TORCH_CHECK(rgb.type() == CV_8UC3, "image_to_tensor: expected a CV_8UC3 image");
  const int64_t plane = static_cast<int64_t>(rgb.rows) * rgb.cols;
  float scale[3], shift[3];
  for (int c = 0; c < 3; ++c) {
    scale[c] = 1.0f / (255.0f * kImageNetStd[c]);
    shift[c] = -kImageNetMean[c] / kImageNetStd[c];
  }
  for (int y = 0; y < rgb.rows; ++y) {
    const auto* row = rgb.ptr<uint8_t>(y);
    const int64_t base = static_cast<int64_t>(y) * rgb.cols;
    for (int x = 0; x < rgb.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        out[c * plane + base + x] = static_cast<float>(row[3 * x + c]) * scale[c] + shift[c];
      }
    }
  }
}

torch::Tensor image_to_tensor(const cv::Mat& rgb) {
  auto t = torch::empty({3, rgb.rows, rgb.cols}, torch::kFloat32);
  image_to_tensor(rgb, t.data_ptr<float>());
  return t;
}

}  // namespace calibformer::dataset
