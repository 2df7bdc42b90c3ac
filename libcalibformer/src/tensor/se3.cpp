#include "calibformer/tensor/se3.h"

#include <cmath>

namespace calibformer::tensor {
namespace {
using torch::indexing::Ellipsis;
using torch::indexing::Slice;

torch::Tensor rot_of(const torch::Tensor& t) {
  return t.index({Ellipsis, Slice(0, 3), Slice(0, 3)});
}
torch::Tensor trans_of(const torch::Tensor& t) { return t.index({Ellipsis, Slice(0, 3), 3}); }

/// Assembles [..., 4, 4] from R [..., 3, 3] and t [..., 3].
torch::Tensor assemble(const torch::Tensor& r, const torch::Tensor& t) {
  auto top = torch::cat({r, t.unsqueeze(-1)}, -1);  // [..., 3, 4]
  auto bottom = torch::zeros_like(top.narrow(-2, 0, 1));
  bottom.index_put_({Ellipsis, 0, 3}, 1.0);
  return torch::cat({top, bottom}, -2);
}

void check_last(const torch::Tensor& t, int64_t n, const char* what) {
  TORCH_CHECK(t.dim() >= 1 && t.size(-1) == n, what, ": expected last dimension ", n, ", got ",
              t.sizes());
}
void check_square(const torch::Tensor& t, int64_t n, const char* what) {
  TORCH_CHECK(t.dim() >= 2 && t.size(-1) == n && t.size(-2) == n, what, ": expected [..., ", n,
              ", ", n, "], got ", t.sizes());
}
}  // namespace

torch::Tensor se3_compose(const torch::Tensor& a, const torch::Tensor& b) {
  check_square(a, 4, "se3_compose(a)");
  check_square(b, 4, "se3_compose(b)");
  return torch::matmul(a, b);
}

torch::Tensor se3_inverse(const torch::Tensor& t) {
  check_square(t, 4, "se3_inverse");
  const auto rt = rot_of(t).transpose(-1, -2);
  const auto ti = -torch::matmul(rt, trans_of(t).unsqueeze(-1)).squeeze(-1);
  return assemble(rt, ti);
}

torch::Tensor se3_apply(const torch::Tensor& t, const torch::Tensor& points) {
  check_square(t, 4, "se3_apply(T)");
  check_last(points, 3, "se3_apply(points)");
  return torch::matmul(points, rot_of(t).transpose(-1, -2)) + trans_of(t).unsqueeze(-2);
}

torch::Tensor se3_from_tq(const torch::Tensor& t, const torch::Tensor& q) {
  check_last(t, 3, "se3_from_tq(t)");
  return assemble(quaternion_to_matrix(q), t);
}

torch::Tensor quaternion_to_matrix(const torch::Tensor& q_in) {
  check_last(q_in, 4, "quaternion_to_matrix");
  const auto q = q_in / q_in.norm(2, -1, true);
  const auto w = q.select(-1, 0), x = q.select(-1, 1), y = q.select(-1, 2), z = q.select(-1, 3);
  const auto r = torch::stack({1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                               2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                               2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)},
                              -1);
  auto sizes = q.sizes().vec();
  sizes.back() = 3;
  sizes.push_back(3);
  return r.reshape(sizes);
}

torch::Tensor matrix_to_quaternion(const torch::Tensor& r) {
  check_square(r, 3, "matrix_to_quaternion");
  const auto m = [&](int i, int j) { return r.select(-2, i).select(-1, j); };
  const auto m00 = m(0, 0), m11 = m(1, 1), m22 = m(2, 2);
  // Four candidate solutions (Shepperd); pick the best-conditioned one per element.
  const auto qw = torch::stack(
      {1 + m00 + m11 + m22, m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)}, -1);
  const auto qx = torch::stack(
      {m(2, 1) - m(1, 2), 1 + m00 - m11 - m22, m(0, 1) + m(1, 0), m(0, 2) + m(2, 0)}, -1);
  const auto qy = torch::stack(
      {m(0, 2) - m(2, 0), m(0, 1) + m(1, 0), 1 - m00 + m11 - m22, m(1, 2) + m(2, 1)}, -1);
  const auto qz = torch::stack(
      {m(1, 0) - m(0, 1), m(0, 2) + m(2, 0), m(1, 2) + m(2, 1), 1 - m00 - m11 + m22}, -1);
  const auto candidates = torch::stack({qw, qx, qy, qz}, -2);  // [..., 4, 4]
  const auto diag = torch::stack(
      {1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22}, -1);
  auto index_sizes = candidates.sizes().vec();
  index_sizes[index_sizes.size() - 2] = 1;
  const auto best = diag.argmax(-1, true).unsqueeze(-1).expand(index_sizes);
  const auto q = candidates.gather(-2, best).squeeze(-2);
  return quaternion_canonical(q);
}

torch::Tensor quaternion_multiply(const torch::Tensor& a, const torch::Tensor& b) {
  check_last(a, 4, "quaternion_multiply(a)");
  check_last(b, 4, "quaternion_multiply(b)");
  const auto aw = a.select(-1, 0), ax = a.select(-1, 1), ay = a.select(-1, 2), az = a.select(-1, 3);
  const auto bw = b.select(-1, 0), bx = b.select(-1, 1), by = b.select(-1, 2), bz = b.select(-1, 3);
  return torch::stack(
      {aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
       aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw},
      -1);
}

torch::Tensor quaternion_conjugate(const torch::Tensor& q) {
  check_last(q, 4, "quaternion_conjugate");
  return torch::cat({q.narrow(-1, 0, 1), -q.narrow(-1, 1, 3)}, -1);
}

torch::Tensor quaternion_canonical(const torch::Tensor& q) {
  check_last(q, 4, "quaternion_canonical");
  const auto n = q / q.norm(2, -1, true);
  const auto sign = torch::where(n.narrow(-1, 0, 1) < 0, -torch::ones_like(n.narrow(-1, 0, 1)),
                                 torch::ones_like(n.narrow(-1, 0, 1)));
  return n * sign;
}

torch::Tensor axis_angle_to_matrix(const torch::Tensor& v) {
  check_last(v, 3, "axis_angle_to_matrix");
  const auto angle = v.norm(2, -1, true);  // [..., 1]
  const auto half = 0.5 * angle;
  // sin(half)/angle -> 0.5 as angle -> 0; use the Taylor form below 1e-4.
  const auto small = angle < 1e-4;
  const auto safe = torch::where(small, torch::ones_like(angle), angle);
  const auto k = torch::where(small, 0.5 - angle * angle / 48.0, torch::sin(half) / safe);
  const auto q = torch::cat({torch::cos(half), v * k}, -1);
  return quaternion_to_matrix(q);
}

torch::Tensor matrix_to_axis_angle(const torch::Tensor& r) {
  const auto q = matrix_to_quaternion(r);  // w >= 0
  const auto xyz = q.narrow(-1, 1, 3);
  const auto s = xyz.norm(2, -1, true);
  const auto angle = 2 * torch::atan2(s, q.narrow(-1, 0, 1));
  const auto small = s < 1e-12;
  const auto safe = torch::where(small, torch::ones_like(s), s);
  const auto k = torch::where(small, 2.0 * torch::ones_like(s), angle / safe);
  return xyz * k;
}

torch::Tensor euler_to_matrix(const torch::Tensor& euler) {
  check_last(euler, 3, "euler_to_matrix");
  const auto c = torch::cos(euler), s = torch::sin(euler);
  const auto cx = c.select(-1, 0), cy = c.select(-1, 1), cz = c.select(-1, 2);
  const auto sx = s.select(-1, 0), sy = s.select(-1, 1), sz = s.select(-1, 2);
  const auto r =
      torch::stack({cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx, sz * cy,
                    sz * sy * sx + cz * cx, sz * sy * cx - cz * sx, -sy, cy * sx, cy * cx},
                   -1);
  auto sizes = euler.sizes().vec();
  sizes.push_back(3);
  return r.reshape(sizes);
}

torch::Tensor matrix_to_euler(const torch::Tensor& r) {
  check_square(r, 3, "matrix_to_euler");
  const auto m = [&](int i, int j) { return r.select(-2, i).select(-1, j); };
  const auto sy = (-m(2, 0)).clamp(-1.0, 1.0);
  const auto cy = torch::hypot(m(0, 0), m(1, 0));
  const auto lock = cy < 1e-9;
  const auto rx_regular = torch::atan2(m(2, 1), m(2, 2));
  const auto rx_lock = torch::atan2(torch::where(sy > 0, m(0, 1), -m(0, 1)), m(1, 1));
  const auto rx = torch::where(lock, rx_lock, rx_regular);
  const auto ry = torch::atan2(sy, cy);
  const auto rz = torch::where(lock, torch::zeros_like(sy), torch::atan2(m(1, 0), m(0, 0)));
  return torch::stack({rx, ry, rz}, -1);
}

torch::Tensor rotation_angle(const torch::Tensor& r) {
  check_square(r, 3, "rotation_angle");
  const auto m = [&](int i, int j) { return r.select(-2, i).select(-1, j); };
  const auto s = torch::stack({m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)}, -1);
  const auto trace = m(0, 0) + m(1, 1) + m(2, 2);
  return torch::atan2(0.5 * s.norm(2, -1), 0.5 * (trace - 1));
}

torch::Tensor pose_to_tensor(const Pose& pose, torch::Dtype dtype) {
  auto t = torch::empty({4, 4}, torch::kFloat64);
  auto a = t.accessor<double, 2>();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) a[i][j] = pose.matrix()(i, j);
  return t.to(dtype);
}

Pose pose_from_tensor(const torch::Tensor& t) {
  TORCH_CHECK(t.dim() == 2 && t.size(0) == 4 && t.size(1) == 4,
              "pose_from_tensor: expected [4, 4], got ", t.sizes());
  const auto c = t.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const auto a = c.accessor<double, 2>();
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m(i, j) = a[i][j];
  return geometry::pose_from_matrix(m);
}

}  // namespace calibformer::tensor
