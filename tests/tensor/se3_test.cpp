#include "calibformer/tensor/se3.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/keyed_rng.h"

#include "testutil/tensor_matchers.h"

namespace calibformer::tensor {
using namespace calibformer::geometry;  // NOLINT(google-build-using-namespace): the tests name both
namespace {
using testutil::IsCloseTensor;

std::vector<Pose> random_poses(int n, uint64_t seed) {
  core::KeyedRng rng(seed, {});
  std::vector<Pose> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d e(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3));
    const Eigen::Vector3d t(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    out.push_back(pose_from_rt(rotation_from_euler(e), t));
  }
  // Rotations near pi and the identity exercise every branch of matrix_to_quaternion.
  out.push_back(pose_from_rt(rotation_from_axis_angle({M_PI - 1e-7, 0, 0}), {0, 0, 1}));
  out.push_back(pose_from_rt(rotation_from_axis_angle({0, 0, M_PI}), {1, 0, 0}));
  out.push_back(Pose::Identity());
  return out;
}

torch::Tensor stack(const std::vector<Pose>& poses, torch::Dtype dtype) {
  std::vector<torch::Tensor> ts;
  for (const auto& p : poses) ts.push_back(pose_to_tensor(p, dtype));
  return torch::stack(ts);
}
}  // namespace

class Se3DtypeTest : public ::testing::TestWithParam<torch::Dtype> {};

TEST_P(Se3DtypeTest, BatchedOpsEqualEigen) {
  const auto dtype = GetParam();
  const double tol = dtype == torch::kFloat64 ? 1e-10 : 2e-5;
  const auto a = random_poses(20, 1), b = random_poses(20, 2);
  const auto ta = stack(a, dtype), tb = stack(b, dtype);
  std::vector<Pose> ab, inv;
  for (size_t i = 0; i < a.size(); ++i) {
    ab.push_back(a[i] * b[i]);
    inv.push_back(a[i].inverse());
  }
  EXPECT_THAT(se3_compose(ta, tb), IsCloseTensor(stack(ab, dtype), 0.0, tol));
  EXPECT_THAT(se3_inverse(ta), IsCloseTensor(stack(inv, dtype), 0.0, tol));
  const auto pts = torch::randn({static_cast<int64_t>(a.size()), 5, 3}, dtype);
  auto expected = torch::empty_like(pts);
  for (size_t i = 0; i < a.size(); ++i)
    for (int j = 0; j < 5; ++j) {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = pts[i][j][k].item<double>();
      const Eigen::Vector3d q = a[i] * p;
      for (int k = 0; k < 3; ++k) expected[i][j][k] = q[k];
    }
  EXPECT_THAT(se3_apply(ta, pts), IsCloseTensor(expected, 0.0, 10 * tol));
  EXPECT_EQ(se3_compose(ta, tb).dtype(), dtype);
}

TEST_P(Se3DtypeTest, QuaternionEulerAxisAngleEqualEigen) {
  const auto dtype = GetParam();
  const double tol = dtype == torch::kFloat64 ? 1e-9 : 5e-4;
  const auto poses = random_poses(30, 3);
  const auto r = stack(poses, dtype).narrow(1, 0, 3).narrow(2, 0, 3);
  const auto q = matrix_to_quaternion(r);
  const auto e = matrix_to_euler(r);
  const auto aa = matrix_to_axis_angle(r);
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector4d qe = quaternion_from_rotation(poses[i].linear());
    // At exactly pi, w = 0 and q / -q are both canonical: there only the rotations are compared.
    if (std::abs(qe[0]) > 1e-3) {
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(q[i][k].item<double>(), qe[k], tol) << i;
    }
    const Eigen::Vector3d ee = euler_from_rotation(poses[i].linear());
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[i][k].item<double>(), ee[k], tol) << i;
  }
  EXPECT_THAT(quaternion_to_matrix(q), IsCloseTensor(r, 0.0, tol));
  EXPECT_THAT(euler_to_matrix(e), IsCloseTensor(r, 0.0, tol));
  EXPECT_THAT(axis_angle_to_matrix(aa), IsCloseTensor(r, 0.0, 10 * tol));
  EXPECT_THAT(rotation_angle(r), IsCloseTensor(aa.norm(2, -1), 0.0, 10 * tol));
}

INSTANTIATE_TEST_SUITE_P(Dtypes, Se3DtypeTest, ::testing::Values(torch::kFloat32, torch::kFloat64));

TEST(Se3Test, QuaternionAlgebra) {
  const auto q = quaternion_canonical(torch::randn({8, 4}, torch::kFloat64));
  const auto qc = quaternion_multiply(q, quaternion_conjugate(q));
  auto identity = torch::zeros({8, 4}, torch::kFloat64);
  identity.select(1, 0).fill_(1.0);
  EXPECT_THAT(qc, IsCloseTensor(identity, 0.0, 1e-12));
  const auto p = quaternion_canonical(torch::randn({8, 4}, torch::kFloat64));
  // R(p q) = R(p) R(q)
  EXPECT_THAT(
      quaternion_to_matrix(quaternion_multiply(p, q)),
      IsCloseTensor(torch::matmul(quaternion_to_matrix(p), quaternion_to_matrix(q)), 0.0, 1e-12));
  EXPECT_TRUE((quaternion_canonical(-q).select(1, 0) >= 0).all().item<bool>());
}

TEST(Se3Test, FromTqAndTensorRoundTrip) {
  const Pose p = pose_from_rt(rotation_from_euler({0.1, 0.2, -0.3}), {1, 2, 3});
  const auto t = pose_to_tensor(p);
  const auto tq = se3_from_tq(t.narrow(0, 0, 3).select(1, 3),
                              matrix_to_quaternion(t.narrow(0, 0, 3).narrow(1, 0, 3)));
  EXPECT_THAT(tq, IsCloseTensor(t, 0.0, 1e-12));
  EXPECT_TRUE(pose_from_tensor(t).isApprox(p, 1e-15));
}

TEST(Se3Test, RejectsBadShapesWithTheShape) {
  try {
    quaternion_to_matrix(torch::zeros({2, 3}));
    FAIL();
  } catch (const c10::Error& e) {
    EXPECT_THAT(e.what_without_backtrace(), ::testing::HasSubstr("[2, 3]"));
  }
  EXPECT_THROW(se3_inverse(torch::zeros({3, 3})), c10::Error);
}

}  // namespace calibformer::tensor
