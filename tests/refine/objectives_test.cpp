// The objectives' automatic derivatives against central differences, and their values.
#include "calibformer/refine/objectives.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <ceres/cubic_interpolation.h>
#include <ceres/jet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/refine/bicubic_map.h"
#include "calibformer/refine/update.h"

namespace calibformer {
namespace {

/// A smooth 160x120 level: blobs in the edge fields and the grey image.
refine::ImageLevel smooth_level() {
  refine::ImageLevel level;
  level.edge_width_px = 6;
  for (auto* m : {&level.edge_field[0], &level.edge_field[1], &level.grey}) {
    *m = cv::Mat(120, 160, CV_32F);
  }
  for (int r = 0; r < 120; ++r) {
    for (int c = 0; c < 160; ++c) {
      level.edge_field[0].at<float>(r, c) =
          static_cast<float>(0.5 + 0.5 * std::sin(c / 7.0) * std::cos(r / 11.0));
      level.edge_field[1].at<float>(r, c) =
          static_cast<float>(0.5 + 0.4 * std::cos(c / 9.0 + r / 13.0));
      level.grey.at<float>(r, c) =
          static_cast<float>(0.5 + 0.45 * std::sin(c / 10.0 + 0.3) * std::sin(r / 8.0));
    }
  }
  return level;
}

refine::FrameTerms random_terms(const refine::ImageLevel& level, int n) {
  refine::FrameTerms t;
  t.level = &level;
  Eigen::Matrix3d K;
  K << 100, 0, 80, 0, 100, 60, 0, 0, 1;
  t.camera = camera::Camera::pinhole(K, level.grey.cols, level.grey.rows);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < n; ++i) {
    const double z = 6.0 + 3.0 * u(rng);
    const Eigen::Vector3d p(0.6 * z * u(rng), 0.45 * z * u(rng), z);
    t.edge_points.push_back(p);
    t.edge_weights.push_back(0.5 + 0.5 * std::fabs(u(rng)));
    t.edge_orientation.push_back(static_cast<uint8_t>(i % 2));
    t.nid_points.push_back(p);
    // Intensity tied to the grey level at the point (plus noise): NID well below 1.
    const double uu = 100 * p.x() / p.z() + 80, vv = 100 * p.y() / p.z() + 60;
    const double g = 0.5 + 0.45 * std::sin(uu / 10.0 + 0.3) * std::sin(vv / 8.0);
    t.nid_intensity.push_back(static_cast<float>(std::clamp(g + 0.05 * u(rng), 0.0, 1.0)));
  }
  return t;
}

/// Compares a cost function's Jacobian at xi with central differences of its residuals.
void expect_jacobian_matches(const ceres::CostFunction& cost,
                             const double* xi,
                             double step,
                             double tolerance) {
  const int m = cost.num_residuals();
  std::vector<double> r(static_cast<size_t>(m)), jac(static_cast<size_t>(m) * 6);
  const double* params[] = {xi};
  double* jacobians[] = {jac.data()};
  ASSERT_TRUE(cost.Evaluate(params, r.data(), jacobians));
  double max_abs = 0.0;
  for (double j : jac) max_abs = std::max(max_abs, std::fabs(j));
  ASSERT_GT(max_abs, 1e-6);  // the test is not vacuous
  for (int k = 0; k < 6; ++k) {
    double plus[6], minus[6];
    std::copy(xi, xi + 6, plus);
    std::copy(xi, xi + 6, minus);
    plus[k] += step;
    minus[k] -= step;
    std::vector<double> rp(static_cast<size_t>(m)), rm(static_cast<size_t>(m));
    const double* pp[] = {plus};
    const double* pm[] = {minus};
    ASSERT_TRUE(cost.Evaluate(pp, rp.data(), nullptr));
    ASSERT_TRUE(cost.Evaluate(pm, rm.data(), nullptr));
    for (int i = 0; i < m; ++i) {
      const double numeric = (rp[static_cast<size_t>(i)] - rm[static_cast<size_t>(i)]) / (2 * step);
      EXPECT_NEAR(jac[static_cast<size_t>(i) * 6 + static_cast<size_t>(k)], numeric,
                  tolerance * std::max(1.0, std::fabs(numeric)))
          << "residual " << i << ", parameter " << k;
    }
  }
}

TEST(ObjectivesTest, EdgeGradientMatchesCentralDifferences) {
  const auto level = smooth_level();
  const auto terms = random_terms(level, 40);
  const auto cost = refine::make_edge_cost(terms, 0.7);
  const double xi[6] = {0.01, -0.02, 0.03, 0.002, -0.001, 0.003};
  expect_jacobian_matches(*cost, xi, 1e-6, 1e-4);
}

TEST(ObjectivesTest, GradientsAtZeroMatchCentralDifferences) {
  // Every solve starts at xi = 0, where the rotation takes its small-angle form.
  const auto level = smooth_level();
  const double xi[6] = {0, 0, 0, 0, 0, 0};
  expect_jacobian_matches(*refine::make_edge_cost(random_terms(level, 40), 0.7), xi, 1e-6, 1e-4);
  expect_jacobian_matches(*refine::make_nid_cost(random_terms(level, 400), 16, 1.0), xi, 1e-6,
                          1e-3);
}

TEST(ObjectivesTest, ResidualsAtAnUpdateAreThoseOfThePointsMovedByIt) {
  // The residuals at xi equal those at 0 of the points moved by exp(xi) (refine/update.h).
  const auto level = smooth_level();
  const auto terms = random_terms(level, 60);
  refine::Vector6d xi;
  xi << 0.04, -0.03, 0.05, 0.02, -0.015, 0.03;
  refine::FrameTerms moved = terms;
  const geometry::Pose T = refine::apply_update(xi, geometry::Pose::Identity());
  for (auto& p : moved.edge_points) p = T * p;
  for (auto& p : moved.nid_points) p = T * p;
  const double zero[6] = {0, 0, 0, 0, 0, 0};
  for (const bool edges : {true, false}) {
    const auto at_xi =
        edges ? refine::make_edge_cost(terms, 0.7) : refine::make_nid_cost(terms, 16, 1.0);
    const auto at_zero =
        edges ? refine::make_edge_cost(moved, 0.7) : refine::make_nid_cost(moved, 16, 1.0);
    const int m = at_xi->num_residuals();
    std::vector<double> a(static_cast<size_t>(m)), b(static_cast<size_t>(m));
    const double* pa[] = {xi.data()};
    const double* pb[] = {zero};
    ASSERT_TRUE(at_xi->Evaluate(pa, a.data(), nullptr));
    ASSERT_TRUE(at_zero->Evaluate(pb, b.data(), nullptr));
    for (int i = 0; i < m; ++i)
      EXPECT_NEAR(a[static_cast<size_t>(i)], b[static_cast<size_t>(i)], 1e-9);
  }
}

TEST(ObjectivesTest, NidGradientMatchesCentralDifferences) {
  const auto level = smooth_level();
  const auto terms = random_terms(level, 400);
  const auto cost = refine::make_nid_cost(terms, 16, 1.0);
  const double xi[6] = {0.01, -0.02, 0.03, 0.002, -0.001, 0.003};
  expect_jacobian_matches(*cost, xi, 1e-6, 1e-3);
}

TEST(ObjectivesTest, GradientsThroughEveryLensModelMatchCentralDifferences) {
  // A lens model is differentiated with respect to the point alone, and that Jacobian chained
  // onto the update's derivatives (objectives_impl.h): both residuals, every model.
  using camera::Camera;
  using camera::LensModel;
  const auto level = smooth_level();
  const std::vector<Camera> lenses = {
      Camera::make(LensModel::kRadtan, 160, 120, 100, 100, 80, 60, {-0.3, 0.1, 1e-3, -5e-4}),
      Camera::make(LensModel::kRadtan, 160, 120, 100, 100, 80, 60,
                   {0.5, 0.05, 5e-4, -3e-4, 0.001, 0.85, 0.15, 0.01}),
      Camera::make(LensModel::kEquidistant, 160, 120, 70, 70, 80, 60, {0.02, -0.01, 0.002, 0}),
      Camera::make(LensModel::kOmni, 160, 120, 180, 180, 80, 60, {0.9, -0.1, 0.02, 1e-3, 5e-4}),
      Camera::make(LensModel::kDoubleSphere, 160, 120, 60, 60, 80, 60, {-0.2, 0.6}),
  };
  const double xi[6] = {0.01, -0.02, 0.03, 0.002, -0.001, 0.003};
  for (const Camera& lens : lenses) {
    SCOPED_TRACE(camera::to_string(lens.model()));
    auto terms = random_terms(level, 400);
    terms.camera = lens;
    expect_jacobian_matches(*refine::make_edge_cost(terms, 0.7), xi, 1e-6, 1e-4);
    expect_jacobian_matches(*refine::make_nid_cost(terms, 16, 1.0), xi, 1e-6, 1e-3);
  }
}

/// The closed-form cost's residuals equal the automatic one's (to the bit where the compiler
/// contracts no multiply-add), and its Jacobian agrees to rounding.
void expect_closed_form_matches_automatic(const ceres::CostFunction& closed,
                                          const ceres::CostFunction& automatic,
                                          const double* xi) {
  const int m = closed.num_residuals();
  ASSERT_EQ(m, automatic.num_residuals());
  std::vector<double> rc(static_cast<size_t>(m)), ra(rc.size()), jc(6 * rc.size()), ja(jc.size());
  const double* parameters[] = {xi};
  double* jcp[] = {jc.data()};
  double* jap[] = {ja.data()};
  ASSERT_TRUE(closed.Evaluate(parameters, rc.data(), jcp));
  ASSERT_TRUE(automatic.Evaluate(parameters, ra.data(), jap));
  double largest = 0;
  for (const double d : ja) largest = std::max(largest, std::abs(d));
  ASSERT_GT(largest, 1e-6);  // the Jacobian is not trivially zero
  for (size_t i = 0; i < rc.size(); ++i) {
#ifdef __FP_FAST_FMA
    EXPECT_NEAR(rc[i], ra[i], 1e-14 * (1 + std::abs(ra[i]))) << i;
#else
    EXPECT_EQ(rc[i], ra[i]) << i;
#endif
  }
  for (size_t k = 0; k < jc.size(); ++k) EXPECT_NEAR(jc[k], ja[k], 1e-9 * largest) << k;
  std::vector<double> value_only(rc.size());
  ASSERT_TRUE(closed.Evaluate(parameters, value_only.data(), nullptr));
  for (size_t i = 0; i < rc.size(); ++i) EXPECT_NEAR(value_only[i], ra[i], 1e-12) << i;
}

TEST(ObjectivesTest, JacobiansInClosedFormAreTheAutomaticOnesWithTheSameValues) {
  // Both residuals in closed form against ceres::AutoDiffCostFunction of the same functors,
  // through every lens model, at zero and away from it.
  using camera::Camera;
  using camera::LensModel;
  const auto level = smooth_level();
  const std::vector<Camera> lenses = {
      random_terms(level, 1).camera,
      Camera::make(LensModel::kRadtan, 160, 120, 100, 100, 80, 60, {-0.3, 0.1, 1e-3, -5e-4}),
      Camera::make(LensModel::kEquidistant, 160, 120, 70, 70, 80, 60, {0.02, -0.01, 0.002, 0}),
      Camera::make(LensModel::kOmni, 160, 120, 180, 180, 80, 60, {0.9, -0.1, 0.02, 1e-3, 5e-4}),
      Camera::make(LensModel::kDoubleSphere, 160, 120, 60, 60, 80, 60, {-0.2, 0.6}),
  };
  for (const Camera& lens : lenses) {
    SCOPED_TRACE(camera::to_string(lens.model()));
    auto terms = random_terms(level, 400);
    terms.camera = lens;
    const auto edges = refine::make_edge_cost(terms, 0.7);
    const auto edges_auto = refine::make_edge_cost_autodiff(terms, 0.7);
    const auto nid = refine::make_nid_cost(terms, 16, 0.8);
    const auto nid_auto = refine::make_nid_cost_autodiff(terms, 16, 0.8);
    for (const double s : {0.0, 1.0, -2.0, 0.37, -0.81, 1.6, 2.9, -3.3}) {
      const double xi[6] = {0.01 * s, -0.02 * s, 0.03 * s, 0.002 * s, -0.001 * s, 0.003 * s};
      expect_closed_form_matches_automatic(*edges, *edges_auto, xi);
      expect_closed_form_matches_automatic(*nid, *nid_auto, xi);
    }
  }
}

TEST(ObjectivesTest, NidIsLowForDependentAndHighForIndependentValues) {
  const auto level = smooth_level();
  auto terms = random_terms(level, 2000);
  const double dependent = refine::nid(terms, 16);
  std::mt19937 rng(1);
  std::shuffle(terms.nid_intensity.begin(), terms.nid_intensity.end(), rng);
  const double independent = refine::nid(terms, 16);
  EXPECT_LT(dependent, 0.8);
  EXPECT_GT(independent, 0.95);
  EXPECT_LE(independent, 1.0);
}

TEST(ObjectivesTest, EdgeAlignmentIsTheWeightedMeanField) {
  refine::ImageLevel level;
  for (auto* m : {&level.edge_field[0], &level.edge_field[1], &level.grey}) {
    *m = cv::Mat(10, 10, CV_32F, cv::Scalar(0.25));
  }
  level.edge_field[1] = cv::Mat(10, 10, CV_32F, cv::Scalar(0.75));
  refine::FrameTerms t;
  t.level = &level;
  Eigen::Matrix3d K;
  K << 10, 0, 5, 0, 10, 5, 0, 0, 1;
  t.camera = camera::Camera::pinhole(K, 10, 10);
  t.edge_points = {{0, 0, 5}, {0.1, 0.1, 5}, {100, 0, 1}};  // the last leaves the image
  t.edge_weights = {1.0, 3.0, 5.0};
  t.edge_orientation = {0, 1, 0};
  EXPECT_NEAR(refine::edge_alignment(t), (0.25 * 1 + 0.75 * 3) / 4.0, 1e-6);
}

TEST(ObjectivesTest, BicubicMapIsCeresBicubicInterpolatorToTheBit) {
  // Inside the map, on its border rows and columns and beyond them (clamped), on pixel centres
  // and between them: the value, both derivatives and a Jet's parts equal Ceres' exactly.
  const refine::ImageLevel level = smooth_level();
  const cv::Mat& m = level.grey;
  const ceres::Grid2D<float, 1> grid(m.ptr<float>(), 0, m.rows, 0, m.cols);
  const ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>> ceres_map(grid);
  const refine::BicubicMap map(m);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> row(-3.0, m.rows + 2.0), col(-3.0, m.cols + 2.0);
  int inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const double r = i < 100 ? std::floor(row(rng)) : row(rng);
    const double c = i < 100 ? std::floor(col(rng)) : col(rng);
    inside += r >= 1 && r < m.rows - 2 && c >= 1 && c < m.cols - 2;
    double f = 0, dr = 0, dc = 0, f_ceres = 0, dr_ceres = 0, dc_ceres = 0;
    map.evaluate(r, c, &f, &dr, &dc);
    ceres_map.Evaluate(r, c, &f_ceres, &dr_ceres, &dc_ceres);
    ASSERT_EQ(f, f_ceres) << r << ", " << c;
    ASSERT_EQ(dr, dr_ceres) << r << ", " << c;
    ASSERT_EQ(dc, dc_ceres) << r << ", " << c;
    double value_only = -1;
    map.Evaluate(r, c, &value_only);
    ASSERT_EQ(value_only, f_ceres);
    using Jet = ceres::Jet<double, 2>;
    Jet fj, fj_ceres;
    map.Evaluate(Jet(r, 0), Jet(c, 1), &fj);
    ceres_map.Evaluate(Jet(r, 0), Jet(c, 1), &fj_ceres);
    ASSERT_EQ(fj.a, fj_ceres.a);
    ASSERT_EQ(fj.v[0], fj_ceres.v[0]);
    ASSERT_EQ(fj.v[1], fj_ceres.v[1]);
  }
  EXPECT_GT(inside, 10000);
  EXPECT_LT(inside, 19000);  // the clamped border is exercised too
}

TEST(ObjectivesTest, ParsesObjectiveNames) {
  EXPECT_EQ(refine::parse_objective("nid"), refine::Objective::kNid);
  EXPECT_EQ(refine::objective_name(refine::parse_objective("both")), "both");
  EXPECT_THROW(refine::parse_objective("mi"), ConfigError);
}

}  // namespace
}  // namespace calibformer
