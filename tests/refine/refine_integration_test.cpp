// The refinement end to end: a synthetic drive rendered here, real KITTI-360 frames, real scans.
#include <cmath>
#include <cstdio>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/check.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/motion.h"
#include "calibformer/refine/scan.h"
#include "calibformer/refine/update.h"

#include "testutil/refine_drive.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
namespace fs = std::filesystem;

using Loaded = testutil::PreparedDrive;

geometry::Pose deviation(double t_cm, double r_deg, uint64_t seed) {
  geometry::PerturbationRange range;
  range.max_translation_m = t_cm / 100.0;
  range.max_rotation_rad = r_deg * M_PI / 180.0;
  return geometry::sample_perturbation(range, seed, 0);
}

/// A small synthetic drive (instantaneous scans: no de-skewing), rendered once per process.
const Loaded& synthetic_drive() {
  static const Loaded drive = testutil::synthetic_drive("synthetic_drive");
  return drive;
}

/// A refinement of a drive and the errors of its start and result against the drive's
/// calibration.
struct Refined {
  refine::RefineResult r;
  geometry::PoseError before, after;
};

/// Refines `drive` from T_start with `options` on 2 threads.
Refined refine_drive(const Loaded& drive,
                     const geometry::Pose& T_start,
                     refine::SolveOptions options = {}) {
  options.threads = 2;
  Refined out;
  out.r = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  out.before = geometry::pose_error(T_start, drive.calib.T_cam_lidar);
  out.after = geometry::pose_error(out.r.T_cam_lidar, drive.calib.T_cam_lidar);
  return out;
}

/// The first `count` real KITTI-360 frames, de-skewed, refined from the start that `refine
/// --frames 0:count --perturb-t-cm 10 --perturb-r-deg 1 --seed 1` draws (7.9 cm, 0.72 deg).
Refined refine_first_kitti360_frames(int count) {
  const Loaded real =
      testutil::prepare_sequence(testutil::kitti360_sequence(), std::pair{0, count}, true);
  if (real.prepared.frames.size() != static_cast<size_t>(count)) {
    ADD_FAILURE() << "prepared " << real.prepared.frames.size() << " frames, expected " << count;
    return {};
  }
  return refine_drive(real, deviation(10, 1, 1) * real.calib.T_cam_lidar);
}

TEST(RefineIntegrationTest, SyntheticDriveFromFiveCentimetresEndsUnderOneCentimetre) {
  const Loaded& drive = synthetic_drive();
  const auto [r, before, after] =
      refine_drive(drive, deviation(5, 0.5, 3) * drive.calib.T_cam_lidar);
  EXPECT_GT(before.translation_l2_cm, 2.0);
  EXPECT_LT(after.translation_l2_cm, 1.0);
  EXPECT_LT(after.geodesic_deg, 0.1);
  EXPECT_FALSE(r.kept_start);
  EXPECT_GT(r.score_after.value, r.score_before.value);
  EXPECT_GT(r.solves, r.restarts);  // every search runs a solve a stage
  EXPECT_EQ(r.failed_solves, 0);
  EXPECT_TRUE(r.solve_failure.empty());
  // 8 frames are below kFewFrames: two rounds, each with 7 starts and 24 hops from the best
  // result (12 at each of two distances), then the full objective from 1 to 3 distinct
  // candidates, over all the stages and over the finest two.
  EXPECT_EQ(r.rounds, 2);
  EXPECT_EQ(r.restarts, 2 * (7 + 24));
  EXPECT_GE(r.full_runs, 2 * 2);
  EXPECT_LE(r.full_runs, 2 * 6);
  // The 1-sigma is finite and of the order of the error, not metres: per axis a jackknife's
  // over 8 sectors of the view, with the localisation floor.
  EXPECT_TRUE(r.uncertainty.jackknife);
  EXPECT_EQ(r.uncertainty.grouping, refine::Grouping::kSectors);
  EXPECT_EQ(r.uncertainty.groups, 8);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(r.sigma_translation_m[i], 0.0);
    EXPECT_LT(r.sigma_translation_m[i], 0.05);
    EXPECT_LT(r.sigma_rotation_rad[i], 0.2 * M_PI / 180.0);
    EXPECT_DOUBLE_EQ(r.sigma_translation_m[i], std::hypot(r.uncertainty.jackknife_translation_m[i],
                                                          r.uncertainty.floor_translation_m));
    EXPECT_DOUBLE_EQ(r.sigma_rotation_rad[i], std::hypot(r.uncertainty.jackknife_rotation_rad[i],
                                                         r.uncertainty.floor_rotation_rad));
  }
  // The floors' pixels at the synthetic camera's focal length, the translation's at the edges'
  // RMS-inverse range, below their median range.
  const double fx = drive.prepared.frames.front().camera.fx();
  const refine::UncertaintyOptions defaults;
  EXPECT_DOUBLE_EQ(r.uncertainty.floor_rotation_rad, defaults.rotation_floor_px / fx);
  EXPECT_DOUBLE_EQ(r.uncertainty.floor_translation_m,
                   defaults.translation_floor_px * r.uncertainty.translation_range_m / fx);
  EXPECT_GT(r.uncertainty.translation_range_m, 2.0);
  EXPECT_LT(r.uncertainty.translation_range_m, r.uncertainty.edge_range_m);
  EXPECT_LT(r.uncertainty.edge_range_m, 40.0);
}

TEST(RefineIntegrationTest, FisheyeDriveFromFiveCentimetresEndsUnderOneCentimetre) {
  // A 180-deg equidistant lens: LiDAR points project through the lens, and the edges are
  // taken on the raw, distorted image.
  static const Loaded drive =
      testutil::synthetic_drive("fisheye_drive", 8, 41, camera::LensModel::kEquidistant);
  ASSERT_EQ(drive.camera.model(), camera::LensModel::kEquidistant);
  ASSERT_EQ(drive.prepared.frames.size(), 8U);
  EXPECT_EQ(drive.prepared.frames.front().camera, drive.camera);
  // Its pixels span twice a KITTI pinhole's angle: the frames get the fifth, 1.5 px stage.
  const auto& levels = drive.prepared.frames.front().image.levels;
  ASSERT_EQ(levels.size(), 5U);
  EXPECT_EQ(levels.back().edge_width_px, 1.5);
  const auto [r, before, after] =
      refine_drive(drive, deviation(5, 0.5, 3) * drive.calib.T_cam_lidar);
  EXPECT_GT(before.translation_l2_cm, 2.0);
  EXPECT_LT(after.translation_l2_cm, 1.0);
  EXPECT_LT(after.geodesic_deg, 0.1);
  EXPECT_FALSE(r.kept_start);
  EXPECT_EQ(r.failed_solves, 0);
}

TEST(RefineIntegrationTest, ThinningTheEdgeSearchKeepsEverySampleForTheFullObjective) {
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  const geometry::Pose T_start = deviation(5, 0.5, 3) * T_gt;
  refine::SolveOptions options;
  options.threads = 2;
  options.tuning.rounds = 1;
  options.tuning.search_edge_samples = 0;
  const auto all = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  options.tuning.search_edge_samples = 100;  // a few of each frame's samples
  const auto thinned = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  // The searches ran on other samples: their optima moved.
  ASSERT_EQ(thinned.optima.size(), all.optima.size());
  EXPECT_NE(thinned.optima.front().xi, all.optima.front().xi);
  // The full objective's stages saw every sample, and the result holds.
  const int64_t frames = static_cast<int64_t>(drive.prepared.frames.size());
  EXPECT_GT(thinned.stages.back().edge_samples, 3 * 100 * frames);
  EXPECT_NEAR(static_cast<double>(thinned.stages.back().edge_samples),
              static_cast<double>(all.stages.back().edge_samples),
              0.05 * static_cast<double>(all.stages.back().edge_samples));
  const auto after = geometry::pose_error(thinned.T_cam_lidar, T_gt);
  EXPECT_LT(after.translation_l2_cm, 1.0);
  EXPECT_LT(after.geodesic_deg, 0.1);
}

TEST(RefineIntegrationTest, WithoutHopsOnlyTheSevenStartsRunAndTheAccuracyHolds) {
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  const geometry::Pose T_start = deviation(5, 0.5, 3) * T_gt;
  refine::SolveOptions options;
  options.threads = 2;
  options.hops = false;
  options.tuning.rounds = 1;
  const auto r = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  EXPECT_EQ(r.restarts, 7);  // the 7 starts alone
  const auto after = geometry::pose_error(r.T_cam_lidar, T_gt);
  EXPECT_LT(after.translation_l2_cm, 1.0);
  EXPECT_LT(after.geodesic_deg, 0.1);
  // With the translation held only the rotation hops: 7 + 2 x 6 searches, or 7 + 6 at one
  // distance.
  options.hops = true;
  options.estimate_translation = false;
  options.objective = refine::Objective::kEdges;
  EXPECT_EQ(refine::refine_extrinsic(drive.prepared.frames, T_start, options, {}).restarts,
            7 + 2 * 6);
  options.tuning.hop_distances = 1;
  EXPECT_EQ(refine::refine_extrinsic(drive.prepared.frames, T_start, options, {}).restarts, 7 + 6);
}

TEST(RefineIntegrationTest, TheFullObjectiveOverTheFinestStagesAloneNeverLowersTheScore) {
  // From the one edge candidate the full objective runs over all stages and, by default, again
  // over the finest two alone; the higher score wins, so the second run can only raise the
  // score of the all-stages run, which is the same in both calls. Without an edge search
  // (`nid`) there is nothing to start the finest stages from: one run over all stages.
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  const geometry::Pose T_start = deviation(10, 1.0, 5) * T_gt;
  refine::SolveOptions options;
  options.threads = 2;
  options.tuning.rounds = 1;
  options.tuning.full_candidates = 1;
  options.tuning.fine_full_stages = 0;
  const auto all_only = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  EXPECT_EQ(all_only.full_runs, 1);
  options.tuning.fine_full_stages = 2;
  const auto both = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  EXPECT_EQ(both.full_runs, 2);
  EXPECT_GE(both.score_refined.value, all_only.score_refined.value - 1e-9);
  EXPECT_LT(geometry::pose_error(both.T_cam_lidar, T_gt).translation_l2_cm, 1.0);
  options.objective = refine::Objective::kNid;
  options.hops = false;
  EXPECT_EQ(refine::refine_extrinsic(drive.prepared.frames, T_start, options, {}).full_runs, 1);
}

TEST(RefineIntegrationTest, ASecondRoundIsKeptOnlyWhereItScoresHigher) {
  // The second round starts from the first one's result and is kept only when it scores
  // higher, so two rounds never score below one; one round runs when asked for.
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  const geometry::Pose T_start = deviation(10, 1.0, 7) * T_gt;  // 8 frames from 10 cm / 1 deg
  refine::SolveOptions options;
  options.threads = 2;
  options.objective = refine::Objective::kEdges;
  options.tuning.rounds = 1;
  const auto one = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  EXPECT_EQ(one.rounds, 1);
  EXPECT_EQ(one.restarts, 7 + 24);
  options.tuning.rounds = 2;
  const auto two = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  EXPECT_EQ(two.rounds, 2);
  EXPECT_EQ(two.restarts, 2 * (7 + 24));
  // (Ceres sums the frames' costs over threads in any order: equal to within rounding.)
  EXPECT_GE(two.score_refined.value, one.score_refined.value - 1e-9);
  EXPECT_LT(geometry::pose_error(two.T_cam_lidar, T_gt).translation_l2_cm, 1.0);
}

TEST(RefineIntegrationTest, TheThreadCountChangesNothingButRounding) {
  // Frames' terms and scores and the jackknife's groups run in parallel; each writes its own
  // output and the sums run in frame order, so a score is the same on any thread count. Only
  // Ceres' own sums over threads round differently.
  const Loaded& drive = synthetic_drive();
  const auto& frames = drive.prepared.frames;
  const geometry::Pose T_start = deviation(5, 0.5, 3) * drive.calib.T_cam_lidar;
  refine::SolveOptions one, three;
  one.threads = 1;
  three.threads = 3;
  EXPECT_EQ(refine::alignment_score(frames, T_start, one, {}).value,
            refine::alignment_score(frames, T_start, three, {}).value);
  const auto a = refine::refine_extrinsic(frames, T_start, one, {});
  const auto b = refine::refine_extrinsic(frames, T_start, three, {});
  EXPECT_LT((a.T_cam_lidar.matrix() - b.T_cam_lidar.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(a.determinacy.determined, b.determinacy.determined);
  EXPECT_EQ(a.uncertainty.groups, b.uncertainty.groups);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.sigma_translation_m[i], b.sigma_translation_m[i], 1e-9) << "axis " << i;
    EXPECT_NEAR(a.sigma_rotation_rad[i], b.sigma_rotation_rad[i], 1e-9) << "axis " << i;
  }
  EXPECT_GT(a.uncertainty.groups, 1);
}

TEST(RefineIntegrationTest, WithTheTranslationHeldNearEdgeSamplesCountLess) {
  // The score with the translation held equals the score with every edge sample's weight
  // scaled by min(1, r / 20 m) by hand (r: its range in the camera frame), NID unchanged.
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T = deviation(10, 1.0, 7) * drive.calib.T_cam_lidar;
  std::vector<refine::RefineFrame> one = {drive.prepared.frames[3]};
  refine::SolveOptions held;
  held.estimate_translation = false;
  const refine::Score weighted = refine::alignment_score(one, T, held, {});
  refine::SolveOptions full;  // the translation refined: every sample counts fully
  const refine::Score plain = refine::alignment_score(one, T, full, {});
  int near = 0;
  for (auto& e : one[0].lidar.edges) {
    const double r = (T * e.point.cast<double>()).norm();
    near += r < 20.0;
    e.weight = static_cast<float>(e.weight * std::min(1.0, r / 20.0));
  }
  ASSERT_GT(near, 100);
  const refine::Score by_hand = refine::alignment_score(one, T, full, {});
  EXPECT_NEAR(weighted.edge_alignment, by_hand.edge_alignment, 1e-5);
  EXPECT_GT(std::fabs(weighted.edge_alignment - plain.edge_alignment), 1e-3);
  EXPECT_DOUBLE_EQ(weighted.nid, plain.nid);
  held.tuning.held_translation_near_m = 0.0;  // off: as with the translation refined
  EXPECT_DOUBLE_EQ(refine::alignment_score({drive.prepared.frames[3]}, T, held, {}).value,
                   plain.value);
}

TEST(RefineIntegrationTest, NearSamplesCountingLessKeepAHeldTranslationOutOfTheRotation) {
  // One synthetic frame, its translation held 10 cm off: with every sample counting fully the
  // rotation turns to absorb the translation's parallax on the near samples.
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  refine::Vector6d offset;
  offset << 0.06, -0.05, 0.06, 0.005, -0.005, 0.005;  // 9.8 cm, 0.5 deg
  const geometry::Pose T_start = refine::apply_update(offset, T_gt);
  const std::vector<refine::RefineFrame> one = {drive.prepared.frames[3]};
  refine::SolveOptions options;
  options.threads = 2;
  options.estimate_translation = false;
  const auto weighted = refine::refine_extrinsic(one, T_start, options, {});
  options.tuning.held_translation_near_m = 0.0;
  const auto plain = refine::refine_extrinsic(one, T_start, options, {});
  const double weighted_deg = geometry::pose_error(weighted.T_cam_lidar, T_gt).geodesic_deg;
  const double plain_deg = geometry::pose_error(plain.T_cam_lidar, T_gt).geodesic_deg;
  std::printf("rotation error: near samples weighted %.3f deg, all counting fully %.3f deg\n",
              weighted_deg, plain_deg);
  EXPECT_LT(weighted_deg, 0.8 * plain_deg);
  // The held translation has no uncertainty to report; the refined rotation has.
  ASSERT_FALSE(weighted.kept_start);
  EXPECT_TRUE(weighted.sigma_translation_m.array().isNaN().all()) << weighted.sigma_translation_m;
  EXPECT_TRUE(weighted.sigma_rotation_rad.allFinite()) << weighted.sigma_rotation_rad;
  EXPECT_GT(weighted.sigma_rotation_rad.minCoeff(), 0.0);
  // One frame: the jackknife leaves out sectors of its image.
  EXPECT_EQ(weighted.uncertainty.grouping, refine::Grouping::kSectors);
  EXPECT_GE(weighted.uncertainty.groups, 3);
  // How far the held translation's error turns the rotation, and the part of the sigma from the
  // start translation's 1-sigma: sqrt(jackknife^2 + floor^2 + held^2) per axis.
  const refine::Uncertainty& u = weighted.uncertainty;
  EXPECT_DOUBLE_EQ(u.held_translation_rad_per_m, 1.0 / u.edge_range_m);
  EXPECT_GT(plain.uncertainty.held_translation_rad_per_m, 0.0);
  EXPECT_EQ(u.held_translation_sigma_m, refine::UncertaintyOptions{}.held_translation_sigma_m);
  ASSERT_TRUE(u.held_translation_rotation_rad.allFinite()) << u.held_translation_rotation_rad;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(
        weighted.sigma_rotation_rad[i],
        std::sqrt(std::pow(u.jackknife_rotation_rad[i], 2) + std::pow(u.floor_rotation_rad, 2) +
                  std::pow(u.held_translation_rotation_rad[i], 2)),
        1e-12)
        << "axis " << i;
  }
  // A lateral translation error turns the view about the other lateral axis by about dt / r.
  const double about_lateral = u.held_translation_rotation_rad.head<2>().maxCoeff();
  const double expected = u.held_translation_sigma_m * u.held_translation_rad_per_m;
  EXPECT_GT(about_lateral, 0.3 * expected);
  EXPECT_LT(about_lateral, 3.0 * expected);
}

TEST(RefineIntegrationTest, TheUpdateStaysWithinItsBounds) {
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  refine::Vector6d offset;
  offset << 0.05, 0, 0, 0, 0, 0.01;  // 5 cm and 0.57 deg from the truth
  const geometry::Pose T_start = refine::apply_update(offset, T_gt);
  refine::SolveOptions options;
  options.objective = refine::Objective::kEdges;
  options.bound_translation_m = 0.02;
  options.bound_rotation_rad = 0.002;
  options.threads = 2;
  const auto r = refine::refine_extrinsic(drive.prepared.frames, T_start, options, {});
  const refine::Vector6d xi = refine::update_between(r.T_refined, T_start);
  for (int i = 0; i < 6; ++i) {
    EXPECT_LE(std::fabs(xi[i]), (i < 3 ? 0.02 : 0.002) + 1e-9) << "component " << i;
  }
  EXPECT_TRUE(r.at_bound);
  EXPECT_NEAR(xi[0], -0.02, 1e-6);  // pulled towards the truth, stopped at the bound
}

TEST(RefineIntegrationTest, WithoutEdgeSamplesBothRunsNidAloneAndEdgesFails) {
  // Two synthetic frames whose scans gave no edge sample (as a scan without depth steps
  // would): `both` runs NID from the start, with no edge search; `edges` has nothing to align.
  const Loaded& drive = synthetic_drive();
  std::vector<refine::RefineFrame> frames = {drive.prepared.frames[2], drive.prepared.frames[5]};
  for (auto& f : frames) f.lidar.edges.clear();
  const geometry::Pose T_start = deviation(5, 0.5, 3) * drive.calib.T_cam_lidar;
  refine::SolveOptions options;
  options.threads = 2;
  options.estimate_translation = false;  // two frames: the command holds the translation
  const auto r = refine::refine_extrinsic(frames, T_start, options, {});
  EXPECT_FALSE(r.edge_search);
  EXPECT_EQ(r.restarts, 0);
  EXPECT_GE(r.full_runs, 1);
  EXPECT_FALSE(r.kept_start);
  EXPECT_EQ(r.score_refined.edge_alignment, 0.0);
  EXPECT_GT(r.score_refined.value, r.score_before.value);
  // One NID residual a frame: too few for a covariance (none is claimed).
  EXPECT_TRUE(r.sigma_rotation_rad.array().isNaN().all()) << r.sigma_rotation_rad;
  options.objective = refine::Objective::kEdges;
  try {
    refine::refine_extrinsic(frames, T_start, options, {});
    ADD_FAILURE() << "expected an error: no edge sample to align";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("no frame has a visible edge sample"));
  }
}

TEST(RefineIntegrationTest, TheTruthOutscoresSmallMovesOnASyntheticDrive) {
  const Loaded& drive = synthetic_drive();
  const geometry::Pose T_gt = drive.calib.T_cam_lidar;
  refine::SolveOptions options;
  const double truth = refine::alignment_score(drive.prepared.frames, T_gt, options, {}).value;
  for (int axis = 0; axis < 6; ++axis) {
    for (const double sign : {-1.0, 1.0}) {
      refine::Vector6d xi = refine::Vector6d::Zero();
      xi[axis] = sign * (axis < 3 ? 0.02 : 0.2 * M_PI / 180.0);
      const double moved = refine::alignment_score(drive.prepared.frames,
                                                   refine::apply_update(xi, T_gt), options, {})
                               .value;
      EXPECT_GT(truth, moved) << "axis " << axis << ", sign " << sign;
    }
  }
}

TEST(RefineIntegrationTest, TheKitti360SequenceEndsCloserToTheTruth) {
  // The 20 real frames, de-skewed, from 10 cm and 1 deg off (fixed directions): rotation and
  // translation end at least 2x closer. (Three frames, as the issue asks, do not:
  // docs/experiments/refine_ring_order.md.)
  const Loaded real = testutil::prepare_sequence(testutil::kitti360_sequence(), std::nullopt, true);
  ASSERT_EQ(real.prepared.frames.size(), 20u);
  refine::Vector6d offset;
  offset << 0.06, -0.05, 0.06, 0.01, -0.01, 0.01;  // 9.8 cm, 1.0 deg
  const auto [r, before, after] =
      refine_drive(real, refine::apply_update(offset, real.calib.T_cam_lidar));
  EXPECT_LE(after.geodesic_deg, 0.5 * before.geodesic_deg);
  EXPECT_LE(after.translation_l2_cm, 0.5 * before.translation_l2_cm);
  EXPECT_EQ(r.full_runs, 2);  // 20 frames: one round, one candidate, all and finest stages
  EXPECT_EQ(r.rounds, 1);
  EXPECT_FALSE(r.kept_start);
}

TEST(RefineIntegrationTest, ThreeKitti360FramesImproveTheRotationAndKeepOutOfTheFarOptimum) {
  // Three real frames spread over the street (000000, 000006, 000013), de-skewed, from the start
  // `refine --perturb-t-cm 5 --perturb-r-deg 0.5 --seed 1` draws (3.9 cm, 0.36 deg). One round
  // of the search ends in an optimum 19 cm off along camera y that scores below the one near
  // the truth; the second round, which the default runs below kFewFrames frames, leaves it.
  // The rotation ends closer, the translation within the few centimetres where these three
  // frames' optimum lies (3.5-5.1 cm from the dataset's calibration from every start measured:
  // docs/experiments/refine_rounds.md), so the "2x closer" in translation is not
  // reached from a 5 cm start.
  const Loaded real =
      testutil::prepare_sequence(testutil::kitti360_sequence(), std::pair{0, 20}, true, 3);
  ASSERT_EQ(real.prepared.frames.size(), 3u);
  EXPECT_EQ(real.prepared.frames[1].name, "000006");
  refine::SolveOptions options;
  options.estimate_translation = true;
  const auto [r, before, after] =
      refine_drive(real, deviation(5, 0.5, 1) * real.calib.T_cam_lidar, options);
  EXPECT_EQ(r.rounds, 2);
  EXPECT_LE(after.geodesic_deg, 0.85 * before.geodesic_deg);
  EXPECT_LT(after.translation_l2_cm, 8.0);
  EXPECT_FALSE(r.kept_start);
}

TEST(RefineIntegrationTest, SevenKitti360FramesEndNearTheTruthNotAcrossTheStreet) {
  // The first seven real frames. The edge search finds the optimum near the truth, but the
  // full objective run again over all stages, coarse to fine, carried it to one 20 cm off along
  // camera y that scores lower (0.2034 against 0.2052). The run over the finest stages alone
  // keeps it, and scores higher, so it wins (docs/experiments/refine_fine_full_stages.md).
  const auto [r, before, after] = refine_first_kitti360_frames(7);
  EXPECT_GT(before.translation_l2_cm, 7.0);
  EXPECT_LT(after.translation_l2_cm, 10.0);
  EXPECT_LT(after.geodesic_deg, 0.35);
  EXPECT_FALSE(r.kept_start);
}

TEST(RefineIntegrationTest, TwelveKitti360FramesHopOutOfTheOptimumAcrossTheStreet) {
  // The first twelve real frames. 12 frames run one round, and its search ended 22 cm off
  // along camera y, in an optimum that scores below the one near the truth: the hops 6 cm away
  // do not leave it, the ones 12 cm away do (docs/experiments/refine_hop_distances.md).
  const auto [r, before, after] = refine_first_kitti360_frames(12);
  EXPECT_GT(before.translation_l2_cm, 7.0);
  EXPECT_LT(after.translation_l2_cm, 5.0);
  EXPECT_LT(after.geodesic_deg, 0.35);
  EXPECT_EQ(r.rounds, 1);
  EXPECT_FALSE(r.kept_start);
}

/// Frames [0, count) of `sequence` copied to `root` with every scan moved into the sensor frame
/// of its time stamp for `velocity` (as KITTI's odometry benchmark ships its scans).
void write_compensated_copy(const fs::path& sequence,
                            int count,
                            const refine::Vector6d& velocity,
                            const fs::path& root) {
  fs::create_directories(root / "image_2");
  fs::create_directories(root / "velodyne");
  fs::copy_file(sequence / "calib.txt", root / "calib.txt");
  for (int k = 0; k < count; ++k) {
    char name[16];
    std::snprintf(name, sizeof name, "%06d", k);
    fs::copy_file(sequence / "image_2" / (std::string(name) + ".png"),
                  root / "image_2" / (std::string(name) + ".png"));
    refine::write_compensated_scan(sequence / "velodyne" / (std::string(name) + ".bin"),
                                   root / "velodyne" / (std::string(name) + ".bin"), velocity);
  }
}

TEST(RefineIntegrationTest, AutoDeskewLeavesCompensatedScansAsStoredAndDeskewsRawOnes) {
  const fs::path sequence = testutil::kitti360_sequence();
  const fs::path copy = testutil::temp_dir() / "compensated_sequence";
  refine::Vector6d velocity = refine::Vector6d::Zero();
  velocity[0] = 10.3;                 // the ego speed ICP finds on this street [m/s]
  velocity[5] = -2.0 * M_PI / 180.0;  // and its yaw rate
  write_compensated_copy(sequence, 3, velocity, copy);
  const auto first_three = std::make_pair<int64_t, int64_t>(0, 3);
  const Loaded raw = testutil::prepare_sequence(sequence, first_three, true);
  const Loaded compensated = testutil::prepare_sequence(copy, first_three, true);
  ASSERT_EQ(raw.prepared.motion.size(), 3u);
  ASSERT_EQ(compensated.prepared.motion.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const auto& r = raw.prepared.motion[k];
    EXPECT_TRUE(r.deskewed) << r.note;
    EXPECT_FALSE(r.compensated);
    EXPECT_LT(std::fabs(r.seam_step_m), 0.1);
    EXPECT_NEAR(r.deskew_step_m, -1.0, 0.15);  // 10 m/s for 0.1 s
    const auto& c = compensated.prepared.motion[k];
    EXPECT_FALSE(c.deskewed);
    EXPECT_TRUE(c.compensated);
    EXPECT_NEAR(c.seam_step_m, -1.03, 0.15);
    EXPECT_THAT(c.note, testing::HasSubstr("already motion-compensated"));
    EXPECT_NEAR(c.speed_m_s, 10.3, 0.5);
  }
  // Left as stored: the same LiDAR returns as without de-skewing.
  const Loaded as_stored = testutil::prepare_sequence(copy, first_three, false);
  EXPECT_EQ(compensated.prepared.frames[1].lidar.points, as_stored.prepared.frames[1].lidar.points);
  // --deskew on de-skews them all the same.
  const Loaded forced = testutil::prepare_sequence(copy, first_three, true, 40, false);
  for (const auto& m : forced.prepared.motion) EXPECT_TRUE(m.deskewed && !m.compensated) << m.note;
}

TEST(RefineIntegrationTest, RealScansSplitIntoTheirSixtyFourRings) {
  for (const auto& path : {testutil::kitti360_sequence() / "velodyne" / "000000.bin",
                           testutil::realdata("kitti_object_000001") / "000001.bin",
                           testutil::realdata("kitti_object_000004") / "000004.bin"}) {
    const auto rows = io::read_velodyne_bin(path);
    const auto scan = refine::make_scan(rows.data(), rows.size(), 1.5);
    EXPECT_EQ(scan.num_rings(), 64) << path;
    EXPECT_EQ(scan.direction, 1) << path;  // stored in increasing azimuth
  }
}

}  // namespace
}  // namespace calibformer
