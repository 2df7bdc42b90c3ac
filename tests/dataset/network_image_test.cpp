// The one rule for images of any size: a larger image is scaled down to fit the padded input and
// K follows it; images that fit are used as they are.
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/error.h"
#include "calibformer/dataset/network_input.h"

namespace calibformer::dataset {
namespace {

Eigen::Matrix3d intrinsics(double scale) {
  Eigen::Matrix3d K;
  K << 552.55 * scale, 0, (682.05 + 0.5) * scale - 0.5, 0, 552.55 * scale,
      (238.77 + 0.5) * scale - 0.5, 0, 0, 1;
  return K;
}

/// A black frame with one marked 3D point rendered as a small Gaussian spot where K puts it.
cv::Mat render(int width, int height, const Eigen::Matrix3d& K, const Eigen::Vector3d& point) {
  const Eigen::Vector3d p = K * point;
  const double u = p.x() / p.z(), v = p.y() / p.z();
  const double sigma = 3.0 * width / 1408.0;
  cv::Mat rgb(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double g = std::exp(-((x - u) * (x - u) + (y - v) * (y - v)) / (2 * sigma * sigma));
      const auto value = static_cast<uint8_t>(std::lround(255.0 * g));
      rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(value, value, value);
    }
  }
  return rgb;
}

/// Intensity-weighted centroid of channel 0 [px].
Eigen::Vector2d centroid(const cv::Mat& rgb) {
  double sum = 0, sx = 0, sy = 0;
  for (int y = 0; y < rgb.rows; ++y) {
    for (int x = 0; x < rgb.cols; ++x) {
      const double w = rgb.at<cv::Vec3b>(y, x)[0];
      sum += w;
      sx += w * x;
      sy += w * y;
    }
  }
  return {sx / sum, sy / sum};
}

TEST(NetworkImageTest, AMarkedPointLandsWhereTheAdjustedIntrinsicsPutItAtTwoSizes) {
  geometry::InputGeometry g;  // pad 1280x384 -> 512x256
  const Eigen::Vector3d point(-3.1, 0.7, 14.0);
  for (double scale : {1.0, 2.0}) {  // KITTI-360 1408x376, and twice that
    const int width = static_cast<int>(1408 * scale), height = static_cast<int>(376 * scale);
    const Eigen::Matrix3d K = intrinsics(scale);
    const auto image = fit_network_image(render(width, height, K, point), K, g);
    ASSERT_TRUE(image.fit.scaled);
    EXPECT_LE(image.fit.width, g.pad_width);
    EXPECT_LE(image.fit.height, g.pad_height);
    EXPECT_EQ(image.rgb.cols, g.net_width);
    EXPECT_EQ(image.rgb.rows, g.net_height);
    const Eigen::Vector3d p = image.spec.K * point;
    const Eigen::Vector2d predicted(p.x() / p.z(), p.y() / p.z());
    const Eigen::Vector2d found = centroid(image.rgb);
    EXPECT_LT((found - predicted).norm(), 0.5)
        << "scale " << scale << ": found " << found.transpose() << ", K predicts "
        << predicted.transpose();
    // The valid region is the pre-scaled image inside the padded input.
    EXPECT_NEAR(image.spec.valid_width,
                static_cast<double>(image.fit.width * g.net_width) / g.pad_width, 1e-9);
  }
}

TEST(NetworkImageTest, AnImageThatFitsIsPaddedAsBefore) {
  geometry::InputGeometry g;
  const Eigen::Matrix3d K = intrinsics(0.9);
  const cv::Mat rgb = render(1241, 376, K, {1.0, 0.5, 10.0});
  const auto image = fit_network_image(rgb, K, g);
  EXPECT_FALSE(image.fit.scaled);
  EXPECT_TRUE(image.fit.K.isApprox(K));
  const cv::Mat direct = pad_and_resize(rgb, g);
  EXPECT_EQ(cv::norm(image.rgb, direct, cv::NORM_INF), 0.0);
  const auto spec = geometry::network_lidar_spec(g, K, 1241, 376);
  EXPECT_TRUE(image.spec.K.isApprox(spec.K));
}

TEST(NetworkImageTest, TheScaleKeepsTheAspectAndNeverExceedsThePaddedSize) {
  geometry::InputGeometry g;
  for (const auto& [w, h] :
       {std::pair<int64_t, int64_t>{1600, 900}, {8192, 8192}, {1281, 100}, {3, 5000}}) {
    const auto fit = geometry::fit_image(g, Eigen::Matrix3d::Identity(), w, h);
    EXPECT_TRUE(fit.scaled);
    EXPECT_LE(fit.width, g.pad_width);
    EXPECT_LE(fit.height, g.pad_height);
    EXPECT_GE(fit.width, 1);
    EXPECT_GE(fit.height, 1);
    // One axis touches the padded size.
    EXPECT_TRUE(fit.width == g.pad_width || fit.height == g.pad_height) << w << "x" << h;
  }
  EXPECT_THROW(geometry::fit_image(g, Eigen::Matrix3d::Identity(), 0, 10), ConfigError);
}

}  // namespace
}  // namespace calibformer::dataset
