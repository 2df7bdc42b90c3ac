// The refinement from several origins (calibrate_extrinsic refines from the network's estimate
// and from the start, and takes the better-scoring result), on a synthetic drive rendered here.
#include <gtest/gtest.h>

#include "calibformer/calibrate/calibrate.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/refine/update.h"

#include "testutil/refine_drive.h"

namespace calibformer {
namespace {

TEST(RefineFromOriginsTest, TheOriginThatRefinesToTheBetterScoreWinsWhateverItsPlace) {
  const auto drive = testutil::synthetic_drive("origins_drive");
  const auto& calib = drive.calib;
  const auto& prepared = drive.prepared;
  ASSERT_EQ(prepared.frames.size(), 8u);

  const geometry::Pose T_gt = calib.T_cam_lidar;
  geometry::PerturbationRange range;
  range.max_translation_m = 0.05;
  range.max_rotation_rad = 0.5 * M_PI / 180.0;
  const geometry::Pose near = geometry::sample_perturbation(range, 3, 0) * T_gt;
  // 20 cm and 2 deg off with bounds of 8 cm / 0.8 deg per axis: this origin cannot reach the
  // truth, as a network estimate outside the refinement's basin cannot.
  refine::Vector6d far_off;
  far_off << 0.2, -0.2, 0.2, 0.035, -0.035, 0.035;
  const geometry::Pose far = refine::apply_update(far_off, T_gt);
  calibrate::CalibrateOptions options;
  options.solve.threads = 2;
  options.solve.bound_translation_m = 0.08;
  options.solve.bound_rotation_rad = 0.8 * M_PI / 180.0;
  options.solve.tuning.rounds =
      1;  // one round of the search per origin is enough to tell them apart
  std::vector<std::string> seen;
  const auto r = calibrate::refine_from_origins(
      prepared.frames, {{"refine", far, "fusion 1"}, {"refine from start", near, "start"}}, options,
      [&](const std::string& stage, int64_t, int64_t) {
        if (seen.empty() || seen.back() != stage) seen.push_back(stage);
      });
  ASSERT_EQ(r.runs.size(), 2u);
  ASSERT_EQ(r.results.size(), 2u);
  EXPECT_EQ(r.runs[0].name, "refine");
  EXPECT_EQ(r.runs[1].name, "refine from start");
  EXPECT_EQ(seen, (std::vector<std::string>{"refine", "refine from start"}));
  EXPECT_EQ(r.best, 1u);
  EXPECT_GT(r.runs[1].score.value, r.runs[0].score.value);
  for (size_t i = 0; i < 2; ++i) {
    // An undetermined refinement stands for its origin, unmoved (refine/determinacy.h).
    const refine::RefineResult& res = r.results[i];
    const bool determined = res.determinacy.determined;
    EXPECT_TRUE(r.runs[i].T_estimate.isApprox(determined ? res.T_refined : res.T_start));
    EXPECT_EQ(r.runs[i].score.value, determined ? res.score_refined.value : res.score_before.value);
  }
  EXPECT_TRUE(r.results[1].determinacy.determined) << r.results[1].determinacy.reason;
  const auto won = geometry::pose_error(r.runs[1].T_estimate, T_gt);
  const auto lost = geometry::pose_error(r.runs[0].T_estimate, T_gt);
  EXPECT_LT(won.translation_l2_cm, 1.0);
  EXPECT_LT(won.geodesic_deg, 0.1);
  EXPECT_GT(lost.translation_l2_cm, 10.0);
}

}  // namespace
}  // namespace calibformer
