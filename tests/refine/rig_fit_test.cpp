// The joint fit of cameras with known relative poses (refine/rig_fit.h): the pair constraint
// holds exactly, the fit weights the cameras by their sigmas, it is closer to the truth than
// each camera's own estimate, and estimates that disagree with the pairs are called
// inconsistent.
#include "calibformer/refine/rig_fit.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/refine/update.h"

namespace calibformer::refine {
namespace {

using geometry::Pose;

Pose pose(double tx, double ty, double tz, double rx, double ry, double rz) {
  Vector6d xi;
  xi << tx, ty, tz, rx, ry, rz;
  return apply_update(xi, Pose::Identity());
}

/// A front camera, a left one turned 90 deg and a stereo partner 0.54 m to the right, each
/// with its true T_cam_lidar; pairs front -> left and front -> right.
struct Rig {
  std::vector<Pose> truth;
  std::vector<RigFitPair> pairs;
};

Rig three_cameras() {
  Rig rig;
  const Pose T_front_lidar = pose(0.06, -0.08, -0.27, -1.2, 0.01, 1.58);
  const Pose T_left_front = pose(0.3, 0.0, -0.5, 0.0, -M_PI / 2, 0.0);
  const Pose T_right_front = pose(-0.54, 0.0, 0.0, 0.0, 0.02, 0.0);
  rig.truth = {T_front_lidar, T_left_front * T_front_lidar, T_right_front * T_front_lidar};
  rig.pairs = {{0, 1, T_left_front}, {0, 2, T_right_front}};
  return rig;
}

/// A camera whose estimate deviates from `truth` by a draw of its sigmas (0.5 cm, 0.03 deg).
RigFitCamera noisy(const Pose& truth, std::mt19937* rng, double scale = 1.0) {
  RigFitCamera c;
  c.sigma_translation_m = Eigen::Vector3d::Constant(0.005 * scale);
  c.sigma_rotation_rad = Eigen::Vector3d::Constant(0.03 * M_PI / 180.0 * scale);
  std::normal_distribution<double> n(0.0, 1.0);
  Vector6d e;
  for (int i = 0; i < 6; ++i) {
    e[i] = n(*rng) * (i < 3 ? c.sigma_translation_m[i] : c.sigma_rotation_rad[i - 3]);
  }
  c.T_cam_lidar = apply_update(e, truth);
  c.usable = true;
  return c;
}

/// Noisy estimates of every camera of `rig`, camera 1's moved 5 cm (10 sigma) along x.
std::vector<RigFitCamera> camera_one_off(const Rig& rig) {
  std::mt19937 rng(3);
  std::vector<RigFitCamera> cams;
  for (const Pose& t : rig.truth) cams.push_back(noisy(t, &rng));
  cams[1].T_cam_lidar = pose(0.05, 0, 0, 0, 0, 0) * cams[1].T_cam_lidar;
  return cams;
}

double translation_error(const Pose& a, const Pose& b) {
  return (a * b.inverse()).translation().norm();
}

TEST(RigFitTest, TheFittedCamerasSatisfyEveryPairExactly) {
  const Rig rig = three_cameras();
  std::mt19937 rng(1);
  std::vector<RigFitCamera> cams;
  for (const Pose& t : rig.truth) cams.push_back(noisy(t, &rng));
  const auto fit = fit_rig(cams, rig.pairs);
  ASSERT_EQ(fit.size(), 3U);
  for (const auto& r : fit) {
    EXPECT_TRUE(r.fitted);
    EXPECT_EQ(r.group, 0U);
    EXPECT_EQ(r.group_usable, 3);
  }
  for (const auto& p : rig.pairs) {
    const Pose implied = fit[p.to].T_cam_lidar * fit[p.from].T_cam_lidar.inverse();
    EXPECT_LT((implied.matrix() - p.T_to_from.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(RigFitTest, TheFitWeightsEachCameraByItsSigma) {
  // Two cameras with the same axes, 10 cm apart: camera 0 says x + 1 cm (sigma 1 cm), camera 1
  // says x - 2 cm (sigma 2 cm). The weighted mean is (1 / 1 - 2 / 4) / (1 / 1 + 1 / 4) = 0.4 cm.
  const Pose truth = pose(0.1, 0.2, 0.3, 0.0, 0.0, 0.0);
  const Pose T_1_0 = pose(-0.1, 0.0, 0.0, 0.0, 0.0, 0.0);
  std::vector<RigFitCamera> cams(2);
  cams[0].T_cam_lidar = pose(0.01, 0, 0, 0, 0, 0) * truth;
  cams[1].T_cam_lidar = pose(-0.02, 0, 0, 0, 0, 0) * T_1_0 * truth;
  for (auto& c : cams) {
    c.usable = true;
    c.sigma_rotation_rad = Eigen::Vector3d::Constant(1e-3);
  }
  cams[0].sigma_translation_m = Eigen::Vector3d::Constant(0.01);
  cams[1].sigma_translation_m = Eigen::Vector3d::Constant(0.02);
  const auto fit = fit_rig(cams, {{0, 1, T_1_0}});
  EXPECT_NEAR((fit[0].T_cam_lidar.translation() - truth.translation()).x(), 0.004, 1e-12);
  // The fused sigma: 1 / sqrt(1 / 1 + 1 / 4) cm.
  EXPECT_NEAR(fit[0].sigma_translation_m.x(), 0.01 / std::sqrt(1.25), 1e-12);
  // chi2 = (1 - 0.4)^2 / 1 + (-2 - 0.4)^2 / 4 = 1.8.
  EXPECT_NEAR(fit[0].chi2, 1.8, 1e-9);
  EXPECT_TRUE(fit[0].consistent);
}

TEST(RigFitTest, OverManyDrawsTheFitIsCloserToTheTruthAndItsChiSquareIsCalibrated) {
  const Rig rig = three_cameras();
  std::mt19937 rng(7);
  double own = 0.0, fitted = 0.0, chi2 = 0.0;
  int consistent = 0;
  const int trials = 400;
  for (int t = 0; t < trials; ++t) {
    std::vector<RigFitCamera> cams;
    for (const Pose& p : rig.truth) cams.push_back(noisy(p, &rng));
    const auto fit = fit_rig(cams, rig.pairs);
    for (size_t c = 0; c < cams.size(); ++c) {
      own += std::pow(translation_error(cams[c].T_cam_lidar, rig.truth[c]), 2);
      fitted += std::pow(translation_error(fit[c].T_cam_lidar, rig.truth[c]), 2);
    }
    chi2 += fit[0].chi2;
    consistent += fit[0].consistent;
  }
  EXPECT_LT(fitted, 0.6 * own);                  // three cameras: about 1/3 when unrotated
  EXPECT_NEAR(chi2 / trials, 12.0, 12.0 * 0.1);  // 6 (n - 1) degrees of freedom
  EXPECT_GE(consistent, trials * 97 / 100);      // the 0.99 quantile
}

TEST(RigFitTest, TwoCamerasThatDisagreeBeyondTheirSigmasAreInconsistent) {
  Rig rig = three_cameras();
  rig.truth.pop_back();
  rig.pairs.pop_back();
  const std::vector<RigFitCamera> cams = camera_one_off(rig);
  const auto fit = fit_rig(cams, rig.pairs);
  EXPECT_TRUE(fit[0].fitted);
  EXPECT_FALSE(fit[0].consistent);
  EXPECT_GT(fit[0].chi2, fit[0].chi2_limit);
  EXPECT_FALSE(fit[0].outlier || fit[1].outlier);  // two cannot tell which one is wrong
}

TEST(RigFitTest, OfThreeCamerasTheOneThatDisagreesIsLeftOutAndTakesThePoseOfTheOthers) {
  const Rig rig = three_cameras();
  const std::vector<RigFitCamera> cams = camera_one_off(rig);
  const auto fit = fit_rig(cams, rig.pairs);
  EXPECT_TRUE(fit[0].consistent);
  EXPECT_LE(fit[0].chi2, fit[0].chi2_limit);
  EXPECT_FALSE(fit[0].outlier);
  EXPECT_TRUE(fit[1].outlier);
  EXPECT_FALSE(fit[2].outlier);
  // Camera 1 is put back within a few sigma of its truth by the other two.
  EXPECT_LT(translation_error(fit[1].T_cam_lidar, rig.truth[1]), 0.015);
  EXPECT_GT(translation_error(cams[1].T_cam_lidar, rig.truth[1]), 0.04);
}

TEST(RigFitTest, AnUnusableCameraTakesThePoseItsPairsImplyAndALoneCameraIsNotFitted) {
  Rig rig = three_cameras();
  std::mt19937 rng(5);
  std::vector<RigFitCamera> cams;
  for (const Pose& t : rig.truth) cams.push_back(noisy(t, &rng));
  cams[2].usable = false;
  cams.push_back(noisy(rig.truth[0], &rng));  // camera 3: no pair
  const auto fit = fit_rig(cams, rig.pairs);
  EXPECT_EQ(fit[0].group_usable, 2);
  EXPECT_TRUE(fit[2].fitted);
  const Pose implied = fit[2].T_cam_lidar * fit[0].T_cam_lidar.inverse();
  EXPECT_LT((implied.matrix() - rig.pairs[1].T_to_from.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_FALSE(fit[3].fitted);
  EXPECT_EQ(fit[3].group, 3U);
  EXPECT_EQ(fit[3].group_usable, 1);
}

TEST(RigFitTest, ChiSquareQuantilesMatchTheTables) {
  EXPECT_NEAR(chi_square_quantile(0.99, 6), 16.812, 16.812 * 0.01);
  EXPECT_NEAR(chi_square_quantile(0.99, 12), 26.217, 26.217 * 0.01);
  EXPECT_NEAR(chi_square_quantile(0.95, 30), 43.773, 43.773 * 0.01);
}

TEST(RigFitTest, APairNamingAMissingCameraIsRefused) {
  std::vector<RigFitCamera> cams(2);
  EXPECT_THROW(fit_rig(cams, {{0, 2, Pose::Identity()}}), InvalidArgument);
  RigFitOptions bad;
  bad.consistency_quantile = 1.0;
  EXPECT_THROW(fit_rig(cams, {}, bad), ConfigError);
}

}  // namespace
}  // namespace calibformer::refine
