#include "calibformer/geometry/pose.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/units.h"

#include "testutil/matchers.h"

namespace calibformer::geometry {
namespace {
using testutil::IsNearQuaternion;
}  // namespace

TEST(PoseTest, EulerOrderIsRzRyRx) {
  // rx = 10 deg, rz = 5 deg: R(0,1) = -sin(rz) cos(rx) for Rz*Ry*Rx; -sin(rz) for Rx*Ry*Rz.
  const Eigen::Matrix3d r = rotation_from_euler({10 * kDegToRad, 0.0, 5 * kDegToRad});
  EXPECT_NEAR(r(0, 1), -0.0858316511, 1e-9);
  EXPECT_NEAR(r(2, 1), std::sin(10 * kDegToRad), 1e-12);
  EXPECT_NEAR(r(1, 0), std::sin(5 * kDegToRad), 1e-12);
  const Eigen::Vector3d e(0.1, -0.2, 0.3);
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
      Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
      Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_LT((rotation_from_euler(e) - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(PoseTest, EulerRoundTripIncludingSmallAndLargeAngles) {
  for (const Eigen::Vector3d& e :
       {Eigen::Vector3d(0.05 * kDegToRad, -0.03 * kDegToRad, 0.02 * kDegToRad),
        Eigen::Vector3d(-3.0, 1.2, 2.9), Eigen::Vector3d(0, 0, 0),
        Eigen::Vector3d(0.3, -1.5, -0.7)}) {
    EXPECT_LT((euler_from_rotation(rotation_from_euler(e)) - e).cwiseAbs().maxCoeff(), 1e-9) << e;
  }
  // A tiny residual must decompose as tiny angles, never as ~180 deg (the Eigen eulerAngles trap).
  const Eigen::Vector3d tiny =
      euler_from_rotation(rotation_from_euler({0.0, 0.0, -0.05 * kDegToRad}));
  EXPECT_NEAR(tiny.z(), -0.05 * kDegToRad, 1e-12);
  EXPECT_NEAR(tiny.x(), 0.0, 1e-12);
}

TEST(PoseTest, EulerGimbalLockReproducesTheRotation) {
  for (const double ry : {M_PI / 2, -M_PI / 2}) {
    const Eigen::Matrix3d r = rotation_from_euler({0.4, ry, 0.1});
    const Eigen::Vector3d e = euler_from_rotation(r);
    EXPECT_LT((rotation_from_euler(e) - r).cwiseAbs().maxCoeff(), 1e-7);
  }
}

TEST(PoseTest, QuaternionOrderIsWxyzAndCanonical) {
  // 90 deg about z: q = (cos 45, 0, 0, sin 45).
  const Eigen::Matrix3d rz =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector4d q = quaternion_from_rotation(rz);
  EXPECT_NEAR(q[0], std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q[3], std::sqrt(0.5), 1e-12);
  EXPECT_GE(q[0], 0.0);
  EXPECT_LT((rotation_from_quaternion(-q) - rz).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THAT(canonical_quaternion(-2.0 * q), IsNearQuaternion(q, 1e-12));
  EXPECT_GE(canonical_quaternion(-q)[0], 0.0);
}

TEST(PoseTest, AxisAngleRoundTripAndGeodesic) {
  const Eigen::Vector3d v(0.3, -0.4, 1.2);
  const Eigen::Matrix3d r = rotation_from_axis_angle(v);
  EXPECT_LT((axis_angle_from_rotation(r) - v).norm(), 1e-12);
  EXPECT_NEAR(rotation_angle(r), v.norm(), 1e-12);
  EXPECT_NEAR(rotation_angle(rotation_from_axis_angle({1e-9, 0, 0})), 1e-9, 1e-15);
  EXPECT_NEAR(rotation_angle(rotation_from_axis_angle({0, M_PI - 1e-6, 0})), M_PI - 1e-6, 1e-9);
  EXPECT_TRUE(rotation_from_axis_angle(Eigen::Vector3d::Zero()).isIdentity());
  const Eigen::Matrix3d a = rotation_from_euler({0.1, 0.2, 0.3});
  EXPECT_NEAR(geodesic_distance(r * a, a), v.norm(), 1e-12);
}

TEST(PoseTest, PoseInverseAndComposition) {
  const Pose t = pose_from_rt(rotation_from_euler({0.1, -0.2, 0.3}), {1.0, -2.0, 0.5});
  EXPECT_TRUE((t * t.inverse()).isApprox(Pose::Identity(), 1e-12));
  const Eigen::Vector3d p(3, 4, 5);
  EXPECT_LT(((t * p) - (t.linear() * p + t.translation())).norm(), 1e-12);
  const Pose q = pose_from_tq({1, 2, 3}, quaternion_from_rotation(t.linear()));
  EXPECT_LT((q.linear() - t.linear()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PoseTest, OrthonormalizeFixesSmallErrors) {
  Eigen::Matrix3d r = rotation_from_euler({0.2, 0.1, -0.3});
  r(0, 0) += 1e-6;
  EXPECT_GT(orthonormality_error(r), 1e-7);
  const Eigen::Matrix3d fixed = orthonormalize(r);
  EXPECT_LT(orthonormality_error(fixed), 1e-14);
  EXPECT_NEAR(fixed.determinant(), 1.0, 1e-14);
  EXPECT_LT((fixed - r).cwiseAbs().maxCoeff(), 2e-6);
}

TEST(PoseTest, AveragePosesIsTheCentreOfSymmetricPairs) {
  // Pairs placed symmetrically about a centre pose (on the right, per axis) average to it.
  const Pose centre =
      pose_from_rt(rotation_from_euler({4 * kDegToRad, -3 * kDegToRad, 2 * kDegToRad}),
                   Eigen::Vector3d(0.3, -0.1, 0.2));
  std::vector<Pose> poses;
  for (const Eigen::Vector3d axis :
       {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()}) {
    for (const double sign : {1.0, -1.0}) {
      poses.push_back(centre * pose_from_rt(rotation_from_axis_angle(sign * 2 * kDegToRad * axis),
                                            sign * 0.05 * axis));
    }
  }
  const Pose mean = average_poses(poses);
  EXPECT_LT(geodesic_distance(mean.linear(), centre.linear()), 1e-9);
  EXPECT_LT((mean.translation() - centre.translation()).norm(), 1e-12);
  EXPECT_TRUE(average_poses({}).isApprox(Pose::Identity()));
}

TEST(PoseTest, AveragePosesHandlesTheQuaternionSignFlipNear180Degrees) {
  // 179 and 181 deg about z: their canonical quaternions (w >= 0) point in opposite directions,
  // so a plain mean of the quaternions would cancel; the rotations' mean is 180 deg about z.
  const Pose a = pose_from_rt(rotation_from_axis_angle({0, 0, 179 * kDegToRad}), {1, 0, 0});
  const Pose b = pose_from_rt(rotation_from_axis_angle({0, 0, -179 * kDegToRad}), {0, 1, 0});
  const Pose mean = average_poses({a, b});
  EXPECT_LT(geodesic_distance(mean.linear(), rotation_from_axis_angle({0, 0, M_PI})), 1e-9);
  EXPECT_LT((mean.translation() - Eigen::Vector3d(0.5, 0.5, 0)).norm(), 1e-15);
  // Unequal weights through repetition: two of a, one of b lie 2/3 of the way towards a.
  const Pose m2 = average_poses({a, a, b});
  EXPECT_LT(geodesic_distance(m2.linear(), rotation_from_axis_angle({0, 0, 179.6667 * kDegToRad})),
            0.002 * kDegToRad);
}

}  // namespace calibformer::geometry
