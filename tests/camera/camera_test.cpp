#include "calibformer/camera/camera.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <ceres/jet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"

namespace calibformer {
namespace {

using camera::Camera;
using camera::LensModel;
using ::testing::AllOf;
using ::testing::HasSubstr;

/// Round trips reach the pixel to this; beyond 1000 px from the principal point (pinhole and
/// radtan near 90 deg) it is relative, as double precision there is 1e-16 of the coordinate.
constexpr double kPixelTol = 1e-9;

// The cameras under test, with published or realistic parameters.

/// KITTI raw (unrectified) intrinsics with KITTI-strength plumb_bob distortion.
Camera kitti_radtan() {
  return Camera::make(LensModel::kRadtan, 1392, 512, 984.2439, 980.8141, 690.0, 233.1966,
                      {-0.37, 0.16, 1e-3, -5e-4, -0.03});
}

/// An OpenCV rational_polynomial (8 coefficients) wide-angle calibration.
Camera rational_radtan() {
  return Camera::make(LensModel::kRadtan, 1280, 960, 600.0, 601.5, 641.2, 478.9,
                      {0.5, 0.05, 5e-4, -3e-4, 0.001, 0.85, 0.15, 0.01});
}

/// TUM-VI's 195-deg lens coefficients (Kannala-Brandt) on a 1280x960 sensor; valid to 180 deg
/// off the axis, and its 180-deg image circle fits the image.
Camera wide_equidistant() {
  return Camera::make(LensModel::kEquidistant, 1280, 960, 300.0, 300.0, 639.5, 479.5,
                      {0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202,
                       0.00020293673591811182});
}

/// An equidistant lens whose theta_d turns at 149 deg: its image circle lies inside the image.
Camera folding_equidistant() {
  return Camera::make(LensModel::kEquidistant, 1280, 960, 380.0, 380.0, 640.3, 478.2,
                      {-0.04, 0.002, -3e-4, 0.0});
}

/// KITTI-360 image_02.yaml (Mei): valid to 116.9 deg, where xi > 1 folds the sphere.
Camera kitti360_omni() {
  return Camera::make(LensModel::kOmni, 1400, 1400, 1.3363e+03, 1.3357e+03, 7.1694e+02, 7.0576e+02,
                      {2.2134, 1.6798e-02, 1.6548, 4.2223e-04, 4.2462e-04});
}

/// A 183-deg Mei lens (xi < 1) whose radial distortion turns at the edge of its image circle.
Camera omni_180() {
  return Camera::make(LensModel::kOmni, 1280, 960, 640.0, 640.0, 639.5, 479.5,
                      {0.9, -0.3, 0.02, 2e-4, -1e-4});
}

/// Usenko et al. 2018's table values for the BF2M2020S23 lens.
Camera double_sphere() {
  return Camera::make(LensModel::kDoubleSphere, 1280, 960, 313.0, 313.0, 639.5, 479.5,
                      {-0.2, 0.59});
}

/// KITTI's rectified P2 intrinsics, with a little skew so that it is exercised.
Camera kitti_pinhole() {
  Eigen::Matrix3d k;
  k << 721.5377, 0.05, 609.5593, 0, 721.5377, 172.854, 0, 0, 1;
  return Camera::pinhole(k, 1242, 375);
}

struct NamedCamera {
  std::string name;
  Camera cam;
};

void PrintTo(const NamedCamera& c, std::ostream* os) { *os << c.name; }

std::vector<NamedCamera> all_cameras() {
  return {{"KittiPinhole", kitti_pinhole()},
          {"KittiRadtan", kitti_radtan()},
          {"RationalRadtan", rational_radtan()},
          {"WideEquidistant", wide_equidistant()},
          {"FoldingEquidistant", folding_equidistant()},
          {"Kitti360Omni", kitti360_omni()},
          {"Omni180", omni_180()},
          {"DoubleSphere", double_sphere()}};
}

// Sampling helpers.

/// The unit direction at angle theta off the optical axis and azimuth phi.
Eigen::Vector3d direction(double theta, double phi) {
  return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

/// Directions uniform over the cap up to `limit` off the axis, then rings of azimuths at
/// limit (1 - 10^-j), j = 1..6, to reach close to the edge of the field of view.
std::vector<Eigen::Vector3d> directions_within(double limit, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Vector3d> dirs = {{0, 0, 1}};
  const double cos_limit = std::cos(limit);
  for (int i = 0; i < count; ++i) {
    const double cos_theta = 1.0 - unit(rng) * (1.0 - cos_limit);
    dirs.push_back(direction(std::acos(cos_theta), 2 * M_PI * unit(rng)));
  }
  for (int j = 1; j <= 6; ++j) {
    for (int a = 0; a < 24; ++a) {
      dirs.push_back(direction(limit * (1 - std::pow(10.0, -j)), (a + 0.3) * M_PI / 12));
    }
  }
  return dirs;
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// Pixels on a grid over the image, its last row and column on the image border.
std::vector<Eigen::Vector2d> image_grid(const Camera& cam, int step) {
  std::vector<Eigen::Vector2d> pixels;
  const double u_end = cam.width() - 0.5 - 1e-9, v_end = cam.height() - 0.5 - 1e-9;
  for (double v = -0.5;; v = std::min(v + step, v_end)) {
    for (double u = -0.5;; u = std::min(u + step, u_end)) {
      pixels.emplace_back(u, v);
      if (u == u_end) break;
    }
    if (v == v_end) break;
  }
  return pixels;
}

double pixel_tol(const Camera& cam, const Eigen::Vector2d& uv) {
  const double off_centre = std::hypot(uv.x() - cam.cx(), uv.y() - cam.cy());
  return kPixelTol * std::max(1.0, off_centre / 1000.0);
}

/// Central differences of project() at p, step h.
Eigen::Matrix<double, 2, 3> numeric_jacobian(const Camera& cam,
                                             const Eigen::Vector3d& p,
                                             double h) {
  Eigen::Matrix<double, 2, 3> j;
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d plus = p, minus = p;
    plus(c) += h;
    minus(c) -= h;
    Eigen::Vector2d up, um;
    EXPECT_TRUE(cam.project(plus, &up) && cam.project(minus, &um));
    j.col(c) = (up - um) / (2 * h);
  }
  return j;
}

/// The message of the ConfigError that f throws, or "" (a test failure) when it throws none.
std::string config_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return "";
}

// Properties every model must have.

class CameraModelTest : public ::testing::TestWithParam<NamedCamera> {
 protected:
  const Camera& cam() const { return GetParam().cam; }
  /// Up to where the samples go: pinhole and radtan stop at 89 deg, where pixels are still
  /// representable, the others at their limit.
  double sample_limit() const {
    return cam().model() == LensModel::kPinhole ? 89 * kDegToRad : cam().max_angle_rad();
  }
};

TEST_P(CameraModelTest, ProjectThenUnprojectReturnsTheRay) {
  int checked = 0;
  for (const Eigen::Vector3d& dir : directions_within(sample_limit(), 4000, 1)) {
    const Eigen::Vector3d p = (2.0 + 30.0 * std::abs(dir.y())) * dir;
    Eigen::Vector2d uv, uv2;
    Eigen::Vector3d ray;
    ASSERT_TRUE(cam().project(p, &uv)) << dir.transpose();
    ASSERT_TRUE(cam().unproject(uv, &ray)) << dir.transpose() << " -> " << uv.transpose();
    EXPECT_NEAR(ray.norm(), 1.0, 1e-14);
    EXPECT_LT(angle_between(ray, p), 1e-9) << dir.transpose() << " -> " << uv.transpose();
    ASSERT_TRUE(cam().project(ray, &uv2));
    EXPECT_LT((uv2 - uv).norm(), pixel_tol(cam(), uv)) << dir.transpose();
    ++checked;
  }
  EXPECT_EQ(checked, 4001 + 6 * 24);
}

TEST_P(CameraModelTest, UnprojectThenProjectReturnsThePixel) {
  int with_ray = 0, total = 0;
  for (const Eigen::Vector2d& uv : image_grid(cam(), 7)) {
    ++total;
    Eigen::Vector3d ray;
    if (!cam().unproject(uv, &ray)) continue;
    ++with_ray;
    Eigen::Vector2d uv2;
    ASSERT_TRUE(cam().project(ray, &uv2)) << uv.transpose();
    EXPECT_LT((uv2 - uv).norm(), kPixelTol) << uv.transpose() << " -> " << uv2.transpose();
  }
  // Only the fisheye corners beyond their image circles have no ray.
  EXPECT_GT(with_ray, total / 2);
}

TEST_P(CameraModelTest, JacobianMatchesCentralDifferences) {
  for (const Eigen::Vector3d& dir : directions_within(0.98 * sample_limit(), 300, 2)) {
    const Eigen::Vector3d p = 5.0 * dir;
    Eigen::Vector2d uv, uv_plain;
    Eigen::Matrix<double, 2, 3> j;
    ASSERT_TRUE(cam().project(p, &uv, &j));
    ASSERT_TRUE(cam().project(p, &uv_plain));
    EXPECT_LT((uv - uv_plain).norm(), pixel_tol(cam(), uv));  // Jets round differently
    const Eigen::Matrix<double, 2, 3> numeric = numeric_jacobian(cam(), p, 1e-5 * p.norm());
    EXPECT_LT((j - numeric).norm(), 1e-6 * j.norm()) << dir.transpose() << "\n"
                                                     << j << "\n"
                                                     << numeric;
  }
}

TEST_P(CameraModelTest, JetProjectionIsTheJacobianChainedOntoThePointsDerivatives) {
  // A Jet of 6 (the refinement's) carries d uv / d p times p's derivatives, whether the model
  // is differentiated on Jets or in closed form (has_closed_form).
  using Jet = ceres::Jet<double, 6>;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const Eigen::Vector3d& dir : directions_within(0.98 * sample_limit(), 100, 5)) {
    const Eigen::Vector3d p = 5.0 * dir;
    Eigen::Matrix<double, 3, 6> dp;
    for (int i = 0; i < dp.size(); ++i) dp(i) = u(rng);
    Jet pj[3], uvj[2];
    for (int r = 0; r < 3; ++r) {
      pj[r] = Jet(p(r));
      pj[r].v = dp.row(r).transpose();
    }
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> j;
    ASSERT_TRUE(cam().project(p, &uv, &j));
    ASSERT_TRUE(cam().project(pj, uvj));
    const Eigen::Matrix<double, 2, 6> expected = j * dp;
    for (int r = 0; r < 2; ++r) {
      EXPECT_LT(std::abs(uvj[r].a - uv(r)), pixel_tol(cam(), uv));
      EXPECT_LT((uvj[r].v.transpose() - expected.row(r)).norm(), 1e-9 * (1 + expected.norm()));
    }
  }
}

TEST_P(CameraModelTest, UnprojectJetDerivativesMatchCentralDifferences) {
  using Jet = ceres::Jet<double, 2>;
  const double h = 1e-4;  // px
  for (const Eigen::Vector3d& dir : directions_within(0.98 * sample_limit(), 300, 3)) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam().project(dir, &uv));
    const Jet uv_jet[2] = {Jet(uv.x(), 0), Jet(uv.y(), 1)};
    Jet ray_jet[3];
    ASSERT_TRUE(cam().unproject(uv_jet, ray_jet));
    Eigen::Matrix<double, 3, 2> analytic, numeric;
    for (int r = 0; r < 3; ++r) analytic.row(r) = ray_jet[r].v.transpose();
    for (int c = 0; c < 2; ++c) {
      Eigen::Vector2d plus = uv, minus = uv;
      plus(c) += h;
      minus(c) -= h;
      Eigen::Vector3d ray_plus, ray_minus;
      ASSERT_TRUE(cam().unproject(plus, &ray_plus) && cam().unproject(minus, &ray_minus));
      numeric.col(c) = (ray_plus - ray_minus) / (2 * h);
    }
    EXPECT_LT((analytic - numeric).norm(), 1e-6 * analytic.norm()) << uv.transpose();
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(ray_jet[r].a, dir(r), 1e-9);
  }
}

TEST_P(CameraModelTest, RejectsPointsOutsideTheFieldOfView) {
  Eigen::Vector2d uv;
  EXPECT_FALSE(cam().project(Eigen::Vector3d(0, 0, 0), &uv));
  EXPECT_FALSE(cam().project(Eigen::Vector3d(0, 0, -3), &uv));  // straight behind
  EXPECT_FALSE(cam().in_field_of_view(Eigen::Vector3d(0, 0, -3)));
  const double limit = cam().max_angle_rad();
  for (int a = 0; a < 36; ++a) {
    const double phi = a * 10 * kDegToRad;
    EXPECT_TRUE(cam().in_field_of_view(4.0 * direction(limit * (1 - 1e-9), phi)));
    if (limit >= M_PI) continue;
    for (const double beyond : {limit + 1e-7, limit + 0.5 * (M_PI - limit)}) {
      const Eigen::Vector3d p = 4.0 * direction(beyond, phi);
      EXPECT_FALSE(cam().project(p, &uv))
          << beyond / kDegToRad << " deg, azimuth " << phi / kDegToRad;
      EXPECT_FALSE(cam().in_field_of_view(p));
      Eigen::Matrix<double, 2, 3> j;
      EXPECT_FALSE(cam().project(p, &uv, &j));
    }
  }
}

TEST_P(CameraModelTest, ProjectToImageAppliesTheImageBounds) {
  // The same lens on a third of the sensor (its top-left), so that some points fall outside.
  const Camera& c = cam();
  const Camera cropped = Camera::make(c.model(), c.width() / 3, c.height() / 3, c.fx(), c.fy(),
                                      c.cx(), c.cy(), c.coeffs(), c.skew());
  int inside = 0, outside = 0;
  for (const Eigen::Vector3d& dir : directions_within(0.999 * sample_limit(), 2000, 4)) {
    for (const Camera* camera : {&c, &cropped}) {
      Eigen::Vector2d uv, uv_image;
      ASSERT_TRUE(camera->project(dir, &uv));
      const bool in = camera->project_to_image(dir, &uv_image);
      EXPECT_EQ(in, camera->in_image(uv.x(), uv.y()));
      (in ? inside : outside)++;
    }
  }
  EXPECT_GT(inside, 0);
  EXPECT_GT(outside, 0);
  EXPECT_FALSE(c.in_image(-0.5 - 1e-12, 10));
  EXPECT_TRUE(c.in_image(-0.5, -0.5));
  EXPECT_FALSE(c.in_image(c.width() - 0.5, 10));
  EXPECT_TRUE(c.in_image(c.width() - 0.5 - 1e-9, c.height() - 0.5 - 1e-9));
}

TEST_P(CameraModelTest, ImageAngleBoundsEveryPixelAndNothingBeyondItLandsInTheImage) {
  const Camera& c = cam();
  const Camera cropped = Camera::make(c.model(), c.width() / 3, c.height() / 3, c.fx(), c.fy(),
                                      c.cx(), c.cy(), c.coeffs(), c.skew());
  for (const Camera* camera : {&c, &cropped}) {
    const double bound = camera->image_angle_rad();
    ASSERT_LE(bound, camera->max_angle_rad());
    double widest = 0.0;
    for (const Eigen::Vector2d& uv : image_grid(*camera, 7)) {
      Eigen::Vector3d ray;
      if (!camera->unproject(uv, &ray)) continue;
      widest = std::max(widest, angle_between(ray, Eigen::Vector3d::UnitZ()));
    }
    EXPECT_LE(widest, bound + 1e-9);
    const size_t p1 = c.model() == LensModel::kOmni ? 3 : 2;  // omni's coefficients start at xi
    const bool tangential = (c.model() == LensModel::kRadtan || c.model() == LensModel::kOmni) &&
                            (c.coeffs()[p1] != 0.0 || c.coeffs()[p1 + 1] != 0.0);
    if (tangential) {
      EXPECT_EQ(bound, camera->max_angle_rad());  // no symmetric bound is claimed
      continue;
    }
    if (bound < camera->max_angle_rad()) {
      EXPECT_NEAR(widest, bound, 1e-9);  // a corner's angle
    }
    for (int a = 0; a < 72; ++a) {
      for (const double f : {1e-7, 0.3, 0.99}) {
        const double angle = bound + 1e-7 + f * (camera->max_angle_rad() - bound - 1e-7);
        Eigen::Vector2d uv;
        EXPECT_FALSE(camera->project_to_image(3.0 * direction(angle, a * 5 * kDegToRad), &uv))
            << angle / kDegToRad << " deg, azimuth " << a * 5;
      }
    }
  }
}

TEST_P(CameraModelTest, ScaledMatchesProjectingAndScalingByHand) {
  const int w = cam().width() / 2, h = cam().height() / 4;
  const double sx = static_cast<double>(w) / cam().width();
  const double sy = static_cast<double>(h) / cam().height();
  const Camera small = cam().scaled(sx, sy, w, h);
  EXPECT_EQ(small.width(), w);
  EXPECT_EQ(small.height(), h);
  EXPECT_EQ(small.coeffs(), cam().coeffs());
  EXPECT_DOUBLE_EQ(small.max_angle_rad(), cam().max_angle_rad());
  for (const Eigen::Vector3d& dir : directions_within(0.9 * sample_limit(), 200, 5)) {
    Eigen::Vector2d uv, uv_small;
    ASSERT_TRUE(cam().project(dir, &uv));
    ASSERT_TRUE(small.project(dir, &uv_small));
    EXPECT_NEAR(uv_small.x(), sx * (uv.x() + 0.5) - 0.5, 1e-9 * std::max(1.0, uv.norm()));
    EXPECT_NEAR(uv_small.y(), sy * (uv.y() + 0.5) - 0.5, 1e-9 * std::max(1.0, uv.norm()));
  }
  // The image corner (-0.5, -0.5) stays the corner.
  Eigen::Vector3d corner_ray, small_corner_ray;
  if (cam().unproject(Eigen::Vector2d(-0.5, -0.5), &corner_ray)) {
    ASSERT_TRUE(small.unproject(Eigen::Vector2d(-0.5, -0.5), &small_corner_ray));
    EXPECT_LT(angle_between(corner_ray, small_corner_ray), 1e-12);
  }
}

TEST_P(CameraModelTest, EqualityComparesEveryParameter) {
  const Camera& c = cam();
  const Camera copy = c;
  EXPECT_TRUE(copy == c);
  EXPECT_FALSE(copy != c);
  const auto remade = [&c](double dfx, int dw, double dcoeff) {
    std::vector<double> coeffs = c.coeffs();
    if (!coeffs.empty()) coeffs.back() += dcoeff;
    return Camera::make(c.model(), c.width() + dw, c.height(), c.fx() + dfx, c.fy(), c.cx(), c.cy(),
                        coeffs, c.skew());
  };
  EXPECT_EQ(remade(0, 0, 0), c);
  EXPECT_NE(remade(1e-9, 0, 0), c);
  EXPECT_NE(remade(0, 2, 0), c);
  if (!c.coeffs().empty()) {
    EXPECT_NE(remade(0, 0, 1e-6), c);
  }
  EXPECT_NE(c.scaled(1.0, 1.0, c.width(), c.height() + 1), c);
}

TEST_P(CameraModelTest, DescribeNamesModelSizeAndIntrinsics) {
  const std::string text = cam().describe();
  EXPECT_THAT(text, AllOf(HasSubstr(camera::to_string(cam().model())),
                          HasSubstr(str(cam().width(), "x", cam().height())),
                          HasSubstr(str("fx=", cam().fx())), HasSubstr(str("cy=", cam().cy()))));
}

INSTANTIATE_TEST_SUITE_P(AllModels,
                         CameraModelTest,
                         ::testing::ValuesIn(all_cameras()),
                         [](const ::testing::TestParamInfo<NamedCamera>& param_info) {
                           return param_info.param.name;
                         });

// Agreement with OpenCV's implementations of the same models.

std::vector<cv::Point3d> cv_points(const std::vector<Eigen::Vector3d>& dirs) {
  std::vector<cv::Point3d> points;
  for (const Eigen::Vector3d& d : dirs) points.emplace_back(3 * d.x(), 3 * d.y(), 3 * d.z());
  return points;
}

void expect_matches(const Camera& cam,
                    const std::vector<cv::Point3d>& points,
                    const std::vector<cv::Point2d>& expected) {
  ASSERT_EQ(points.size(), expected.size());
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.project(Eigen::Vector3d(points[i].x, points[i].y, points[i].z), &uv));
    EXPECT_NEAR(uv.x(), expected[i].x, 1e-6) << points[i];
    EXPECT_NEAR(uv.y(), expected[i].y, 1e-6) << points[i];
  }
}

TEST(CameraOpenCvTest, RadtanMatchesProjectPoints) {
  for (const Camera& cam : {kitti_radtan(), rational_radtan()}) {
    const auto points = cv_points(directions_within(cam.max_angle_rad(), 2000, 6));
    const cv::Matx33d k(cam.fx(), 0, cam.cx(), 0, cam.fy(), cam.cy(), 0, 0, 1);
    std::vector<cv::Point2d> expected;
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, cam.coeffs(), expected);
    SCOPED_TRACE(cam.describe());
    expect_matches(cam, points, expected);
  }
}

TEST(CameraOpenCvTest, EquidistantMatchesFisheyeProjectPoints) {
  for (const Camera& base : {wide_equidistant(), folding_equidistant()}) {
    const Camera cam = Camera::make(base.model(), base.width(), base.height(), base.fx(), base.fy(),
                                    base.cx(), base.cy(), base.coeffs(), 0.4);
    // OpenCV's formula goes through x / z: defined in front of the camera only.
    const double limit = std::min(cam.max_angle_rad(), 89.9 * kDegToRad);
    const auto points = cv_points(directions_within(limit, 2000, 7));
    const cv::Matx33d k(cam.fx(), cam.skew(), cam.cx(), 0, cam.fy(), cam.cy(), 0, 0, 1);
    const std::vector<double>& c = cam.coeffs();
    std::vector<cv::Point2d> expected;
    cv::fisheye::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k,
                               cv::Vec4d(c[0], c[1], c[2], c[3]), cam.skew() / cam.fx());
    SCOPED_TRACE(cam.describe());
    expect_matches(cam, points, expected);
  }
}

TEST(CameraOpenCvTest, OmniMatchesOmnidirProjectPoints) {
  for (const Camera& base : {kitti360_omni(), omni_180()}) {
    const Camera cam = Camera::make(base.model(), base.width(), base.height(), base.fx(), base.fy(),
                                    base.cx(), base.cy(), base.coeffs(), -0.7);
    const auto points = cv_points(directions_within(cam.max_angle_rad(), 2000, 8));
    const cv::Matx33d k(cam.fx(), cam.skew(), cam.cx(), 0, cam.fy(), cam.cy(), 0, 0, 1);
    const std::vector<double>& c = cam.coeffs();
    std::vector<cv::Point2d> expected;
    cv::omnidir::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c[0],
                               cv::Vec4d(c[1], c[2], c[3], c[4]));
    SCOPED_TRACE(cam.describe());
    expect_matches(cam, points, expected);
  }
}

// Field-of-view limits against closed forms.

TEST(CameraFieldOfViewTest, MatchesClosedForms) {
  // radtan and equidistant with k1 = -0.1 alone turn where 1 - 0.3 x^2 = 0.
  const double turn = 1.0 / std::sqrt(0.3);
  EXPECT_NEAR(Camera::make(LensModel::kRadtan, 640, 480, 500, 500, 320, 240, {-0.1, 0, 0, 0})
                  .max_angle_rad(),
              std::atan(turn), 1e-12);
  EXPECT_NEAR(Camera::make(LensModel::kEquidistant, 640, 480, 300, 300, 320, 240, {-0.1, 0, 0, 0})
                  .max_angle_rad(),
              turn, 1e-12);
  // The rational denominator 1 - 0.5 r^2 vanishes at r^2 = 2 before the map turns.
  EXPECT_NEAR(
      Camera::make(LensModel::kRadtan, 640, 480, 500, 500, 320, 240, {0, 0, 0, 0, 0, -0.5, 0, 0})
          .max_angle_rad(),
      std::atan(std::sqrt(2.0)), 1e-9);
  EXPECT_DOUBLE_EQ(kitti_pinhole().max_angle_rad(), M_PI / 2);
  EXPECT_DOUBLE_EQ(wide_equidistant().max_angle_rad(), M_PI);
  // omni without a radial turn: the fold s_z = -1 / xi.
  EXPECT_NEAR(kitti360_omni().max_angle_rad(), std::acos(-1 / 2.2134), 1e-12);
  // omni with xi < 1 and k1 = -0.3, k2 = 0.02 (no tangential terms, which fold the map
  // earlier): |m| stops at r^2 = (0.9 - sqrt(0.41)) / 0.2.
  const double r = std::sqrt((0.9 - std::sqrt(0.41)) / 0.2), xi = 0.9;
  const double theta =
      Camera::make(LensModel::kOmni, 1280, 960, 640.0, 640.0, 639.5, 479.5, {xi, -0.3, 0.02, 0, 0})
          .max_angle_rad();
  EXPECT_LT(omni_180().max_angle_rad(), theta);
  EXPECT_NEAR(std::sin(theta) / (std::cos(theta) + xi), r, 1e-9);
  EXPECT_GT(theta, M_PI / 2);
  // double sphere: eq. 45, w1 = (1 - alpha) / alpha for alpha > 0.5.
  const double w1 = 0.41 / 0.59, w2 = (w1 - 0.2) / std::sqrt(2 * w1 * -0.2 + 0.04 + 1);
  EXPECT_NEAR(double_sphere().max_angle_rad(), std::acos(-w2), 1e-12);
}

TEST(CameraFieldOfViewTest, PinholeRejectsPointsAtOrBehindTheImagePlane) {
  const Camera cam = kitti_pinhole();
  Eigen::Vector2d uv;
  EXPECT_FALSE(cam.project(Eigen::Vector3d(1, 2, 0), &uv));
  EXPECT_FALSE(cam.project(Eigen::Vector3d(0.1, 0.2, -5), &uv));
  EXPECT_FALSE(cam.project(Eigen::Vector3d(0, 0, -1e-300), &uv));
  ASSERT_TRUE(cam.project(Eigen::Vector3d(0.1, 0.2, 1e-3), &uv));
  EXPECT_NEAR(uv.x(), 721.5377 * 100 + 0.05 * 200 + 609.5593, 1e-9);
  EXPECT_NEAR(uv.y(), 721.5377 * 200 + 172.854, 1e-9);
}

TEST(CameraFieldOfViewTest, UnprojectRejectsPixelsBeyondTheImageCircle) {
  for (const Camera& cam : {folding_equidistant(), kitti360_omni(), omni_180(), double_sphere()}) {
    SCOPED_TRACE(cam.describe());
    // The image circle: where rays at the limit land (the same radius at every azimuth up to
    // tangential distortion, so step well in and out of it).
    for (int a = 0; a < 16; ++a) {
      const double phi = a * M_PI / 8;
      Eigen::Vector2d edge;
      ASSERT_TRUE(cam.project(direction(cam.max_angle_rad() * (1 - 1e-9), phi), &edge));
      const Eigen::Vector2d c(cam.cx(), cam.cy()), out = edge - c;
      Eigen::Vector3d ray;
      EXPECT_TRUE(cam.unproject(c + 0.99 * out, &ray)) << phi;
      EXPECT_FALSE(cam.unproject(c + 1.02 * out, &ray)) << phi;
    }
    Eigen::Vector3d ray;
    EXPECT_FALSE(cam.unproject(Eigen::Vector2d(-0.5, -0.5), &ray));  // a corner
  }
}

TEST(CameraFieldOfViewTest, RadtanUnprojectRejectsPixelsPastTheDistortionTurn) {
  const Camera cam = kitti_radtan();
  Eigen::Vector2d edge;
  ASSERT_TRUE(cam.project(direction(cam.max_angle_rad() * (1 - 1e-9), 0.3), &edge));
  Eigen::Vector3d ray;
  const Eigen::Vector2d c(cam.cx(), cam.cy());
  EXPECT_TRUE(cam.unproject(Eigen::Vector2d(c + 0.99 * (edge - c)), &ray));
  EXPECT_FALSE(cam.unproject(Eigen::Vector2d(c + 1.05 * (edge - c)), &ray));
}

// Factories.

TEST(CameraFactoryTest, RefusesWrongCoefficientCounts) {
  EXPECT_EQ(config_error_of([] {
              Camera::make(LensModel::kRadtan, 640, 480, 500, 500, 320, 240, {1, 2, 3});
            }),
            "camera model radtan: 3 coefficients, expected 4, 5 or 8 (k1 k2 p1 p2 [k3 [k4 k5 "
            "k6]])");
  struct Case {
    LensModel model;
    size_t count;
    std::string expected;
  };
  for (const Case& c : std::vector<Case>{{LensModel::kPinhole, 1, "expected 0"},
                                         {LensModel::kRadtan, 6, "expected 4, 5 or 8"},
                                         {LensModel::kRadtan, 9, "expected 4, 5 or 8"},
                                         {LensModel::kEquidistant, 5, "expected 4 (k1 k2 k3 k4)"},
                                         {LensModel::kOmni, 4, "expected 5 (xi k1 k2 p1 p2)"},
                                         {LensModel::kDoubleSphere, 3, "expected 2 (xi alpha)"},
                                         {LensModel::kDoubleSphere, 0, "expected 2"}}) {
    const std::vector<double> coeffs(c.count, 0.1);
    const std::string message =
        config_error_of([&] { Camera::make(c.model, 640, 480, 500, 500, 320, 240, coeffs); });
    EXPECT_THAT(message,
                AllOf(HasSubstr(str("camera model ", camera::to_string(c.model), ":")),
                      HasSubstr(str(" ", c.count, " coefficient")), HasSubstr(c.expected)));
  }
  for (const size_t count : {4, 5, 8}) {
    EXPECT_NO_THROW(Camera::make(LensModel::kRadtan, 640, 480, 500, 500, 320, 240,
                                 std::vector<double>(count, 0.0)));
  }
}

TEST(CameraFactoryTest, RefusesBadIntrinsicsNamingTheField) {
  const auto make = [](int w, int h, double fx, double fy, double cx, double skew) {
    return [=] {
      Camera::make(LensModel::kEquidistant, w, h, fx, fy, cx, 240, {0, 0, 0, 0}, skew);
    };
  };
  EXPECT_THAT(config_error_of(make(640, 480, 0, 500, 320, 0)),
              AllOf(HasSubstr("equidistant"), HasSubstr("fx must be > 0")));
  EXPECT_THAT(config_error_of(make(640, 480, 500, -1, 320, 0)), HasSubstr("fy must be > 0"));
  EXPECT_THAT(config_error_of(make(0, 480, 500, 500, 320, 0)), HasSubstr("width must be > 0"));
  EXPECT_THAT(config_error_of(make(640, -2, 500, 500, 320, 0)), HasSubstr("height must be > 0"));
  EXPECT_THAT(config_error_of(make(640, 480, 500, 500, NAN, 0)), HasSubstr("cx is not finite"));
  EXPECT_THAT(config_error_of(make(640, 480, INFINITY, 500, 320, 0)),
              HasSubstr("fx is not finite"));
  EXPECT_THAT(config_error_of(make(640, 480, 500, 500, 320, NAN)), HasSubstr("skew is not finite"));
  EXPECT_THAT(config_error_of([] {
                Camera::make(LensModel::kRadtan, 640, 480, 500, 500, 320, 240, {0, 0, NAN, 0});
              }),
              HasSubstr("coefficient p1 is not finite"));
}

TEST(CameraFactoryTest, RefusesCoefficientsOutOfRange) {
  EXPECT_THAT(config_error_of([] {
                Camera::make(LensModel::kOmni, 640, 480, 500, 500, 320, 240, {-0.1, 0, 0, 0, 0});
              }),
              HasSubstr("omni: xi must be in [0, 100]"));
  for (const double alpha : {-0.1, 1.0}) {
    EXPECT_THAT(
        config_error_of([alpha] {
          Camera::make(LensModel::kDoubleSphere, 640, 480, 500, 500, 320, 240, {0.1, alpha});
        }),
        HasSubstr("double_sphere: alpha must be in [0, 1)"));
  }
  EXPECT_THAT(config_error_of([] {
                Camera::make(LensModel::kDoubleSphere, 640, 480, 500, 500, 320, 240, {-1, 0.5});
              }),
              HasSubstr("double_sphere: xi must be in (-1, 1]"));
  EXPECT_NO_THROW(Camera::make(LensModel::kOmni, 640, 480, 500, 500, 320, 240, {0, 0, 0, 0, 0}));
  EXPECT_NO_THROW(Camera::make(LensModel::kDoubleSphere, 640, 480, 500, 500, 320, 240, {1.0, 0.0}));
}

TEST(CameraFactoryTest, PinholeTakesKAndRefusesOtherMatrices) {
  const Camera cam = kitti_pinhole();
  EXPECT_EQ(cam.model(), LensModel::kPinhole);
  EXPECT_TRUE(cam.is_pinhole());
  EXPECT_TRUE(cam.coeffs().empty());
  EXPECT_DOUBLE_EQ(cam.skew(), 0.05);
  Eigen::Matrix3d k;
  k << 721.5377, 0.05, 609.5593, 0, 721.5377, 172.854, 0, 0, 1;
  EXPECT_EQ(cam.K(), k);
  Eigen::Matrix3d bad = k;
  bad(2, 2) = 2;
  EXPECT_THAT(config_error_of([&] { Camera::pinhole(bad, 1242, 375); }),
              AllOf(HasSubstr("pinhole"), HasSubstr("K must be")));
  bad = k;
  bad(0, 0) = -1;
  EXPECT_THAT(config_error_of([&] { Camera::pinhole(bad, 1242, 375); }),
              HasSubstr("fx must be > 0"));
  EXPECT_THAT(config_error_of([&] { Camera::pinhole(k, 1242, 0); }),
              HasSubstr("height must be > 0"));
}

TEST(CameraFactoryTest, LensModelNamesRoundTrip) {
  for (const LensModel m : {LensModel::kPinhole, LensModel::kRadtan, LensModel::kEquidistant,
                            LensModel::kOmni, LensModel::kDoubleSphere}) {
    EXPECT_EQ(camera::parse_lens_model(camera::to_string(m)), m);
  }
  EXPECT_EQ(camera::to_string(LensModel::kDoubleSphere), "double_sphere");
  EXPECT_EQ(camera::to_string(LensModel::kRadtan), "radtan");
  EXPECT_THAT(config_error_of([] { camera::parse_lens_model("fisheye"); }),
              AllOf(HasSubstr("'fisheye'"),
                    HasSubstr("pinhole, radtan, equidistant, omni, double_sphere")));
  EXPECT_THROW(camera::parse_lens_model("Radtan"), ConfigError);
}

TEST(CameraFactoryTest, ScaledRefusesNonPositiveScales) {
  EXPECT_THROW(kitti_radtan().scaled(0.0, 1.0, 10, 10), InvalidArgument);
  EXPECT_THROW(kitti_radtan().scaled(1.0, NAN, 10, 10), InvalidArgument);
  EXPECT_THROW(kitti_radtan().scaled(1.0, 1.0, 0, 10), ConfigError);
}

TEST(CameraFactoryTest, DescribeListsTheCoefficients) {
  EXPECT_EQ(double_sphere().describe(),
            "double_sphere 1280x960 fx=313 fy=313 cx=639.5 cy=479.5 xi=-0.2 alpha=0.59");
  EXPECT_EQ(kitti_radtan().describe(),
            "radtan 1392x512 fx=984.244 fy=980.814 cx=690 cy=233.197 "
            "k=[-0.37, 0.16, 0.001, -0.0005, -0.03]");
  EXPECT_THAT(kitti360_omni().describe(), HasSubstr("xi=2.2134 k=[0.016798, 1.6548,"));
  EXPECT_THAT(kitti_pinhole().describe(), HasSubstr("skew=0.05"));
}

}  // namespace
}  // namespace calibformer
