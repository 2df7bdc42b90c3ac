// The robust fusion of per-frame estimates: outliers, a known spread, degenerate inputs.
#include "calibformer/calibrate/fusion.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/units.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/refine/update.h"

namespace calibformer::calibrate {
namespace {

geometry::Pose truth() {
  return geometry::pose_from_rt(geometry::rotation_from_euler({-1.55, 0.02, -1.57}),
                                {0.06, -0.08, -0.27});
}

/// Per-frame estimates: exp(xi) * truth with xi ~ N(0, sigma) per axis.
std::vector<geometry::Pose> noisy(int n,
                                  const Eigen::Vector3d& sigma_m,
                                  const Eigen::Vector3d& sigma_rad,
                                  uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<geometry::Pose> out;
  for (int i = 0; i < n; ++i) {
    refine::Vector6d xi;
    for (int k = 0; k < 3; ++k) xi[k] = sigma_m[k] * unit(rng);
    for (int k = 0; k < 3; ++k) xi[3 + k] = sigma_rad[k] * unit(rng);
    out.push_back(refine::apply_update(xi, truth()));
  }
  return out;
}

double error_score(const geometry::Pose& T) {
  const auto e = geometry::pose_error(T, truth());
  return e.translation_l2_cm + 10.0 * e.geodesic_deg;
}

TEST(FusionTest, TwentyPercentOutliersFiveDegreesOffStayWithinOnePointTwoTimesTheCleanError) {
  const Eigen::Vector3d sigma_m(0.02, 0.02, 0.02),
      sigma_rad(0.2 * kDegToRad, 0.2 * kDegToRad, 0.2 * kDegToRad);
  double clean_total = 0.0, dirty_total = 0.0, plain_total = 0.0;
  for (uint32_t trial = 0; trial < 20; ++trial) {
    auto frames = noisy(20, sigma_m, sigma_rad, trial);
    const auto clean = fuse_estimates(frames);
    std::mt19937 rng(100 + trial);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < 4; ++i) {  // 4 of 20 frames: 5 deg off about a random axis
      const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
      refine::Vector6d xi;
      xi << 0.0, 0.0, 0.0, 5.0 * kDegToRad * axis;
      frames[static_cast<size_t>(5 * i)] =
          refine::apply_update(xi, frames[static_cast<size_t>(5 * i)]);
    }
    const auto dirty = fuse_estimates(frames);
    EXPECT_EQ(dirty.inliers, 16) << "trial " << trial;
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(dirty.outlier[static_cast<size_t>(5 * i)]);
    clean_total += error_score(clean.T);
    dirty_total += error_score(dirty.T);
    plain_total += error_score(geometry::average_poses(frames));
  }
  EXPECT_LE(dirty_total, 1.2 * clean_total) << "clean " << clean_total << ", dirty " << dirty_total;
  // The outliers matter: a plain mean of the same estimates is pulled far off.
  EXPECT_GT(plain_total, 3.0 * clean_total);
}

TEST(FusionTest, RecoversAKnownSpreadPerAxis) {
  const Eigen::Vector3d sigma_m(0.01, 0.03, 0.05),
      sigma_rad(0.1 * kDegToRad, 0.3 * kDegToRad, 0.5 * kDegToRad);
  const auto r = fuse_estimates(noisy(400, sigma_m, sigma_rad, 7));
  EXPECT_EQ(r.inliers,
            400 - static_cast<int64_t>(std::count(r.outlier.begin(), r.outlier.end(), 1)));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(r.spread_translation_m[k], sigma_m[k], 0.12 * sigma_m[k]) << "axis " << k;
    EXPECT_NEAR(r.spread_rotation_rad[k], sigma_rad[k], 0.12 * sigma_rad[k]) << "axis " << k;
  }
  // The mean is within a few standard errors of the truth.
  const auto e = geometry::pose_error(r.T, truth());
  EXPECT_LT(e.translation_l2_cm, 100.0 * 4.0 * 0.05 / std::sqrt(400.0));
}

TEST(FusionTest, OneEstimateIsItsOwnMeanAndIdenticalOnesHaveNoSpread) {
  const auto one = fuse_estimates({truth()});
  EXPECT_TRUE(one.T.isApprox(truth(), 1e-12));
  EXPECT_EQ(one.inliers, 1);
  const auto same = fuse_estimates(std::vector<geometry::Pose>(5, truth()));
  EXPECT_TRUE(same.T.isApprox(truth(), 1e-12));
  EXPECT_EQ(same.inliers, 5);
  EXPECT_LT(same.spread_translation_m.norm(), 1e-12);
  EXPECT_THROW(fuse_estimates({}), c10::Error);
}

TEST(FusionTest, RejectsBadOptions) {
  FusionOptions o;
  o.huber_k = 0.0;
  EXPECT_THROW(fuse_estimates({truth()}, o), ConfigError);
  o = {};
  o.outlier_threshold = 1.0;  // below Huber's k
  EXPECT_THROW(fuse_estimates({truth()}, o), ConfigError);
}

}  // namespace
}  // namespace calibformer::calibrate
