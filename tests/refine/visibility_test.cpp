// The occlusion z-buffer on a hand-made scene.
#include "calibformer/refine/visibility.h"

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
