// The refinement's parametrisation and uncertainty on problems whose answers are known.
#include "calibformer/refine/refiner.h"

#include <cmath>
#include <random>

#include <ceres/autodiff_cost_function.h>
#include <ceres/manifold.h>
#include <ceres/solver.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/refine/covariance.h"
#include "calibformer/refine/update.h"

namespace calibformer {
namespace {

TEST(UpdateTest, UpdateIsTheDeviationOnTheCameraSide) {
  const geometry::Pose T_start =
      geometry::pose_from_rt(geometry::rotation_from_euler({0.3, -0.2, 1.1}), {0.27, -0.08, -0.06});
  refine::Vector6d xi;
  xi << 0.05, -0.02, 0.1, 0.01, -0.02, 0.03;
  const geometry::Pose T = refine::apply_update(xi, T_start);
  const geometry::Pose delta = T * T_start.inverse();
  EXPECT_TRUE(delta.translation().isApprox(xi.head<3>(), 1e-12));  // rho is the translation
  EXPECT_TRUE(geometry::axis_angle_from_rotation(delta.linear()).isApprox(xi.tail<3>(), 1e-12));
  EXPECT_TRUE(refine::update_between(T, T_start).isApprox(xi, 1e-12));
  EXPECT_TRUE(refine::apply_update(refine::Vector6d::Zero(), T_start).isApprox(T_start));
}

/// r = a . x - b, a linear model in six unknowns.
struct LinearResidual {
  Eigen::Matrix<double, 6, 1> a;
  double b;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    T s(0.0);
    for (int k = 0; k < 6; ++k) s += a[k] * x[k];
    *r = s - b;
    return true;
  }
};

/// m noisy rows b = a . truth + noise of a linear model in six unknowns, and the Ceres problem
/// of fitting them from x = 0.
struct LinearProblem {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  double x[6] = {0, 0, 0, 0, 0, 0};
  ceres::Problem problem;
  explicit LinearProblem(int m) : A(m, 6), b(m) {
    std::mt19937 rng(11);
    std::normal_distribution<double> noise(0.0, 0.03);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const Eigen::Matrix<double, 6, 1> truth =
        (Eigen::Matrix<double, 6, 1>() << 1, -2, 0.5, 3, 0, -1).finished();
    for (int i = 0; i < m; ++i) {
      Eigen::Matrix<double, 6, 1> a;
      for (int k = 0; k < 6; ++k) a[k] = u(rng) * (k + 1);
      A.row(i) = a.transpose();
      b[i] = a.dot(truth) + noise(rng);
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<LinearResidual, 1, 6>(new LinearResidual{a, b[i]}),
          nullptr, x);
    }
  }
  /// Solves the problem; returns its final cost.
  double solve() {
    ceres::Solver::Options options;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    return summary.final_cost;
  }
};

TEST(CovarianceTest, EqualsTheClosedFormOfALinearProblem) {
  const int m = 200;
  LinearProblem p(m);
  const double final_cost = p.solve();
  const Eigen::Matrix<double, 6, 1> solution = p.A.colPivHouseholderQr().solve(p.b);
  const double rss = (p.A * solution - p.b).squaredNorm();
  const Eigen::MatrixXd expected = (p.A.transpose() * p.A).inverse() * (rss / (m - 6));
  const Eigen::MatrixXd covariance = refine::scaled_covariance(p.problem, p.x, 6, final_cost, 1);
  EXPECT_TRUE(covariance.isApprox(expected, 1e-6)) << covariance << "\nexpected\n" << expected;
  // The sigma of the first unknown is about noise / sqrt(m * E[a^2]) = 0.03 / sqrt(200 / 3).
  EXPECT_NEAR(std::sqrt(covariance(0, 0)), 0.03 / std::sqrt(200.0 / 3.0), 0.002);
}

TEST(CovarianceTest, HeldComponentsGetNoVarianceAndNoDegreeOfFreedom) {
  // The first three unknowns held at 0 (a held translation): the other three's covariance is
  // the closed form of the three-unknown fit, its residual variance rss / (m - 3).
  const int m = 12;  // few rows, so that m - 3 and m - 6 differ clearly
  LinearProblem p(m);
  p.problem.SetManifold(p.x, new ceres::SubsetManifold(6, {0, 1, 2}));
  const double final_cost = p.solve();
  const Eigen::MatrixXd A = p.A.rightCols(3);
  const Eigen::Vector3d solution = A.colPivHouseholderQr().solve(p.b);
  const double rss = (A * solution - p.b).squaredNorm();
  const Eigen::Matrix3d expected = (A.transpose() * A).inverse() * (rss / (m - 3));
  const Eigen::MatrixXd covariance = refine::scaled_covariance(p.problem, p.x, 6, final_cost, 1);
  EXPECT_TRUE(covariance.bottomRightCorner(3, 3).isApprox(expected, 1e-6))
      << covariance << "\nexpected\n"
      << expected;
  EXPECT_EQ(covariance.topLeftCorner(3, 3).norm(), 0.0);
}

TEST(SolveOptionsTest, RejectsBadValuesNamingTheField) {
  refine::SolveOptions o;
  o.bound_translation_m = 0.0;
  try {
    o.validate();
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("refine.bound_translation_m = 0"));
  }
  o = {};
  o.tuning.nid_bins = 2;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.full_candidates = -1;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.distinct_m = std::nan("");
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.hop_m = -0.01;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.hop_rad = std::nan("");
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.hop_stages = 0;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.hop_distances = 0;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.hop_distances = 5;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.held_translation_near_m = -1.0;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.held_translation_near_m = std::nan("");
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.held_translation_near_m = 0.0;  // off
  EXPECT_NO_THROW(o.validate());
  o.tuning.held_translation_near_power = 0.0;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.rounds = -1;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.rounds = 11;
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.hop_growth = std::nan("");
  EXPECT_THROW(o.validate(), ConfigError);
  o = {};
  o.tuning.fine_full_stages = -1;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.fine_full_stages = 17;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.fine_full_stages = 0;
  EXPECT_NO_THROW(o.validate());
}

TEST(SolveOptionsTest, TheSearchTakesAllEdgeSamplesOrAtLeastFiftyAFrame) {
  refine::SolveOptions o;
  o.tuning.search_edge_samples = 10;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.search_edge_samples = 0;  // all
  EXPECT_NO_THROW(o.validate());
  o.tuning.search_edge_samples = 50;
  EXPECT_NO_THROW(o.validate());
}

TEST(SolveOptionsTest, TheLineSearchTakesZeroToAHundredTrialSteps) {
  refine::SolveOptions o;
  o.tuning.line_search_steps = -1;
  EXPECT_THAT([&] { o.validate(); },
              ::testing::ThrowsMessage<ConfigError>(::testing::HasSubstr("line_search_steps")));
  o.tuning.line_search_steps = 101;
  EXPECT_THROW(o.validate(), ConfigError);
  o.tuning.line_search_steps = 0;  // none
  EXPECT_NO_THROW(o.validate());
}

}  // namespace
}  // namespace calibformer
