// The determinacy test: evidence, prominence of the peak, and rival optima.
#include "calibformer/refine/determinacy.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "calibformer/core/error.h"
#include "calibformer/refine/refiner.h"

namespace calibformer {
namespace {

using refine::Optimum;
using refine::Vector6d;

/// Probe scores centred on `median` with a spread of about `spread`.
std::vector<double> probes_around(double median, double spread) {
  std::vector<double> p;
  for (int k = -16; k <= 16; ++k) p.push_back(median + spread * k / 11.0);
  return p;
}

TEST(DeterminacyTest, AProminentUniquePeakIsDetermined) {
  const refine::DeterminacyOptions options;
  const Vector6d xi = Vector6d::Zero();
  const std::vector<Optimum> optima = {{Vector6d::Constant(0.001), 0.29},  // the same optimum
                                       {Vector6d::Constant(0.2), 0.15}};   // a far, low one
  const auto d =
      refine::assess_determinacy(xi, 0.3, 500, true, probes_around(0.1, 0.02), optima, options);
  EXPECT_TRUE(d.determined) << d.reason;
  EXPECT_GT(d.prominence, 5.0);
  EXPECT_NEAR(d.rival_score, 0.15, 1e-12);
}

TEST(DeterminacyTest, AFlatScoreIsNotDetermined) {
  refine::DeterminacyOptions options;
  const auto d = refine::assess_determinacy(Vector6d::Zero(), 0.101, 500, true,
                                            probes_around(0.1, 0.02), {}, options);
  EXPECT_FALSE(d.determined);
  EXPECT_THAT(d.reason, ::testing::HasSubstr("peak is low"));
  // High above the probes' median, but within their spread.
  options.min_relative_height = 0.0;
  const auto wide = refine::assess_determinacy(Vector6d::Zero(), 0.2, 500, true,
                                               probes_around(0.1, 0.2), {}, options);
  EXPECT_FALSE(wide.determined);
  EXPECT_THAT(wide.reason, ::testing::HasSubstr("does not stand out"));
}

TEST(DeterminacyTest, ALowLocalMaximumIsNotDetermined) {
  // A far start's local maximum: 40 % above the probes, well outside their spread.
  const auto d =
      refine::assess_determinacy(Vector6d::Zero(), 0.14, 5000, true, probes_around(0.1, 0.005), {},
                                 refine::DeterminacyOptions{});
  EXPECT_FALSE(d.determined);
  EXPECT_NEAR(d.relative_height, 0.4, 1e-9);
}

TEST(DeterminacyTest, AFarRivalThatScoresAlikeLeavesThePoseUndetermined) {
  Vector6d far = Vector6d::Zero();
  far[4] = 2.0 * M_PI / 180.0;  // 2 deg away
  refine::DeterminacyOptions options;
  EXPECT_TRUE(refine::assess_determinacy(Vector6d::Zero(), 0.3, 500, true, probes_around(0.1, 0.02),
                                         {{far, 0.29}}, options)
                  .determined);  // off by default
  options.rival_share = 0.25;
  const auto d = refine::assess_determinacy(Vector6d::Zero(), 0.3, 500, true,
                                            probes_around(0.1, 0.02), {{far, 0.29}}, options);
  EXPECT_FALSE(d.determined);
  EXPECT_THAT(d.reason, ::testing::HasSubstr("another optimum"));
  EXPECT_NEAR(d.rival_distance_deg, 2.0, 1e-9);
}

TEST(DeterminacyTest, TooFewEdgeSamplesAreNoEvidence) {
  const auto d = refine::assess_determinacy(
      Vector6d::Zero(), 0.3, 20, true, probes_around(0.1, 0.02), {}, refine::DeterminacyOptions{});
  EXPECT_FALSE(d.determined);
  EXPECT_THAT(d.reason, ::testing::HasSubstr("too few LiDAR edge samples"));
  // NID alone needs no edge samples.
  EXPECT_TRUE(refine::assess_determinacy(Vector6d::Zero(), 0.3, 0, false, probes_around(0.1, 0.02),
                                         {}, refine::DeterminacyOptions{})
                  .determined);
}

TEST(DeterminacyTest, ProbesAreSeededAndWithinTheBounds) {
  Vector6d bounds;
  bounds << 0.3, 0.3, 0.3, 0.05, 0.05, 0.05;
  std::vector<Vector6d> seen;
  const auto score_of = [&](const Vector6d& xi) {
    seen.push_back(xi);
    return xi.norm();
  };
  const auto a = refine::probe_scores(Vector6d::Zero(), bounds, 16, score_of);
  ASSERT_EQ(seen.size(), 16u);
  for (const auto& xi : seen) EXPECT_TRUE((xi.cwiseAbs().array() <= bounds.array()).all());
  EXPECT_EQ(refine::probe_scores(Vector6d::Zero(), bounds, 16, score_of), a);
}

TEST(DeterminacyTest, AFlatFeaturelessSceneIsNotDetermined) {
  // A flat wall 10 m ahead, of one reflectance, seen by a camera whose image is noise on grey:
  // no edge anywhere, and nothing the NID can lock on to.
  refine::Scan scan;
  for (int k = 0; k < 16; ++k) {
    for (int j = 0; j < 400; ++j) {
      const double az = (-20.0 + 0.1 * j) * M_PI / 180.0, el = (-8.0 + k) * M_PI / 180.0;
      const double r = 10.0 / (std::cos(az) * std::cos(el));
      scan.points.emplace_back(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az),
                               r * std::sin(el));
      scan.reflectance.push_back(0.5F);
    }
  }
  refine::split_rings(scan);
  cv::Mat rgb(376, 1241, CV_8UC3);
  cv::randn(rgb, cv::Scalar::all(128), cv::Scalar::all(2));
  Eigen::Matrix3d K;
  K << 720, 0, 620, 0, 720, 188, 0, 0, 1;
  refine::RefineFrame frame;
  frame.name = "flat";
  frame.camera = camera::Camera::pinhole(K, rgb.cols, rgb.rows);
  frame.image = refine::compute_image_features(rgb, refine::ImageFeatureOptions{});
  frame.lidar = refine::extract_lidar_features(scan, {}, refine::LidarFeatureOptions{});
  ASSERT_TRUE(frame.lidar.edges.empty());
  // LiDAR x forward -> camera z forward.
  geometry::Pose T = geometry::Pose::Identity();
  T.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  refine::SolveOptions options;
  options.threads = 1;
  const auto r = refine::refine_extrinsic({frame}, T, options, refine::VisibilityOptions{});
  EXPECT_FALSE(r.determinacy.determined);
  EXPECT_THAT(r.determinacy.reason, ::testing::HasSubstr("too few LiDAR edge samples"));
  EXPECT_TRUE(r.T_cam_lidar.isApprox(T));  // the start is kept
  EXPECT_FALSE(r.sigma_rotation_rad.allFinite());
}

TEST(DeterminacyTest, ACorrectionWithinTwoSigmaOfTheStartIsNotTaken) {
  const refine::DeterminacyOptions options;  // at least 2 sigma
  const Eigen::Vector3d sigma(0.002, 0.001, 0.004);
  refine::Determinacy near;
  refine::assess_significance(Eigen::Vector3d(0.002, 0.001, 0.0), sigma, options, &near);
  EXPECT_NEAR(near.correction_sigma, std::sqrt(2.0), 1e-12);  // one sigma about x and about y
  EXPECT_FALSE(near.determined);
  EXPECT_THAT(near.reason, ::testing::HasSubstr("cannot tell it from the start"));
  refine::Determinacy far;
  refine::assess_significance(Eigen::Vector3d(0.0, 0.0, 0.01), sigma, options, &far);
  EXPECT_DOUBLE_EQ(far.correction_sigma, 2.5);
  EXPECT_TRUE(far.determined) << far.reason;
  // An undetermined pose keeps its reason; an unknown sigma tests nothing.
  refine::Determinacy flagged;
  flagged.determined = false;
  flagged.reason = "too few LiDAR edge samples";
  refine::assess_significance(Eigen::Vector3d::Zero(), sigma, options, &flagged);
  EXPECT_EQ(flagged.reason, "too few LiDAR edge samples");
  refine::Determinacy unknown;
  refine::assess_significance(Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(NAN), options,
                              &unknown);
  EXPECT_TRUE(unknown.determined);
  EXPECT_TRUE(std::isnan(unknown.correction_sigma));
}

TEST(DeterminacyTest, OptionsNameTheField) {
  refine::DeterminacyOptions o;
  o.probes = 2;
  EXPECT_THAT([&] { o.validate(); },
              ::testing::ThrowsMessage<ConfigError>(::testing::HasSubstr("determinacy.probes")));
  o = refine::DeterminacyOptions{};
  o.min_correction_sigma = -1.0;
  EXPECT_THAT([&] { o.validate(); }, ::testing::ThrowsMessage<ConfigError>(::testing::HasSubstr(
                                         "determinacy.min_correction_sigma = -1")));
}

}  // namespace
}  // namespace calibformer
