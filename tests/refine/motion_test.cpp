// Scan motion: de-skewing a simulated moving scan, and the ego-motion of ICP.
#include "calibformer/refine/motion.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace calibformer {
namespace {

constexpr double kPeriod = 0.1;

/// Distance along a unit ray from `o` to the inside of the box |x| <= 30, |y| <= 8, z >= -1.73,
/// z <= 6 (a street canyon with end walls).
double box_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = 1e9;
  const double bounds[3][2] = {{-30.0, 30.0}, {-8.0, 8.0}, {-1.73, 6.0}};
  for (int axis = 0; axis < 3; ++axis) {
    for (const double b : bounds[axis]) {
      if (std::fabs(d[axis]) < 1e-12) continue;
      const double s = (b - o[axis]) / d[axis];
      if (s > 1e-6 && s < best) best = s;
    }
  }
  return best;
}

/// One counter-clockwise sweep of 16 lasers starting at the seam azimuth pi, the sensor moving
/// at `v` (world frame, no rotation) and at `origin` when it faces azimuth 0 (the time stamp).
/// Returns the scan (points in the sensor frame of their own instant) and, per point, the same
/// point in the sensor frame at the time stamp.
refine::Scan moving_scan(const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& v,
                         std::vector<Eigen::Vector3f>* at_stamp) {
  refine::Scan scan;
  const int steps = 1800;
  for (int laser = 0; laser < 16; ++laser) {
    const double el = (2.0 - 1.5 * laser) * M_PI / 180.0;
    for (int k = 0; k < steps; ++k) {
      const double t = kPeriod * k / steps;             // since the sweep start
      const double az = M_PI + 2.0 * M_PI * k / steps;  // counter-clockwise from the back
      const Eigen::Vector3d sensor = origin + v * (t - kPeriod / 2);  // faces az 0 at T/2
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
      const Eigen::Vector3d hit = sensor + box_hit(sensor, d) * d;
      scan.points.push_back((hit - sensor).cast<float>());
      scan.reflectance.push_back(0.5F);
      at_stamp->push_back((hit - origin).cast<float>());
    }
  }
  refine::split_rings(scan);
  return scan;
}

TEST(MotionTest, DeskewRecoversTheScanAtItsTimeStamp) {
  std::vector<Eigen::Vector3f> truth;
  const Eigen::Vector3d v(10.0, 0.5, 0.0);
  refine::Scan scan = moving_scan({0, 0, 0}, v, &truth);
  ASSERT_EQ(scan.num_rings(), 16);
  EXPECT_EQ(scan.direction, 1);
  double raw_max = 0.0;
  for (size_t i = 0; i < truth.size(); ++i)
    raw_max = std::max<double>(raw_max, (scan.points[i] - truth[i]).norm());
  EXPECT_GT(raw_max, 0.4);    // half a period at 10 m/s
  refine::ScanTiming timing;  // seam at pi, stamp at azimuth 0
  timing.rotation = 1;        // this simulated sensor turns counter-clockwise
  EXPECT_NEAR(std::fabs(refine::estimate_seam_azimuth(scan)), M_PI, 1e-3);
  refine::Vector6d velocity = refine::Vector6d::Zero();
  velocity.head<3>() = v;
  refine::deskew_scan(scan, velocity, timing);
  double max_error = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    max_error = std::max<double>(max_error, (scan.points[i] - truth[i]).norm());
  }
  EXPECT_LT(max_error, 0.01);  // one azimuth step of travel is 0.6 mm; float rounding
}

TEST(MotionTest, ReturnTimesFollowTheAzimuthFromTheSeam) {
  refine::Scan scan;
  scan.points = {{1, 0, 0}, {0, 1, 0}, {-1, 1e-3F, 0}, {0, -1, 0}};
  scan.direction = 1;
  scan.ring_begin = {0, 4};
  refine::ScanTiming timing;
  timing.rotation = 1;
  const auto t = refine::return_times(scan, timing);
  EXPECT_NEAR(t[0], 0.0, 1e-9);     // facing forward: the stamp
  EXPECT_NEAR(t[1], 0.025, 1e-9);   // a quarter turn later
  EXPECT_NEAR(t[2], 0.05, 1e-4);    // just before the seam at the back
  EXPECT_NEAR(t[3], -0.025, 1e-9);  // a quarter turn before the stamp
  timing.rotation = -1;             // clockwise: the left is seen before the front
  EXPECT_NEAR(refine::return_times(scan, timing)[1], -0.025, 1e-9);
}

TEST(MotionTest, IcpBetweenConsecutiveMovingScansGivesTheVelocity) {
  const Eigen::Vector3d v(8.0, 0.0, 0.0);
  std::vector<Eigen::Vector3f> unused;
  refine::Scan a = moving_scan({0, 0, 0}, v, &unused);
  refine::Scan b = moving_scan(v * kPeriod, v, &unused);
  refine::IcpOptions options;
  const auto icp =
      refine::icp_point_to_plane(b.points, a.points, geometry::Pose::Identity(), options);
  // b's frame sits 0.8 m ahead of a's; skew is the same in both, so ICP sees the plain motion.
  EXPECT_NEAR(icp.T_target_source.translation().x(), 0.8, 0.02);
  EXPECT_NEAR(icp.T_target_source.translation().y(), 0.0, 0.02);
  const auto velocity = refine::velocity_from_motion(icp.T_target_source, kPeriod);
  EXPECT_NEAR(velocity[0], 8.0, 0.2);
  EXPECT_LT(velocity.tail<3>().norm(), 0.01);
}

TEST(MotionTest, SeamStepIsNoneForARawScanAndOneSweepsTravelForACompensatedOne) {
  // Behind the car the lower lasers see the road, the upper ones the end wall 30 m back.
  std::vector<Eigen::Vector3f> at_stamp;
  const Eigen::Vector3d v(10.0, 0.0, 0.0);
  const refine::Scan raw = moving_scan({0, 0, 0}, v, &at_stamp);
  refine::Scan compensated = raw;
  compensated.points = at_stamp;
  refine::ScanTiming timing;
  timing.rotation = 1;  // this simulated sensor turns counter-clockwise
  // Raw: each ring of the road is a circle about the sensor of its instant (no step); only the
  // wall's rings step (the sensor has moved 1 m away from it), and they are the fewer.
  EXPECT_NEAR(refine::seam_step_m(raw, timing), 0.0, 0.02);
  // Compensated: the road's rings are circles about a sensor that moved 1 m in the sweep.
  EXPECT_NEAR(refine::seam_step_m(compensated, timing), -v.x() * kPeriod, 0.03);
  // De-skewing the raw scan makes it the compensated one, step included.
  refine::Scan deskewed = raw;
  refine::Vector6d velocity = refine::Vector6d::Zero();
  velocity.head<3>() = v;
  refine::deskew_scan(deskewed, velocity, timing);
  EXPECT_NEAR(refine::seam_step_m(deskewed, timing), -v.x() * kPeriod, 0.03);
  // A scan with too few rings there has no figure.
  refine::Scan few = raw;
  few.ring_begin.resize(4);  // 3 rings
  EXPECT_TRUE(std::isnan(refine::seam_step_m(few, timing)));
}

}  // namespace
}  // namespace calibformer
