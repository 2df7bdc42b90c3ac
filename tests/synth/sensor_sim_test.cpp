#include <cmath>
#include <cstring>
#include <numeric>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/synth/camera_sim.h"
#include "calibformer/synth/kitti_rig.h"
#include "calibformer/synth/lidar_sim.h"
#include "calibformer/synth/street_generator.h"
#include "calibformer/synth/synth_sequence.h"

namespace calibformer::synth {
namespace {

/// Order-sensitive hash of every primitive's numbers.
uint64_t scene_hash(const Scene& s) {
  uint64_t h = 1469598103934665603ULL;
  const auto mix = [&](const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  };
  for (const Primitive& p : s.static_primitives) {
    mix(p.center.data(), 12);
    mix(p.size.data(), 12);
  }
  mix(&s.lighting.exposure, sizeof(float));
  return h;
}

Scene ground_only() {
  Scene s;
  s.materials.push_back(Material{MaterialKind::kGround});
  return s;
}

/// Camera 1.65 m above the ground looking along +x (camera x right = world -y, y down = -z).
geometry::Pose level_camera(double height) {
  Eigen::Matrix3d R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return geometry::pose_from_rt(R, Eigen::Vector3d(0, 0, height));
}

TEST(StreetGeneratorTest, KeyedOnSeedAndSequence) {
  const auto a = generate_street(3, 0, 2.0), b = generate_street(3, 0, 2.0);
  EXPECT_EQ(scene_hash(a.scene), scene_hash(b.scene));
  EXPECT_EQ(a.scene.static_primitives.size(), b.scene.static_primitives.size());
  EXPECT_NE(scene_hash(a.scene), scene_hash(generate_street(4, 0, 2.0).scene));
  EXPECT_NE(scene_hash(a.scene), scene_hash(generate_street(3, 1, 2.0).scene));
  EXPECT_GT(a.scene.static_primitives.size(), 200u);
  EXPECT_FALSE(a.scene.movers.empty());
}

TEST(CameraSimTest, DepthBufferOfTheGroundPlane) {
  const Scene scene = ground_only();
  const SceneSnapshot snap(scene, 0.0);
  CameraConfig cfg;
  cfg.width = 200;
  cfg.height = 100;
  const Eigen::Matrix3d K = scaled_intrinsics(cfg.width, cfg.height);
  const CameraImage img = render_camera(
      snap, level_camera(1.65),
      camera::Camera::pinhole(K, static_cast<int>(cfg.width), static_cast<int>(cfg.height)), cfg,
      {}, false, 2);
  int checked = 0;
  for (int64_t v = 0; v < cfg.height; ++v) {
    const double dv = static_cast<double>(v) - K(1, 2);
    for (int64_t u = 0; u < cfg.width; u += 7) {
      const float depth = img.depth[static_cast<size_t>(v * cfg.width + u)];
      if (dv <= 1.0) {
        EXPECT_EQ(img.surface[static_cast<size_t>(v * cfg.width + u)], CameraImage::kSkySurface);
        continue;
      }
      EXPECT_NEAR(depth, K(1, 1) * 1.65 / dv, 1e-4 * depth) << "pixel " << u << ", " << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 500);
}

TEST(CameraSimTest, ColourIsDeterministicAcrossThreads) {
  SynthConfig cfg;
  cfg.camera.width = 160;
  cfg.camera.height = 64;
  cfg.num_frames = 2;
  const SynthSequence seq(cfg, 0);
  const SceneSnapshot snap(seq.world().scene, seq.time(1));
  const auto a =
      render_camera(snap, seq.T_world_camera(1), seq.camera(), cfg.camera, seq.key(1), true, 1);
  const auto b =
      render_camera(snap, seq.T_world_camera(1), seq.camera(), cfg.camera, seq.key(1), true, 3);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.depth, b.depth);
  const double mean = std::accumulate(a.rgb.begin(), a.rgb.end(), 0.0) / a.rgb.size();
  EXPECT_GT(mean, 40.0);
  EXPECT_LT(mean, 220.0);
}

TEST(LidarSimTest, ElevationsSpanTheHdl64Fan) {
  const LidarConfig cfg;
  const auto e = lidar_elevations(cfg);
  ASSERT_EQ(e.size(), 64u);
  EXPECT_NEAR(e.front(), 2.0 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(e.back(), -24.9 * M_PI / 180.0, 1e-12);
  EXPECT_NEAR(e[31], -8.33 * M_PI / 180.0, 1e-12);
  for (size_t i = 1; i < e.size(); ++i) EXPECT_LT(e[i], e[i - 1]);
}

TEST(LidarSimTest, GroundReturnsHaveCentimetreNoise) {
  const Scene scene = ground_only();
  const SceneSnapshot snap(scene, 0.0);
  LidarConfig cfg;
  cfg.columns = 360;
  geometry::Pose T = geometry::Pose::Identity();
  T.translation().z() = 1.73;
  const LidarScan scan = simulate_lidar(snap, T, cfg, {}, 2);
  ASSERT_GT(scan.num_points(), 1000);
  double sum_sq = 0.0;
  for (int64_t i = 0; i < scan.num_points(); ++i) {
    const float* p = &scan.points[static_cast<size_t>(4 * i)];
    const double range = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    const double true_range = 1.73 * range / -p[2];  // same direction, on the plane
    sum_sq += (range - true_range) * (range - true_range);
    EXPECT_LE(range, cfg.max_range_m + 0.1);
    EXPECT_GE(p[3], 0.0f);
    EXPECT_LE(p[3], 1.0f);
  }
  EXPECT_NEAR(std::sqrt(sum_sq / static_cast<double>(scan.num_points())), cfg.range_noise_m, 0.003);
}

TEST(LidarSimTest, FullScansHaveKittiLikePointCounts) {
  for (uint64_t seed : {0, 1, 2}) {
    SynthConfig cfg;
    cfg.seed = seed;
    cfg.threads = 2;
    const SynthSequence seq(cfg, 0);
    const SceneSnapshot snap(seq.world().scene, seq.time(5));
    const LidarScan scan = simulate_lidar(snap, seq.T_world_lidar(5), cfg.lidar, seq.key(5), 2);
    EXPECT_EQ(scan.num_rays, 64 * 2083);
    EXPECT_GE(scan.num_points(), 100000) << "seed " << seed;
    EXPECT_LE(scan.num_points(), 130000) << "seed " << seed;
    // Reflectance follows the material: lane paint and signs bright, asphalt dark.
    int bright = 0, dark = 0;
    for (int64_t i = 0; i < scan.num_points(); ++i) {
      const float r = scan.points[static_cast<size_t>(4 * i + 3)];
      bright += r > 0.4f;
      dark += r < 0.1f;
    }
    EXPECT_GT(bright, 200) << "seed " << seed;
    EXPECT_GT(dark, 20000) << "seed " << seed;
  }
}

}  // namespace
}  // namespace calibformer::synth
