#include "calibformer/io/pinhole_view.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/check.h"

namespace calibformer {
namespace {

camera::Camera fisheye() {
  return camera::Camera::make(camera::LensModel::kEquidistant, 320, 240, 320 / M_PI, 320 / M_PI,
                              159.5, 119.5, {0.02, -0.005, 0.001, 0.0});
}

/// An image whose red channel rises with x and green with y (bilinear sampling is exact on it).
cv::Mat ramp(int width, int height) {
  cv::Mat rgb(height, width, CV_8UC3);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uint8_t>(u * 255 / (width - 1)),
                                          static_cast<uint8_t>(v * 255 / (height - 1)), 200);
    }
  }
  return rgb;
}

TEST(PinholeViewTest, KeepsTheCentresResolutionUpToAHundredDegrees) {
  const camera::Camera lens = fisheye();
  const camera::Camera view = io::virtual_pinhole(lens);
  EXPECT_TRUE(view.is_pinhole());
  EXPECT_EQ(view.width(), lens.width());
  EXPECT_EQ(view.height(), lens.height());
  EXPECT_DOUBLE_EQ(view.cx(), lens.cx());
  // The fisheye's f (102 px) would see ~115 deg across; the view keeps 100 deg.
  EXPECT_NEAR(view.fx(), 160.0 / std::tan(50.0 * M_PI / 180.0), 1e-9);
  EXPECT_NEAR(2.0 * std::atan(160.0 / view.fx()) * 180.0 / M_PI, 100.0, 1e-9);
  // A narrow lens keeps its own focal length; a pinhole is its own view.
  const auto radtan = camera::Camera::make(camera::LensModel::kRadtan, 320, 240, 400, 400, 160, 120,
                                           {-0.3, 0.1, 0.0, 0.0});
  EXPECT_DOUBLE_EQ(io::virtual_pinhole(radtan).fx(), 400.0);
  Eigen::Matrix3d K;
  K << 300, 0, 150, 0, 300, 100, 0, 0, 1;
  const auto pinhole = camera::Camera::pinhole(K, 320, 240);
  EXPECT_EQ(io::virtual_pinhole(pinhole), pinhole);
}

TEST(PinholeViewTest, EachPixelTakesTheLensPixelOnItsRay) {
  const camera::Camera lens = fisheye();
  const camera::Camera view = io::virtual_pinhole(lens);
  const cv::Mat rgb = ramp(lens.width(), lens.height());
  const cv::Mat out = io::remap_to_pinhole(rgb, lens, view);
  ASSERT_EQ(out.cols, view.width());
  ASSERT_EQ(out.rows, view.height());
  int checked = 0;
  for (int v = 5; v < view.height(); v += 23) {
    for (int u = 5; u < view.width(); u += 29) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(lens.project_to_image(view.K().inverse() * Eigen::Vector3d(u, v, 1), &uv));
      const cv::Vec3b got = out.at<cv::Vec3b>(v, u);
      EXPECT_NEAR(got[0], uv.x() * 255.0 / (lens.width() - 1), 1.5) << u << ", " << v;
      EXPECT_NEAR(got[1], uv.y() * 255.0 / (lens.height() - 1), 1.5) << u << ", " << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
}

TEST(PinholeViewTest, RaysOutsideTheLensImageStayBlack) {
  // A view wider than the lens's image: its corners see beyond the lens image.
  const camera::Camera lens = camera::Camera::make(camera::LensModel::kRadtan, 320, 240, 400, 400,
                                                   160, 120, {-0.1, 0.0, 0.0, 0.0});
  Eigen::Matrix3d K;
  K << 100, 0, 160, 0, 100, 120, 0, 0, 1;
  const cv::Mat out =
      io::remap_to_pinhole(ramp(320, 240), lens, camera::Camera::pinhole(K, 320, 240));
  EXPECT_EQ(out.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(out.at<cv::Vec3b>(120, 160), cv::Vec3b(0, 0, 0));
  EXPECT_THROW(io::remap_to_pinhole(ramp(100, 100), lens, camera::Camera::pinhole(K, 320, 240)),
               InvalidArgument);
}

}  // namespace
}  // namespace calibformer
