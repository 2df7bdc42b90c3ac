// Rings of any spinning LiDAR in any point order: from the file order, a ring channel or the
// elevations, on scans of each simulated sensor's beam layout.
#include "calibformer/refine/scan.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calibformer/core/units.h"
#include "calibformer/refine/lidar_features.h"
#include "calibformer/synth/lidar_sim.h"
#include "calibformer/synth/synth_config.h"

namespace calibformer {
namespace {

/// A scan of `sensor`'s beam layout inside a cylinder wall 15 m away with a pole 6 m away at
/// azimuths [10, 12] deg: ring by ring from the top beam, each clockwise from behind (KITTI's
/// order), every `column_step`-th column. ring_of receives each point's beam.
io::PointCloud sensor_scan(const std::string& sensor, int column_step = 4) {
  const synth::LidarConfig cfg = synth::lidar_preset(sensor);
  const std::vector<double> elevations = synth::lidar_elevations(cfg);
  io::PointCloud cloud;
  for (size_t b = 0; b < elevations.size(); ++b) {
    const double el = elevations[b];
    for (int64_t j = 0; j < cfg.columns; j += column_step) {
      const double az =
          M_PI - 2.0 * M_PI * (static_cast<double>(j) + 0.5) / static_cast<double>(cfg.columns);
      const double az_deg = az / kDegToRad;
      const double r = (az_deg > 10.0 && az_deg < 12.0 ? 6.0 : 15.0) / std::cos(el);
      cloud.rows.insert(cloud.rows.end(), {static_cast<float>(r * std::cos(el) * std::cos(az)),
                                           static_cast<float>(r * std::cos(el) * std::sin(az)),
                                           static_cast<float>(r * std::sin(el)), 0.4F});
      cloud.ring.push_back(static_cast<int32_t>(b));
    }
  }
  return cloud;
}

/// The cloud's points in `order` (a permutation of its rows).
io::PointCloud reordered(const io::PointCloud& cloud,
                         const std::vector<size_t>& order,
                         bool keep_ring) {
  io::PointCloud out;
  for (const size_t i : order) {
    out.rows.insert(out.rows.end(), cloud.rows.begin() + static_cast<std::ptrdiff_t>(4 * i),
                    cloud.rows.begin() + static_cast<std::ptrdiff_t>(4 * i + 4));
    if (keep_ring) out.ring.push_back(cloud.ring[i]);
  }
  return out;
}

std::vector<size_t> shuffled_order(size_t n) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::mt19937 rng(7);
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

/// Firing order: by azimuth column, the beams of one column together.
std::vector<size_t> azimuth_order(const io::PointCloud& cloud) {
  std::vector<size_t> order(static_cast<size_t>(cloud.size()));
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::vector<double> phase(order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    phase[i] = M_PI - std::atan2(cloud.rows[4 * i + 1], cloud.rows[4 * i]);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return std::round(phase[a] * 1e5) < std::round(phase[b] * 1e5);
  });
  return order;
}

class SensorRingsTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SensorRingsTest, RingOrderIsReadFromTheFileOrder) {
  io::PointCloud cloud = sensor_scan(GetParam());
  cloud.ring.clear();
  const refine::Scan scan = refine::make_scan(cloud, 0.5);
  EXPECT_EQ(scan.ring_source, refine::RingSource::kFileOrder);
  EXPECT_EQ(scan.num_rings(), synth::lidar_preset(GetParam()).beams);
}

TEST_P(SensorRingsTest, AnyPointOrderGivesTheSameScan) {
  const io::PointCloud ring_order = sensor_scan(GetParam());
  io::PointCloud plain = ring_order;
  plain.ring.clear();
  const refine::Scan reference = refine::make_scan(plain, 0.5);
  const auto shuffled = shuffled_order(static_cast<size_t>(ring_order.size()));
  const auto by_azimuth = azimuth_order(ring_order);
  struct Case {
    const char* name;
    io::PointCloud cloud;
    refine::RingSource source;
  };
  const Case cases[] = {
      {"shuffled, ring field", reordered(ring_order, shuffled, true),
       refine::RingSource::kRingField},
      {"shuffled, no ring field", reordered(ring_order, shuffled, false),
       refine::RingSource::kElevation},
      {"azimuth order, no ring field", reordered(ring_order, by_azimuth, false),
       refine::RingSource::kElevation},
  };
  const refine::LidarFeatureOptions options;
  const auto reference_edges = refine::find_depth_edges(reference, options);
  ASSERT_FALSE(reference_edges.empty());
  for (const Case& c : cases) {
    const refine::Scan scan = refine::make_scan(c.cloud, 0.5);
    EXPECT_EQ(scan.ring_source, c.source) << c.name;
    EXPECT_EQ(scan.ring_begin, reference.ring_begin) << c.name;
    EXPECT_TRUE(scan.points == reference.points) << c.name;
    EXPECT_EQ(refine::find_depth_edges(scan, options).size(), reference_edges.size()) << c.name;
  }
}

TEST_P(SensorRingsTest, TheRingSpacingIsMeasured) {
  const synth::LidarConfig cfg = synth::lidar_preset(GetParam());
  const auto e = synth::lidar_elevations(cfg);
  std::vector<double> steps;
  for (size_t k = 1; k < e.size(); ++k) steps.push_back(e[k - 1] - e[k]);
  std::sort(steps.begin(), steps.end());
  const double median = steps[steps.size() / 2];
  const refine::Scan scan = refine::make_scan(sensor_scan(GetParam()), 0.5);
  EXPECT_NEAR(refine::ring_spacing_rad(scan), median, 0.01 * kDegToRad);
}

INSTANTIATE_TEST_SUITE_P(Sensors,
                         SensorRingsTest,
                         ::testing::Values("vlp16", "hdl32", "hdl64", "os128"));

TEST(ScanTest, ElevationsOfAVlp16AreItsSixteenLasers) {
  io::PointCloud cloud = sensor_scan("vlp16");
  cloud.ring.clear();
  std::vector<Eigen::Vector3f> points;
  for (int64_t i = 0; i < cloud.size(); ++i) {
    points.emplace_back(cloud.rows[4 * i], cloud.rows[4 * i + 1], cloud.rows[4 * i + 2]);
  }
  const auto ids = refine::rings_from_elevation(points);
  for (int64_t i = 0; i < cloud.size(); ++i) {
    EXPECT_EQ(ids[static_cast<size_t>(i)], i / (1800 / 4)) << i;  // 450 points a beam, top first
    if (ids[static_cast<size_t>(i)] != i / (1800 / 4)) break;
  }
}

TEST(ScanTest, ASixteenBeamPoleGivesCoherentEdgesOnBothSides) {
  const refine::Scan scan = refine::make_scan(sensor_scan("vlp16", 1), 0.5);
  const refine::LidarFeatureOptions options;
  const refine::SensorGaps gaps = refine::sensor_gaps(scan, options);
  EXPECT_NEAR(gaps.ring_spacing_rad, 2.0 * kDegToRad, 1e-3 * kDegToRad);
  EXPECT_FALSE(gaps.pairs_across_rings);  // 2 deg apart: no pairs across rings
  const auto samples = refine::find_depth_edges(scan, options, gaps);
  ASSERT_EQ(samples.size(), 32u);  // the pole's two sides in each of 16 rings
  for (const auto& e : samples) EXPECT_EQ(e.orientation, refine::EdgeOrientation::kVertical);
  // The chains along the pole's sides are 2 deg apart: the coherence window widens to keep them.
  EXPECT_EQ(refine::coherent_edges(samples, options, gaps.coherence_rad).size(), 32u);
  EXPECT_TRUE(refine::coherent_edges(samples, options).empty());  // the fixed 1.5 deg window
}

TEST(ScanTest, AScanOfFewPointRunsIsNoRingOrder) {
  refine::Scan scan;
  for (int i = 0; i < 400; ++i) {
    const double az = (i % 2 == 0 ? 1.0 : -1.0) * 0.01 * i;  // jumps back and forth
    scan.points.emplace_back(10.0F * std::cos(az), 10.0F * std::sin(az), 0.0F);
    scan.reflectance.push_back(0.5F);
  }
  refine::split_rings(scan);
  EXPECT_FALSE(refine::plausible_rings(scan));
}

}  // namespace
}  // namespace calibformer
