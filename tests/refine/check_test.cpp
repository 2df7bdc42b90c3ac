// The verdict of `calibformer check` from a refinement started at the calibration.
#include "calibformer/refine/check.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/units.h"
#include "calibformer/geometry/pose.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;

/// A determined refinement that moved the start by t [m] along x and r [rad] about y.
refine::RefineResult moved_by(double t, double r, double sigma_deg = 0.03, double sigma_cm = 0.5) {
  refine::RefineResult res;
  res.T_start = geometry::Pose::Identity();
  res.T_refined = geometry::Pose::Identity();
  res.T_refined.linear() = geometry::rotation_from_euler(Eigen::Vector3d(0, r, 0));
  res.T_refined.translation() = Eigen::Vector3d(t, 0, 0);
  res.score_before.value = 0.17;
  res.score_refined.value = 0.19;
  res.sigma_rotation_rad = Eigen::Vector3d::Constant(sigma_deg * kDegToRad);
  res.sigma_translation_m = Eigen::Vector3d::Constant(sigma_cm / 100.0);
  return res;
}

TEST(CheckTest, ASmallDeviationIsOk) {
  const auto c = refine::assess_check(moved_by(0.02, 0.2 * kDegToRad), true, {});
  EXPECT_EQ(c.verdict, refine::Verdict::kOk) << c.reason;
  EXPECT_NEAR(c.deviation_t_m.x(), 0.02, 1e-12);
  EXPECT_NEAR(c.deviation_r_rad.y(), 0.2 * kDegToRad, 1e-12);
  EXPECT_NEAR(c.score_margin, 0.02, 1e-12);
  EXPECT_EQ(refine::exit_code(c.verdict), 0);
}

TEST(CheckTest, ARotationOrTranslationBeyondItsThresholdIsADrift) {
  const auto r = refine::assess_check(moved_by(0.0, 0.5 * kDegToRad), true, {});
  EXPECT_EQ(r.verdict, refine::Verdict::kDrifted);
  EXPECT_THAT(r.reason, HasSubstr("0.5 deg from the calibration"));
  EXPECT_EQ(refine::exit_code(r.verdict), 3);
  EXPECT_EQ(refine::assess_check(moved_by(0.05, 0.0), true, {}).verdict, refine::Verdict::kDrifted);
  // A held translation is not judged.
  EXPECT_EQ(refine::assess_check(moved_by(0.05, 0.0), false, {}).verdict, refine::Verdict::kOk);
}

TEST(CheckTest, CoarseEvidenceOrAnUndeterminedPoseIsUndetermined) {
  const auto coarse = refine::assess_check(moved_by(0.0, 0.5 * kDegToRad, 0.3), true, {});
  EXPECT_EQ(coarse.verdict, refine::Verdict::kUndetermined);
  EXPECT_THAT(coarse.reason, HasSubstr("cannot tell a drift"));
  EXPECT_EQ(refine::exit_code(coarse.verdict), 4);
  auto res = moved_by(0.0, 0.5 * kDegToRad);
  res.determinacy.determined = false;
  res.determinacy.reason = "too few LiDAR edge samples";
  const auto und = refine::assess_check(res, true, {});
  EXPECT_EQ(und.verdict, refine::Verdict::kUndetermined);
  EXPECT_THAT(und.reason, HasSubstr("too few LiDAR edge samples"));
}

TEST(CheckTest, APartThatCanTellADriftCallsItWhateverTheOtherCouldTell) {
  // The rotation, determined to 0.03 deg, moved 0.5 deg: a drift, though the translation's
  // sigma (3 cm) could not tell a 4 cm one.
  const auto rotation = refine::assess_check(moved_by(0.0, 0.5 * kDegToRad, 0.03, 3.0), true, {});
  EXPECT_EQ(rotation.verdict, refine::Verdict::kDrifted) << rotation.reason;
  // The translation, determined to 0.5 cm, moved 10 cm: a drift, though the rotation's sigma
  // (0.3 deg) could not tell a 0.35 deg one.
  const auto translation = refine::assess_check(moved_by(0.1, 0.0, 0.3, 0.5), true, {});
  EXPECT_EQ(translation.verdict, refine::Verdict::kDrifted) << translation.reason;
  // No drift seen, and the translation too coarse to rule one out: undetermined, and why.
  const auto unsure = refine::assess_check(moved_by(0.0, 0.1 * kDegToRad, 0.03, 3.0), true, {});
  EXPECT_EQ(unsure.verdict, refine::Verdict::kUndetermined);
  EXPECT_THAT(unsure.reason, HasSubstr("the translation's 1-sigma reaches 3"));
  // A coarse translation that was not refined (held) does not count.
  const auto held = refine::assess_check(moved_by(0.0, 0.1 * kDegToRad, 0.03, 3.0), false, {});
  EXPECT_EQ(held.verdict, refine::Verdict::kOk) << held.reason;
}

TEST(CheckTest, ARigIsAsBadAsItsWorstCamera) {
  using refine::Verdict;
  EXPECT_EQ(refine::rig_verdict({Verdict::kOk, Verdict::kOk}), Verdict::kOk);
  EXPECT_EQ(refine::rig_verdict({Verdict::kOk, Verdict::kUndetermined}), Verdict::kUndetermined);
  // A drift seen on one camera is a drift, whatever the others could tell.
  EXPECT_EQ(refine::rig_verdict({Verdict::kUndetermined, Verdict::kDrifted, Verdict::kOk}),
            Verdict::kDrifted);
  EXPECT_EQ(refine::rig_verdict({}), Verdict::kUndetermined);  // no camera to judge by
}

TEST(CheckTest, AKeptStartIsOk) {
  auto res = moved_by(0.1, 1.0 * kDegToRad);
  res.kept_start = true;
  const auto c = refine::assess_check(res, true, {});
  EXPECT_EQ(c.verdict, refine::Verdict::kOk);
  EXPECT_EQ(c.deviation_t_norm_m, 0.0);
}

}  // namespace
}  // namespace calibformer
