// Which stage's estimate a user gets: the acceptance rule of calibrate_extrinsic, case by case.
#include <gtest/gtest.h>

#include "calibformer/calibrate/calibrate.h"
#include "calibformer/refine/update.h"

namespace calibformer::calibrate {
namespace {

StageOutcome run_scoring(const std::string& name, double score) {
  StageOutcome s;
  s.name = name;
  s.score.value = score;
  return s;
}

TEST(AcceptStageTest, AHigherScoreIsTaken) {
  const Acceptance a = accept_stage("fusion 1", 0.61, 0.60);
  EXPECT_TRUE(a.taken);
  EXPECT_TRUE(a.reasons.empty());
}

TEST(AcceptStageTest, AnEqualScoreIsTaken) { EXPECT_TRUE(accept_stage("refine", 0.5, 0.5).taken); }

TEST(AcceptStageTest, ALowerScoreIsNotTakenAndSaysWhy) {
  const Acceptance a = accept_stage("fusion 1", 0.41, 0.52);
  EXPECT_FALSE(a.taken);
  ASSERT_EQ(a.reasons.size(), 1u);
  EXPECT_NE(a.reasons[0].find("fusion 1 scores 0.41, worse than 0.52"), std::string::npos)
      << a.reasons[0];
}

TEST(AcceptStageTest, AnUpdateBeyondTheTrainingRangeIsNotTakenWhateverItsScore) {
  config::DataConfig trained;
  trained.max_translation_m = 0.1;
  trained.max_rotation_deg = 1.0;
  const geometry::Pose T_before = geometry::Pose::Identity();
  StageOutcome within = run_scoring("fusion 1", 0.9), beyond = within;
  refine::Vector6d xi;
  xi << 0.14, 0, 0, 0, 0, 1.4 * M_PI / 180.0;  // 1.4 times the range: within the 1.5 margin
  within.T_estimate = refine::apply_update(xi, T_before);
  EXPECT_EQ(beyond_training_range(within, T_before, trained), "");
  xi << 0, -0.16, 0, 0, 0, 0;  // 1.6 times the range on one axis
  beyond.T_estimate = refine::apply_update(xi, T_before);
  const std::string why = beyond_training_range(beyond, T_before, trained);
  ASSERT_FALSE(why.empty());
  EXPECT_NE(why.find("trained for"), std::string::npos) << why;
  const Acceptance a = accept_stage("fusion 1", 0.9, 0.3, why);
  EXPECT_FALSE(a.taken);
  EXPECT_EQ(a.reasons, std::vector<std::string>{why});
}

TEST(AcceptStageTest, ALowerScoreBeyondTheRangeGivesBothReasons) {
  const Acceptance a = accept_stage("fusion 2", 0.2, 0.3, "fusion 2 moves the estimate by ...");
  EXPECT_FALSE(a.taken);
  EXPECT_EQ(a.reasons.size(), 2u);
}

TEST(AcceptRefinementsTest, TheRefinementFromTheStartTakesOverWhenItScoresHigher) {
  const std::vector<StageOutcome> runs = {run_scoring("refine", 0.55),
                                          run_scoring("refine from start", 0.70)};
  EXPECT_EQ(best_refinement(runs), 1u);
  const auto a = accept_refinements(runs, 0.50);
  ASSERT_EQ(a.size(), 2u);
  EXPECT_FALSE(a[0].taken);
  ASSERT_EQ(a[0].reasons.size(), 1u);
  EXPECT_NE(a[0].reasons[0].find("below refine from start's 0.7"), std::string::npos)
      << a[0].reasons[0];
  EXPECT_TRUE(a[1].taken);
}

TEST(AcceptRefinementsTest, OfEqualScoresTheFirstIsTaken) {
  const std::vector<StageOutcome> runs = {run_scoring("refine", 0.6),
                                          run_scoring("refine from start", 0.6)};
  const auto a = accept_refinements(runs, 0.5);
  EXPECT_TRUE(a[0].taken);
  EXPECT_FALSE(a[1].taken);
}

TEST(AcceptRefinementsTest, TheBestRefinementIsStillNotTakenBelowTheCurrentScore) {
  const std::vector<StageOutcome> runs = {run_scoring("refine", 0.40),
                                          run_scoring("refine from start", 0.45)};
  const auto a = accept_refinements(runs, 0.50);
  EXPECT_FALSE(a[0].taken);
  EXPECT_FALSE(a[1].taken);
  EXPECT_NE(a[1].reasons[0].find("worse than 0.5"), std::string::npos) << a[1].reasons[0];
}

TEST(RefinementOutcomeTest, AFailedSolveStandsForItsOriginUnmoved) {
  refine::Vector6d xi;
  xi << 0.05, 0, 0, 0, 0.01, 0;
  const Origin origin{"refine", refine::apply_update(xi, geometry::Pose::Identity()), "fusion 1"};
  refine::RefineResult r;
  r.T_start = origin.T;
  r.T_refined = geometry::Pose::Identity();  // where the undetermined solve happened to end
  r.score_before.value = 0.40;
  r.score_refined.value = 0.48;
  r.determinacy.determined = false;
  const StageOutcome failed = refinement_outcome(origin, r);
  EXPECT_TRUE(failed.T_estimate.isApprox(origin.T));
  EXPECT_TRUE(failed.T_after.isApprox(origin.T));
  EXPECT_EQ(failed.score.value, 0.40);
  EXPECT_EQ(failed.origin, "fusion 1");
  // Judged against its own origin's score it changes nothing: the origin's estimate goes on.
  EXPECT_TRUE(accept_refinements({failed}, 0.40)[0].taken);

  r.determinacy.determined = true;
  const StageOutcome solved = refinement_outcome(origin, r);
  EXPECT_TRUE(solved.T_estimate.isApprox(r.T_refined));
  EXPECT_EQ(solved.score.value, 0.48);
}

TEST(RefinementOutcomeTest, AFailedSolveFromTheStartLosesToADeterminedOne) {
  refine::RefineResult undetermined;
  undetermined.score_before.value = 0.30;  // the start's score
  undetermined.score_refined.value = 0.90;
  undetermined.determinacy.determined = false;
  StageOutcome from_start =
      refinement_outcome({"refine from start", geometry::Pose::Identity(), "start"}, undetermined);
  const std::vector<StageOutcome> runs = {run_scoring("refine", 0.55), from_start};
  const auto a = accept_refinements(runs, 0.50);
  EXPECT_TRUE(a[0].taken);
  EXPECT_FALSE(a[1].taken);
}

}  // namespace
}  // namespace calibformer::calibrate
