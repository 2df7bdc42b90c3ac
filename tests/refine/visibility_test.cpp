// The occlusion z-buffer on a hand-made scene.
#include "calibformer/refine/visibility.h"

#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

namespace calibformer {
namespace {

TEST(VisibilityTest, PointsBehindANearerSurfaceAreHidden) {
  Eigen::Matrix3d K;
  K << 100, 0, 50, 0, 100, 40, 0, 0, 1;
  // Camera frame = LiDAR frame here. A wall at 10 m and a 1 m wide board at 5 m in front of it,
  // sampled every 2 cm (denser than the 4 px cells).
  std::vector<Eigen::Vector3f> points;
  for (float x = -4.0F; x <= 4.0F; x += 0.05F) {
    for (float y = -3.0F; y <= 3.0F; y += 0.05F) points.emplace_back(x, y, 10.0F);
  }
  for (float x = -0.5F; x <= 0.5F; x += 0.02F) {
    for (float y = -0.5F; y <= 0.5F; y += 0.02F) points.emplace_back(x, y, 5.0F);
  }
  const refine::VisibilityOptions options;
  const refine::DepthBuffer depth(points, geometry::Pose::Identity(),
                                  camera::Camera::pinhole(K, 100, 80), 100, 80, options);
  EXPECT_TRUE(depth.visible({0.0, 0.0, 5.0}));    // on the board
  EXPECT_FALSE(depth.visible({0.0, 0.0, 10.0}));  // the wall behind it
  EXPECT_TRUE(depth.visible({3.0, 0.0, 10.0}));   // the wall beside it
  EXPECT_TRUE(depth.visible({0.0, 0.0, 5.4}));    // within the margin (10 % + 0.3 m)
  EXPECT_FALSE(depth.visible({0.0, 0.0, 6.0}));
  EXPECT_FALSE(depth.visible({0.0, 0.0, -1.0}));   // behind the camera
  EXPECT_FALSE(depth.visible({10.0, 0.0, 10.0}));  // outside the image
  EXPECT_FALSE(depth.visible({0.0, 0.0, 0.5}));    // nearer than min_depth_m
}

TEST(VisibilityTest, ProjectionFollowsThePixelCentreConvention) {
  Eigen::Matrix3d K;
  K << 100, 0, 50, 0, 100, 40, 0, 0, 1;
  double u = 0.0, v = 0.0;
  EXPECT_TRUE(
      refine::project_point(camera::Camera::pinhole(K, 100, 80), 100, 80, {0.0, 0.0, 2.0}, &u, &v));
  EXPECT_DOUBLE_EQ(u, 50.0);
  EXPECT_DOUBLE_EQ(v, 40.0);
  EXPECT_TRUE(refine::project_point(camera::Camera::pinhole(K, 100, 80), 100, 80,
                                    {-1.004, 0.0, 2.0}, &u, &v));  // u = -0.2
  EXPECT_FALSE(refine::project_point(camera::Camera::pinhole(K, 100, 80), 100, 80,
                                     {-1.012, 0.0, 2.0}, &u, &v));  // u = -0.6
}

TEST(VisibilityTest, EachPointOfTheBufferIsAsVisibleAsWhenProjectedAgain) {
  // A 195-deg equidistant lens (TUM-VI's coefficients) on a sensor wider than tall, so that
  // returns behind the camera, beyond the image's widest angle and inside it all occur; a
  // pinhole of the same size beside it.
  Eigen::Matrix3d K;
  K << 300, 0, 639.5, 0, 300, 239.5, 0, 0, 1;
  const std::vector<camera::Camera> cameras = {
      camera::Camera::make(camera::LensModel::kEquidistant, 1280, 480, 300, 300, 639.5, 239.5,
                           {0.0035, 0.0007, -0.0021, 0.0002}),
      camera::Camera::pinhole(K, 1280, 480)};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> coord(-20.0F, 20.0F);
  std::vector<Eigen::Vector3f> points(20000);
  for (auto& p : points) p = {coord(rng), coord(rng), coord(rng)};
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, -0.4).normalized()).matrix();
  T.translation() = Eigen::Vector3d(0.3, -0.1, 0.5);
  refine::VisibilityOptions nothing_hidden;  // no occlusion: visible = in range and in image
  nothing_hidden.absolute_tolerance_m = 1e3;
  for (const auto& camera : cameras) {
    const refine::DepthBuffer depth(points, T, camera, 1280, 480, refine::VisibilityOptions{});
    const refine::DepthBuffer all(points, T, camera, 1280, 480, nothing_hidden);
    int seen = 0, in_image = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d p = T * points[i].cast<double>();
      const bool again = depth.visible(p);
      ASSERT_EQ(depth.visible_point(i), again) << camera.describe() << ", point " << i;
      seen += again ? 1 : 0;
      const double range = camera.is_pinhole() ? p.z() : p.norm();
      double u = 0.0, v = 0.0;
      const bool projects = range >= nothing_hidden.min_depth_m &&
                            range <= nothing_hidden.max_depth_m &&
                            refine::project_point(camera, 1280, 480, p, &u, &v);
      ASSERT_EQ(all.visible_point(i), projects) << camera.describe() << ", point " << i;
      in_image += projects ? 1 : 0;
    }
    EXPECT_GT(seen, 1000) << camera.describe();
    EXPECT_LT(seen, in_image) << camera.describe();  // some are hidden
    EXPECT_LT(in_image, 15000) << camera.describe();
  }
}

TEST(VisibilityTest, RejectsBadOptions) {
  refine::VisibilityOptions options;
  options.cell_px = 0.5;
  EXPECT_THROW(options.validate(), ConfigError);
  options = {};
  options.max_depth_m = 0.5;
  EXPECT_THROW(options.validate(), ConfigError);
}

}  // namespace
}  // namespace calibformer
