// The jackknife behind the refinement's 1-sigma: its grouping, its step, and its spread on a
// problem whose spread is known.
#include "calibformer/refine/uncertainty.h"

#include <cmath>
#include <initializer_list>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

namespace calibformer {
namespace {

using refine::FrameTerms;
using refine::Matrix6d;
using refine::NormalEquations;
using refine::Vector6d;

constexpr std::array<bool, 6> kAllFree = {true, true, true, true, true, true};

/// A frame's terms with `n` edge samples and `n` returns spread across the camera's view.
FrameTerms frame_terms(int n) {
  FrameTerms t;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p(-5.0 + 10.0 * i / n, 0.3 * (i % 7), 10.0);
    t.edge_points.push_back(p);
    t.edge_weights.push_back(1.0);
    t.edge_orientation.push_back(0);
    t.nid_points.push_back(p);
    t.nid_intensity.push_back(0.5F);
  }
  return t;
}

TEST(UncertaintyTest, FrameGroupingPutsManyFramesIntoContiguousBlocks) {
  const std::vector<FrameTerms> terms(20, frame_terms(10));
  refine::UncertaintyOptions options;
  options.grouping = refine::Grouping::kFrames;
  const auto grouped = refine::terms_without_each_group(terms, options);
  EXPECT_EQ(grouped.grouping, refine::Grouping::kFrames);
  ASSERT_EQ(grouped.without_group.size(), 8U);
  size_t left_out = 0;
  for (const auto& kept : grouped.without_group) {
    EXPECT_GE(kept.size(), 17U);  // 20 frames in 8 blocks of 2 or 3
    EXPECT_LE(kept.size(), 18U);
    left_out += 20 - kept.size();
  }
  EXPECT_EQ(left_out, 20U);  // every frame is left out exactly once
}

TEST(UncertaintyTest, EachSectorOfTheViewIsLeftOutOfEveryFrame) {
  // Three frames, their samples spread over different parts of the view: the sectors are
  // equal shares of all their samples, and every group keeps every frame.
  std::vector<FrameTerms> terms(3, frame_terms(80));
  for (auto& p : terms[1].edge_points) p.x() += 5.04;  // no two samples at one azimuth
  for (auto& p : terms[2].edge_points) p.x() -= 0.03;
  terms[2].edge_points.resize(40);
  terms[2].edge_weights.resize(40);
  terms[2].edge_orientation.resize(40);
  const auto grouped = refine::terms_without_each_group(terms, refine::UncertaintyOptions{});
  EXPECT_EQ(grouped.grouping, refine::Grouping::kSectors);
  ASSERT_EQ(grouped.without_group.size(), 8U);
  size_t left_out = 0;
  std::array<size_t, 3> per_frame{};
  for (const auto& kept : grouped.without_group) {
    ASSERT_EQ(kept.size(), 3U);
    size_t edges = 0;
    for (size_t f = 0; f < 3; ++f) {
      edges += kept[f].edge_points.size();
      per_frame[f] += terms[f].edge_points.size() - kept[f].edge_points.size();
    }
    EXPECT_EQ(edges, 200U - 25U);  // an eighth of the 200 samples in each sector
    left_out += 200 - edges;
  }
  EXPECT_EQ(left_out, 200U);  // every sample is left out exactly once
  EXPECT_EQ(per_frame[0], 80U);
  EXPECT_EQ(per_frame[1], 80U);
  EXPECT_EQ(per_frame[2], 40U);
  // Frame grouping falls back to sectors below its frame count.
  refine::UncertaintyOptions frames;
  frames.grouping = refine::Grouping::kFrames;
  EXPECT_EQ(refine::terms_without_each_group(terms, frames).grouping, refine::Grouping::kSectors);
}

TEST(UncertaintyTest, OneFrameIsCutIntoSectorsOfEqualShares) {
  const std::vector<FrameTerms> terms(1, frame_terms(800));
  const auto grouped = refine::terms_without_each_group(terms, refine::UncertaintyOptions{});
  EXPECT_EQ(grouped.grouping, refine::Grouping::kSectors);
  ASSERT_EQ(grouped.without_group.size(), 8U);
  size_t edges_left_out = 0, returns_left_out = 0;
  for (const auto& kept : grouped.without_group) {
    ASSERT_EQ(kept.size(), 1U);
    const size_t edges = kept[0].edge_points.size();
    EXPECT_EQ(edges, 700U);  // 1/8 of the samples left out
    EXPECT_EQ(kept[0].edge_weights.size(), edges);
    EXPECT_EQ(kept[0].edge_orientation.size(), edges);
    EXPECT_EQ(kept[0].nid_intensity.size(), kept[0].nid_points.size());
    edges_left_out += 800 - edges;
    returns_left_out += 800 - kept[0].nid_points.size();
  }
  EXPECT_EQ(edges_left_out, 800U);
  EXPECT_EQ(returns_left_out, 800U);
}

TEST(UncertaintyTest, TheGaussNewtonStepSolvesTheFreeComponentsAndHoldsTheOthers) {
  NormalEquations e;
  e.H = Matrix6d::Identity() * 4.0;
  e.b << 4, 8, -4, 2, 0, 6;
  const Vector6d all = refine::gauss_newton_step(e, kAllFree);
  EXPECT_TRUE(all.isApprox((Vector6d() << -1, -2, 1, -0.5, 0, -1.5).finished()));
  const Vector6d rotation = refine::gauss_newton_step(e, {false, false, false, true, true, true});
  EXPECT_TRUE(rotation.head<3>().isZero());
  EXPECT_TRUE(rotation.tail<3>().isApprox(all.tail<3>()));
  // A direction without information does not move.
  e.H(0, 0) = 0.0;
  EXPECT_EQ(refine::gauss_newton_step(e, kAllFree)[0], 0.0);
}

TEST(UncertaintyTest, TheFloorsAreFractionsOfAPixelTheTranslationsAtTheRmsInverseRange) {
  std::vector<FrameTerms> terms(2, frame_terms(0));
  Eigen::Matrix3d K;
  K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  for (auto& t : terms) t.camera = camera::Camera::pinhole(K, 640, 480);
  for (const double r : {4.0, 8.0, 30.0}) {
    terms[0].edge_points.emplace_back(0.0, 0.0, r);
    terms[0].edge_weights.push_back(1.0);
  }
  terms[1].edge_points.emplace_back(0.0, 6.0, 8.0);  // range 10
  terms[1].edge_weights.push_back(0.5);
  const auto floor = refine::localisation_floor(terms, 0.25, 0.1);
  EXPECT_DOUBLE_EQ(floor.range_m, 10.0);  // the median of 4, 8, 10, 30 (the upper one)
  // 1 / sqrt(mean(1 / r^2)), the sample of range 10 weighing half.
  const double inverse_square = (1.0 / 16 + 1.0 / 64 + 1.0 / 900 + 0.5 / 100) / 3.5;
  EXPECT_DOUBLE_EQ(floor.translation_range_m, 1.0 / std::sqrt(inverse_square));
  EXPECT_LT(floor.translation_range_m, 7.0);           // the near samples decide a translation
  EXPECT_DOUBLE_EQ(floor.rotation_rad, 0.25 / 500.0);  // each part its own pixels
  EXPECT_DOUBLE_EQ(floor.translation_m, 0.1 * floor.translation_range_m / 500.0);
  // Without edge samples, the NID returns, each weighing 1.
  std::vector<FrameTerms> returns(1, frame_terms(0));
  returns[0].camera = terms[0].camera;
  for (const double r : {5.0, 10.0}) returns[0].nid_points.emplace_back(0.0, 0.0, r);
  EXPECT_DOUBLE_EQ(refine::localisation_floor(returns, 0.25, 0.25).translation_range_m,
                   1.0 / std::sqrt((1.0 / 25 + 1.0 / 100) / 2));
}

TEST(UncertaintyTest, TheSigmaIsTheJackknifesWithTheFloorAndNeedsACovariance) {
  const Eigen::Vector3d covariance(0.5, 0.5, NAN), jackknife(0.3, NAN, 0.3);
  const Eigen::Vector3d s = refine::combined_sigma(covariance, jackknife, 0.4);
  EXPECT_DOUBLE_EQ(s[0], 0.5);  // hypot(0.3, 0.4): the jackknife's
  EXPECT_DOUBLE_EQ(s[1],
                   std::hypot(0.5, 0.4));  // the covariance's where the jackknife is not known
  EXPECT_TRUE(std::isnan(s[2]));           // no covariance: too few residuals
}

TEST(UncertaintyTest, AHeldTranslationTurnsTheRotationByItsCouplingInTheNormalEquations) {
  // Samples at ranges z_k, each moved by z_k * phi by a turn about camera x and by t by a
  // translation along camera y: r_k = z_k * phi + t. With t held off by dt the optimum turns by
  // -dt * sum(z) / sum(z^2), which is dt / z where every sample lies at one range z.
  const auto samples_at = [](std::initializer_list<double> ranges) {
    NormalEquations e;
    for (const double z : ranges) {
      Vector6d row = Vector6d::Zero();
      row[1] = 1.0;  // translation along camera y
      row[3] = z;    // rotation about camera x
      e.H += row * row.transpose();
    }
    return e;
  };
  NormalEquations e = samples_at({10.0, 10.0, 10.0});
  e.H(4, 4) = e.H(5, 5) = 1.0;  // the other turns: determined, not coupled
  const Eigen::Vector3d held = refine::held_translation_sigma(e, 0.03);
  EXPECT_NEAR(held[0], 0.03 / 10.0, 1e-15);
  EXPECT_EQ(held[1], 0.0);
  EXPECT_EQ(held[2], 0.0);
  // At several ranges the weighting of the normal equations: sum(z) / sum(z^2).
  const NormalEquations spread = samples_at({5.0, 20.0});
  EXPECT_NEAR(refine::held_translation_sigma(spread, 0.03)[0], 0.03 * 25.0 / 425.0, 1e-15);
  // A turn the data leaves free, and no held uncertainty, move nothing.
  EXPECT_TRUE(refine::held_translation_sigma(spread, 0.03).tail<2>().isZero());
  EXPECT_TRUE(refine::held_translation_sigma(e, 0.0).isZero());
}

TEST(UncertaintyTest, TooFewGroupsGiveNoCovariance) {
  EXPECT_TRUE(
      refine::jackknife_covariance({Vector6d::Zero(), Vector6d::Ones()}).array().isNaN().all());
}

TEST(UncertaintyTest, OptionsNameTheBadField) {
  using ::testing::HasSubstr;
  using ::testing::ThrowsMessage;
  refine::UncertaintyOptions o;
  o.groups = 2;
  EXPECT_THAT([&] { o.validate(); },
              ThrowsMessage<ConfigError>(HasSubstr("refine.uncertainty.groups = 2")));
  o = refine::UncertaintyOptions{};
  o.translation_floor_px = -0.1;
  EXPECT_THAT(
      [&] { o.validate(); },
      ThrowsMessage<ConfigError>(HasSubstr("refine.uncertainty.translation_floor_px = -0.1")));
  o = refine::UncertaintyOptions{};
  o.held_translation_sigma_m = -0.01;
  EXPECT_THAT(
      [&] { o.validate(); },
      ThrowsMessage<ConfigError>(HasSubstr("refine.uncertainty.held_translation_sigma_m = -0.01")));
}

/// A problem whose spread is known: the mean of G groups of n samples y = theta + a_g + e,
/// a_g ~ N(0, sg^2) shared by a group (as the samples of one structure err together) and
/// e ~ N(0, se^2) each. The estimate's variance is sg^2 / G + se^2 / (G n), and a covariance
/// that takes the G n residuals for independent ones says about (sg^2 + se^2) / (G n): an
/// eighth of it here. The jackknife, from the normal equations without each group at the
/// estimate (exact for this linear problem), must recover the true spread.
TEST(UncertaintyTest, TheJackknifeRecoversTheSpreadOfCorrelatedGroups) {
  constexpr int kGroups = 8, kSamples = 50, kRepeats = 400;
  constexpr double kSg = 0.02, kSe = 0.05;
  const double truth_var = kSg * kSg / kGroups + kSe * kSe / (kGroups * kSamples);
  const double naive_var = (kSg * kSg + kSe * kSe) / (kGroups * kSamples);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  double mean_var = 0.0;
  int within = 0, axis_trials = 0;
  for (int rep = 0; rep < kRepeats; ++rep) {
    std::vector<Vector6d> sums(kGroups, Vector6d::Zero());  // sum of y per group
    for (int g = 0; g < kGroups; ++g) {
      Vector6d offset;
      for (int i = 0; i < 6; ++i) offset[i] = kSg * normal(rng);
      for (int s = 0; s < kSamples; ++s) {
        for (int i = 0; i < 6; ++i)
          sums[static_cast<size_t>(g)][i] += offset[i] + kSe * normal(rng);
      }
    }
    Vector6d total = Vector6d::Zero();
    for (const auto& s : sums) total += s;
    const Vector6d estimate = total / (kGroups * kSamples);  // theta = 0
    std::vector<Vector6d> steps;
    for (int g = 0; g < kGroups; ++g) {
      // Residuals r = theta - y of the other groups, J = I: H = m I, b = sum (estimate - y).
      const double m = (kGroups - 1) * kSamples;
      NormalEquations e;
      e.H = Matrix6d::Identity() * m;
      e.b = estimate * m - (total - sums[static_cast<size_t>(g)]);
      steps.push_back(refine::gauss_newton_step(e, kAllFree));
    }
    const Matrix6d cov = refine::jackknife_covariance(steps);
    for (int i = 0; i < 6; ++i) {
      mean_var += cov(i, i) / (6.0 * kRepeats);
      within += std::fabs(estimate[i]) <= 2.0 * std::sqrt(cov(i, i));
      ++axis_trials;
    }
  }
  EXPECT_NEAR(mean_var / truth_var, 1.0, 0.1) << "naive / truth " << naive_var / truth_var;
  // Within 2 sigma: 91 % for a t distribution with G - 1 = 7 degrees of freedom.
  const double share = static_cast<double>(within) / axis_trials;
  EXPECT_GT(share, 0.87);
  EXPECT_LT(share, 0.95);
  EXPECT_LT(naive_var / truth_var, 0.2);  // what the covariance alone would claim: 1 / 8
}

}  // namespace
}  // namespace calibformer
