// LiDAR features on hand-made scans: ring splitting, depth and reflectance edges, coherence.
#include "calibformer/refine/lidar_features.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/units.h"

namespace calibformer {
namespace {

/// A range image turned into a scan: `rings` beams 0.4 deg apart starting at +2 deg, azimuth
/// steps of 0.2 deg over [-30, 30] deg, each ring stored in increasing azimuth (KITTI's order).
/// range(ring, azimuth_deg) and reflectance(ring, azimuth_deg) define the scene.
template <typename Range, typename Reflectance>
refine::Scan make_range_scan(int rings, Range range, Reflectance reflectance) {
  std::vector<float> rows;
  for (int k = 0; k < rings; ++k) {
    const double el = (2.0 - 0.4 * k) * kDegToRad;
    for (int step = 0; step <= 300; ++step) {
      const double az_deg = -30.0 + 0.2 * step;
      const double r = range(k, az_deg);
      const double az = az_deg * kDegToRad;
      rows.insert(rows.end(), {static_cast<float>(r * std::cos(el) * std::cos(az)),
                               static_cast<float>(r * std::cos(el) * std::sin(az)),
                               static_cast<float>(r * std::sin(el)),
                               static_cast<float>(reflectance(k, az_deg))});
    }
  }
  return refine::make_scan(rows.data(), static_cast<int64_t>(rows.size() / 4), 0.5);
}

double azimuth_deg(const Eigen::Vector3f& p) { return std::atan2(p.y(), p.x()) / kDegToRad; }

TEST(LidarFeaturesTest, SplitsRingsWhereTheAzimuthStartsAgain) {
  const auto scan = make_range_scan(
      5, [](int, double) { return 10.0; }, [](int, double) { return 0.3; });
  ASSERT_EQ(scan.num_rings(), 5);
  EXPECT_EQ(scan.direction, 1);
  EXPECT_EQ(scan.ring_begin[1], 301);
}

TEST(LidarFeaturesTest, APoleInFrontOfAWallGivesVerticalEdgesOnItsSides) {
  // A pole at 5 m covering azimuths [4.1, 6.1] deg in front of a wall at 12 m.
  const auto scan = make_range_scan(
      8, [](int, double az) { return az > 4.1 && az < 6.1 ? 5.0 : 12.0; },
      [](int, double) { return 0.3; });
  refine::LidarFeatureOptions options;
  const auto edges = refine::find_depth_edges(scan, options);
  ASSERT_EQ(edges.size(), 16u);  // two sides x eight rings
  for (const auto& e : edges) {
    EXPECT_EQ(e.orientation, refine::EdgeOrientation::kVertical);
    EXPECT_NEAR(e.point.norm(), 5.0, 1e-3);  // at the nearer range
    const double a = azimuth_deg(e.point);
    // On the bisector between the last pole return and the first wall return.
    EXPECT_TRUE(std::fabs(a - 4.1) < 1e-3 || std::fabs(a - 6.1) < 1e-3) << a;
    EXPECT_FLOAT_EQ(e.weight, 1.0F);  // a 7 m jump
    EXPECT_FALSE(e.reflectance);
  }
  // Chains of eight along the pole's sides pass the coherence filter.
  EXPECT_EQ(refine::coherent_edges(edges, options).size(), 16u);
}

TEST(LidarFeaturesTest, TheTopOfABoxGivesHorizontalEdges) {
  // Rings 0-2 pass over a box (wall at 20 m), rings 3-7 hit it at 6 m.
  const auto scan = make_range_scan(
      8, [](int k, double) { return k < 3 ? 20.0 : 6.0; }, [](int, double) { return 0.3; });
  const auto edges = refine::find_depth_edges(scan, refine::LidarFeatureOptions{});
  ASSERT_FALSE(edges.empty());
  for (const auto& e : edges) {
    EXPECT_EQ(e.orientation, refine::EdgeOrientation::kHorizontal);
    EXPECT_NEAR(e.point.norm(), 6.0, 1e-3);
    const double el = std::atan2(e.point.z(), std::hypot(e.point.x(), e.point.y())) / kDegToRad;
    EXPECT_NEAR(el, 2.0 - 0.4 * 2.5, 1e-3);  // between ring 2 and ring 3
    EXPECT_FALSE(e.near_is_first);           // the near return is the lower ring's: a top
  }
}

TEST(LidarFeaturesTest, TheBottomOfAnOverhangHasItsNearReturnFirst) {
  // Rings 0-2 hit an overhang at 6 m, rings 3-7 pass under it to a wall at 20 m.
  const auto scan = make_range_scan(
      8, [](int k, double) { return k < 3 ? 6.0 : 20.0; }, [](int, double) { return 0.3; });
  const auto edges = refine::find_depth_edges(scan, refine::LidarFeatureOptions{});
  ASSERT_FALSE(edges.empty());
  for (const auto& e : edges) {
    EXPECT_EQ(e.orientation, refine::EdgeOrientation::kHorizontal);
    EXPECT_NEAR(e.point.norm(), 6.0, 1e-3);
    EXPECT_TRUE(e.near_is_first);  // the upper ring's return is the near one
  }
}

TEST(LidarFeaturesTest, AGrazingSurfaceIsNoEdge) {
  // A surface whose range grows steadily along the ring, 1.5 m per step: each step is a big
  // jump, but so are the steps beyond it.
  const auto scan = make_range_scan(
      3, [](int, double az) { return 10.0 + 7.5 * (az + 30.0); }, [](int, double) { return 0.3; });
  refine::LidarFeatureOptions options;
  options.vertical_edges = false;
  EXPECT_TRUE(refine::find_depth_edges(scan, options).empty());
  options.jump_contrast = 0.0;  // without the test the steps near the start pass as edges
  EXPECT_FALSE(refine::find_depth_edges(scan, options).empty());
}

TEST(LidarFeaturesTest, RingsThatCrossNearTheSensorGiveNoEdgeOnTheRoad) {
  // Lasers at different heights: ring 2 aims 0.4 deg above ring 3 but sits 0.12 m lower, so it
  // is seen above ring 3 on a wall 60 m away (its global order) and below it on the road 8 m
  // away. Azimuths below 0 see the wall, the others a flat road 1.2 m below the sensor.
  const double angle_deg[6] = {-6.0, -7.2, -8.4, -8.8, -10.0, -11.2};
  const double height_m[6] = {0.0, 0.0, -0.06, 0.06, 0.0, 0.0};
  std::vector<float> rows;
  for (int k = 0; k < 6; ++k) {
    const double el = angle_deg[k] * kDegToRad;
    for (int step = 0; step <= 300; ++step) {
      const double az = (-30.0 + 0.2 * step) * kDegToRad;
      const Eigen::Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                std::sin(el));
      const Eigen::Vector3d source(0.0, 0.0, height_m[k]);
      const double t = az < 0.0 ? 60.0 / std::cos(el) : (-1.2 - height_m[k]) / dir.z();
      const Eigen::Vector3d p = source + t * dir;
      rows.insert(rows.end(), {static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z()), 0.3F});
    }
  }
  const auto scan = refine::make_scan(rows.data(), static_cast<int64_t>(rows.size() / 4), 0.5);
  ASSERT_EQ(scan.num_rings(), 6);
  auto road_edges = [&](const refine::LidarFeatureOptions& options) {
    // Pairs across rings up to 1 deg apart, as on a dense sensor: the 1.2 deg pairs stay apart
    // (their range steps would otherwise mark the road as a grazing surface).
    refine::SensorGaps gaps = refine::sensor_gaps(scan, options);
    gaps.across_rings_rad = 1.0 * kDegToRad;
    gaps.pairs_across_rings = true;
    int n = 0;
    for (const auto& e : refine::find_depth_edges(scan, options, gaps)) {
      if (e.orientation == refine::EdgeOrientation::kHorizontal && azimuth_deg(e.point) > 0.5) ++n;
    }
    return n;
  };
  refine::LidarFeatureOptions options;
  EXPECT_EQ(road_edges(options), 0);
  options.require_local_order = false;  // the crossing pair's range step passes as an edge
  EXPECT_GT(road_edges(options), 100);
}

TEST(LidarFeaturesTest, ALaneMarkingGivesReflectanceEdges) {
  // A bright stripe over azimuths [-0.8, 0.8] deg on a flat wall at 8 m.
  const auto scan = make_range_scan(
      4, [](int, double) { return 8.0; },
      [](int, double az) { return std::fabs(az) < 0.9 ? 0.8 : 0.1; });
  const auto edges = refine::find_depth_edges(scan, refine::LidarFeatureOptions{});
  ASSERT_EQ(edges.size(), 8u);
  for (const auto& e : edges) {
    EXPECT_TRUE(e.reflectance);
    EXPECT_NEAR(std::fabs(azimuth_deg(e.point)), 0.9, 1e-3);
    EXPECT_NEAR(e.weight, refine::LidarFeatureOptions{}.reflectance_weight, 1e-6);
  }
}

TEST(LidarFeaturesTest, IsolatedSamplesFailTheCoherenceFilter) {
  // One leaf at 4 m, two returns wide, in one ring only.
  const auto scan = make_range_scan(
      6, [](int k, double az) { return k == 2 && az > 2.9 && az < 3.3 ? 4.0 : 15.0; },
      [](int, double) { return 0.3; });
  refine::LidarFeatureOptions options;
  const auto edges = refine::find_depth_edges(scan, options);
  ASSERT_FALSE(edges.empty());
  EXPECT_TRUE(refine::coherent_edges(edges, options).empty());
}

TEST(LidarFeaturesTest, OnlyReturnsThatCanBeInViewAreKept) {
  // Two poles at 5 m, left (azimuth > 0) and right, before a wall at 12 m; only the left is in
  // view.
  const auto scan = make_range_scan(
      8, [](int, double az) { return std::fabs(az) > 4.1 && std::fabs(az) < 6.1 ? 5.0 : 12.0; },
      [](int, double) { return 0.3; });
  std::vector<uint8_t> in_view(scan.points.size());
  for (size_t i = 0; i < in_view.size(); ++i) in_view[i] = azimuth_deg(scan.points[i]) > 0.1;
  const auto f = refine::extract_lidar_features(scan, in_view, refine::LidarFeatureOptions{});
  ASSERT_EQ(f.edges.size(), 16u);
  for (const auto& e : f.edges) EXPECT_GT(azimuth_deg(e.point), 0.0);
  ASSERT_EQ(f.points.size(), f.intensity.size());
  EXPECT_EQ(f.points.size(), 8u * 150u);  // azimuths 0.2 .. 30 deg of eight rings
  for (const auto& p : f.points) EXPECT_GT(azimuth_deg(p), 0.0);
}

TEST(LidarFeaturesTest, ReflectanceRanksAreUniformWithSharedTies) {
  const auto ranks = refine::reflectance_ranks({0.5F, 0.1F, 0.1F, 0.9F, 0.3F});
  EXPECT_FLOAT_EQ(ranks[3], 1.0F);
  EXPECT_FLOAT_EQ(ranks[1], ranks[2]);
  EXPECT_FLOAT_EQ(ranks[1], 0.125F);  // ranks 0 and 1 of 4 share 0.5 / 4
  EXPECT_FLOAT_EQ(ranks[4], 0.5F);
}

}  // namespace
}  // namespace calibformer
