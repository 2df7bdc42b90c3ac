#include "calibformer/geometry/perturbation.h"

#include <cmath>

#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "calibformer/core/units.h"

namespace calibformer::geometry {
namespace {}

TEST(PerturbationTest, EulerSamplerIsPerAxisUniformWithinBounds) {
  PerturbationRange range;
  range.max_translation_m = 0.25;
  range.max_rotation_rad = 10 * kDegToRad;
  const int n = 20000;
  Eigen::Vector3d sum_e = Eigen::Vector3d::Zero(), sum_e2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_t2 = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const Pose dt = sample_perturbation(range, 11, static_cast<uint64_t>(i));
    const Eigen::Vector3d e = euler_from_rotation(dt.linear());
    const Eigen::Vector3d t = dt.translation();
    ASSERT_LE(e.cwiseAbs().maxCoeff(), range.max_rotation_rad + 1e-12);
    ASSERT_LE(t.cwiseAbs().maxCoeff(), range.max_translation_m);
    sum_e += e;
    sum_e2 += e.cwiseProduct(e);
    sum_t2 += t.cwiseProduct(t);
  }
  const double r = range.max_rotation_rad, tt = range.max_translation_m;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(sum_e[k] / n, 0.0, 0.01 * r);
    EXPECT_NEAR(sum_e2[k] / n, r * r / 3, 0.03 * r * r / 3);  // variance of U[-r, r]
    EXPECT_NEAR(sum_t2[k] / n, tt * tt / 3, 0.03 * tt * tt / 3);
  }
}

TEST(PerturbationTest, KeyedAndReproducible) {
  const PerturbationRange range;
  const Pose a = sample_perturbation(range, 5, 10, 3);
  EXPECT_TRUE(a.isApprox(sample_perturbation(range, 5, 10, 3), 0.0));
  EXPECT_FALSE(a.isApprox(sample_perturbation(range, 5, 10, 4), 1e-6));
  EXPECT_FALSE(a.isApprox(sample_perturbation(range, 6, 10, 3), 1e-6));
}

TEST(PerturbationTest, AxisAngleSamplerBoundsAndIsotropy) {
  PerturbationRange range;
  range.kind = PerturbationKind::kAxisAngle;
  range.max_rotation_rad = 5 * kDegToRad;
  range.max_translation_m = 0.5;
  Eigen::Vector3d axis_sum = Eigen::Vector3d::Zero();
  double angle_sum = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Pose dt = sample_perturbation(range, 1, static_cast<uint64_t>(i));
    const Eigen::Vector3d aa = axis_angle_from_rotation(dt.linear());
    ASSERT_LE(aa.norm(), range.max_rotation_rad + 1e-12);
    ASSERT_LE(dt.translation().norm(), range.max_translation_m + 1e-12);
    angle_sum += aa.norm();
    axis_sum += aa.normalized();
  }
  EXPECT_NEAR(angle_sum / n, range.max_rotation_rad / 2, 0.02 * range.max_rotation_rad);
  EXPECT_LT((axis_sum / n).norm(), 0.03);
}

TEST(PerturbationTest, ValidateNamesTheField) {
  PerturbationRange range;
  range.max_translation_m = -1;
  EXPECT_THROW(range.validate(), ConfigError);
  range.max_translation_m = 20.0;  // cm given as m
  try {
    range.validate();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("max_translation_m = 20, expected a value in [0, 10] m"),
              std::string::npos)
        << e.what();
  }
  range.max_translation_m = 0.1;
  range.max_rotation_rad = 4.0;
  try {
    range.validate();
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("max_rotation"), std::string::npos);
  }
}

}  // namespace calibformer::geometry
