// Camera features: the inverse distance transform against brute force, edge orientation.
#include "calibformer/refine/image_features.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "calibformer/camera/camera.h"
#include "calibformer/core/error.h"

namespace calibformer {
namespace {

TEST(ImageFeaturesTest, InverseDistanceTransformEqualsBruteForce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  cv::Mat edge = cv::Mat::zeros(23, 31, CV_32F);
  for (int k = 0; k < 25; ++k) {
    edge.at<float>(static_cast<int>(rng() % 23), static_cast<int>(rng() % 31)) = u(rng);
  }
  const double gamma = 0.8;
  const cv::Mat fast = refine::inverse_distance_transform(edge, gamma);
  for (int r = 0; r < edge.rows; ++r) {
    for (int c = 0; c < edge.cols; ++c) {
      double best = 0.0;
      for (int rr = 0; rr < edge.rows; ++rr) {
        for (int cc = 0; cc < edge.cols; ++cc) {
          best = std::max(
              best, edge.at<float>(rr, cc) * std::pow(gamma, std::abs(r - rr) + std::abs(c - cc)));
        }
      }
      ASSERT_NEAR(fast.at<float>(r, c), best, 1e-5) << "at row " << r << ", column " << c;
    }
  }
}

TEST(ImageFeaturesTest, EdgeStrengthSeparatesTheTwoOrientations) {
  cv::Mat grey = cv::Mat::zeros(40, 40, CV_32F);
  grey(cv::Rect(20, 0, 20, 40)) = 1.0F;  // a vertical edge between columns 19 and 20
  cv::Mat strength[2];
  refine::edge_strength(grey, 1.0, 0.98, strength);
  // Gradient across x: full strength (to the quantile's histogram resolution).
  EXPECT_NEAR(strength[0].at<float>(20, 19), 1.0F, 1e-3);
  EXPECT_NEAR(strength[1].at<float>(20, 19), 0.0F, 1e-6);  // none across y
  EXPECT_LT(strength[0].at<float>(20, 5), 1e-6);
}

TEST(ImageFeaturesTest, LevelsAreCoarseToFineAndBounded) {
  cv::Mat rgb(60, 80, CV_8UC3, cv::Scalar(20, 20, 20));
  rgb(cv::Rect(30, 10, 20, 40)) = cv::Scalar(220, 200, 180);
  refine::ImageFeatureOptions options;
  const auto f = refine::compute_image_features(rgb, options);
  ASSERT_EQ(f.levels.size(), options.edge_widths_px.size());
  for (const auto& level : f.levels) {
    for (const auto& field : level.edge_field) {
      double lo = 0, hi = 0;
      cv::minMaxLoc(field, &lo, &hi);
      EXPECT_GE(lo, 0.0);
      EXPECT_LE(hi, 1.0 + 1e-6);
    }
  }
  // A pixel 10 px from the edge keeps more of it in the coarse field than in the fine one.
  EXPECT_GT(f.levels.front().edge_field[0].at<float>(30, 19),
            f.levels.back().edge_field[0].at<float>(30, 19));
}

TEST(ImageFeaturesTest, EachLevelIsMadeFromTheBaseMapsWithItsOwnWidth) {
  cv::Mat rgb(50, 70, CV_8UC3, cv::Scalar(30, 30, 30));
  rgb(cv::Rect(20, 5, 25, 30)) = cv::Scalar(200, 210, 190);
  rgb(cv::Rect(5, 40, 60, 4)) = cv::Scalar(120, 90, 60);
  refine::ImageFeatureOptions options;
  options.edge_widths_px = {10, 4, 2};
  const auto f = refine::compute_image_features(rgb, options);
  const auto base = refine::compute_image_base(rgb, options);
  ASSERT_EQ(f.levels.size(), 3U);
  EXPECT_EQ(f.width, 70);
  EXPECT_EQ(f.height, 50);
  const auto blurred = [](const cv::Mat& m, double sigma) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
    return out;
  };
  for (size_t s = 0; s < f.levels.size(); ++s) {
    const double w = options.edge_widths_px[s];
    const auto& level = f.levels[s];
    EXPECT_EQ(level.edge_width_px, w);
    for (int k = 0; k < 2; ++k) {
      const cv::Mat expected =
          blurred(refine::inverse_distance_transform(base.edge_strength[k], std::exp(-1.0 / w)),
                  options.field_smoothing_px);
      EXPECT_EQ(cv::norm(level.edge_field[k], expected, cv::NORM_INF), 0.0)
          << "level " << s << ", orientation " << k;
    }
    EXPECT_EQ(cv::norm(level.grey, blurred(base.grey, std::max(0.5, w * options.grey_blur_ratio)),
                       cv::NORM_INF),
              0.0)
        << "level " << s;
  }
}

camera::Camera pinhole_camera(double f, int width, int height) {
  Eigen::Matrix3d K;
  K << f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1;
  return camera::Camera::pinhole(K, width, height);
}

TEST(ImageFeaturesTest, CentrePixelAngleIsTheAngleBetweenTheTwoRays) {
  EXPECT_NEAR(refine::centre_pixel_angle_rad(pinhole_camera(721.5377, 1241, 376)),
              std::atan(1.0 / 721.5377), 1e-12);
  // An equidistant lens maps angle to radius linearly at its centre: f px per radian.
  const auto fisheye = camera::Camera::make(camera::LensModel::kEquidistant, 1241, 376, 1241 / M_PI,
                                            1241 / M_PI, 620, 187.5, {0, 0, 0, 0});
  EXPECT_NEAR(refine::centre_pixel_angle_rad(fisheye), M_PI / 1241, 1e-9);
}

TEST(ImageFeaturesTest, StagesReachFinerWidthsOnlyWhereTheLensPixelsSpanWideAngles) {
  const refine::ImageFeatureOptions options;
  const std::vector<double> base = options.edge_widths_px;
  // nuScenes' front camera (3 px: 0.14 deg) keeps the stages.
  EXPECT_EQ(refine::stage_widths_px(options, pinhole_camera(1266.417, 1600, 900)), base);
  // KITTI's pinhole (0.24 deg), KITTI-360's (0.31 deg) and a 180-deg equidistant fisheye
  // (0.44 deg) get one stage at half the finest width.
  std::vector<double> finer = base;
  finer.push_back(1.5);
  EXPECT_EQ(refine::stage_widths_px(options, pinhole_camera(721.5377, 1241, 376)), finer);
  EXPECT_EQ(refine::stage_widths_px(options, pinhole_camera(552.554261, 1408, 376)), finer);
  const auto fisheye = camera::Camera::make(camera::LensModel::kEquidistant, 1241, 376, 1241 / M_PI,
                                            1241 / M_PI, 620, 187.5, {0.02, -0.005, 0.001, 0});
  EXPECT_EQ(refine::stage_widths_px(options, fisheye), finer);
  // A wider limit keeps the pinholes' four stages.
  refine::ImageFeatureOptions wide = options;
  wide.max_finest_width_deg = 0.35;
  EXPECT_EQ(refine::stage_widths_px(wide, pinhole_camera(552.554261, 1408, 376)), base);
  EXPECT_EQ(refine::stage_widths_px(wide, fisheye), finer);
  // However wide the pixels, no stage is narrower than min_stage_width_px.
  EXPECT_EQ(refine::stage_widths_px(options, pinhole_camera(100, 640, 480)), finer);
  refine::ImageFeatureOptions narrow = options;
  narrow.min_stage_width_px = 0.5;
  finer.push_back(0.75);
  EXPECT_EQ(refine::stage_widths_px(narrow, pinhole_camera(100, 640, 480)), finer);
}

TEST(ImageFeaturesTest, RejectsBadOptions) {
  using ::testing::HasSubstr;
  using ::testing::ThrowsMessage;
  refine::ImageFeatureOptions options;
  options.edge_widths_px = {8, 0};
  EXPECT_THAT([&] { options.validate(); },
              ThrowsMessage<ConfigError>(HasSubstr("edge_widths_px[1] = 0")));
  options = {};
  options.edge_percentile = 1.0;
  EXPECT_THROW(options.validate(), ConfigError);
  options = {};
  options.max_finest_width_deg = 0.0;
  EXPECT_THAT([&] { options.validate(); },
              ThrowsMessage<ConfigError>(HasSubstr("max_finest_width_deg = 0")));
  options = {};
  options.min_stage_width_px = -1.0;
  EXPECT_THAT([&] { options.validate(); },
              ThrowsMessage<ConfigError>(HasSubstr("min_stage_width_px = -1")));
}

}  // namespace
}  // namespace calibformer
