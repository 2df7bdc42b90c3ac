#include "calibformer/tensor/flow_solve.h"


#include <c10/util/StringUtil.h>
#include <cmath>
#include <vector>

#include "calibformer/core/error.h"
#include "../geometry/projector_impl.h"

namespace calibformer::tensor {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// A point kept under T_init: its camera-frame position under T_init and its cell.
struct CellPoint {
  Eigen::Vector3d q;
  double u0, v0;  ///< pi(q) [px]
  int64_t cell;
};

/// Per-cell sums over its points at the current correction.
struct CellSums {
  Eigen::Vector2d flow = Eigen::Vector2d::Zero();            ///< sum of pi(T q) - pi(q) [px]
  Eigen::Matrix<double, 2, 6> J = Eigen::Matrix<double, 2, 6>::Zero();  ///< sum of d pi / d xi
  int64_t count = 0;
};

/// Left perturbation xi = (tau, omega): T <- [exp(omega) | tau] * T.
Pose apply_left(const Vector6d& xi, const Pose& T) {
  const Eigen::Vector3d w = xi.tail<3>();
  const double angle = w.norm();
  Pose step = Pose::Identity();
  if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  step.translation() = xi.head<3>();
  return step * T;
}

}  // namespace

void FlowSolveOptions::validate() const {
  if (iterations < 1)
    throw ConfigError(c10::str("flow_solve.iterations = ", iterations, ", expected >= 1"));
  if (!(huber_cells > 0.0) || !std::isfinite(huber_cells))
    throw ConfigError(c10::str("flow_solve.huber_cells = ", huber_cells, ", expected > 0"));
  if (!(damping >= 0.0) || !std::isfinite(damping))
    throw ConfigError(c10::str("flow_solve.damping = ", damping, ", expected >= 0"));
}

FlowSolveResult solve_correction_from_flow(const torch::Tensor& points, const Pose& T_init,
                                           const LidarImageSpec& spec, int64_t stride,
                                           const torch::Tensor& flow, const torch::Tensor& weight,
                                           const Pose& initial, const FlowSolveOptions& options) {
  options.validate();
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 4 && points.device().is_cpu(),
              "solve_correction_from_flow: expected CPU points [N, 4], got ", points.sizes());
  TORCH_CHECK(stride >= 1 && spec.width > 0 && spec.height > 0,
              "solve_correction_from_flow: bad stride ", stride, " or size ", spec.width, "x",
              spec.height);
  const int64_t gw = (spec.width + stride - 1) / stride, gh = (spec.height + stride - 1) / stride;
  TORCH_CHECK(flow.dim() == 3 && flow.size(0) == 2 && flow.size(1) == gh && flow.size(2) == gw,
              "solve_correction_from_flow: expected flow [2, ", gh, ", ", gw, "], got ",
              flow.sizes());
  TORCH_CHECK(weight.dim() == 2 && weight.size(0) == gh && weight.size(1) == gw,
              "solve_correction_from_flow: expected weight [", gh, ", ", gw, "], got ",
              weight.sizes());
  const auto f = flow.to(torch::kCPU, torch::kFloat64).contiguous();
  const auto w = weight.to(torch::kCPU, torch::kFloat64).contiguous();
  const double* fx = f.data_ptr<double>();
  const double* fy = fx + gh * gw;
  const double* wc = w.data_ptr<double>();

  const geometry::detail::Projector init(T_init, spec);
  const auto p = points.to(torch::kFloat32).contiguous();
  const float* data = p.data_ptr<float>();
  const Eigen::Matrix3d& K = spec.K;
  const double s = static_cast<double>(stride);
  std::vector<CellPoint> kept;
  for (int64_t i = 0; i < p.size(0); ++i) {
    double u = 0, v = 0, d = 0;
    if (!init.keep(data + 4 * i, &u, &v, &d)) continue;
    const int64_t cell = static_cast<int64_t>(v / s) * gw + static_cast<int64_t>(u / s);
    if (!(wc[cell] > 0.0)) continue;
    const Eigen::Vector3d q =
        T_init * Eigen::Vector3d(data[4 * i], data[4 * i + 1], data[4 * i + 2]);
    const Eigen::Vector3d h = K * q;
    kept.push_back({q, h.x() / h.z(), h.y() / h.z(), cell});
  }

  FlowSolveResult result;
  result.T_corr = initial;
  const int dof = options.solve_rotation ? 6 : 3;
  std::vector<CellSums> sums(static_cast<size_t>(gh * gw));
  for (int64_t it = 0; it <= options.iterations; ++it) {
    std::fill(sums.begin(), sums.end(), CellSums{});
    for (const auto& cp : kept) {
      const Eigen::Vector3d q = result.T_corr * cp.q;
      const Eigen::Vector3d h = K * q;
      if (!(h.z() > 0.0)) continue;
      const double u = h.x() / h.z(), v = h.y() / h.z();
      // d(u, v)/dq, then dq/dxi = [I | -[q]x] for the left perturbation.
      Eigen::Matrix<double, 2, 3> dpi;
      dpi.row(0) = (K.row(0) - u * K.row(2)) / h.z();
      dpi.row(1) = (K.row(1) - v * K.row(2)) / h.z();
      Eigen::Matrix3d skew;
      skew << 0, -q.z(), q.y(), q.z(), 0, -q.x(), -q.y(), q.x(), 0;
      auto& cs = sums[static_cast<size_t>(cp.cell)];
      cs.flow += Eigen::Vector2d(u - cp.u0, v - cp.v0);
      cs.J.leftCols<3>() += dpi;
      cs.J.rightCols<3>() -= dpi * skew;
      ++cs.count;
    }
    Matrix6d A = Matrix6d::Zero();
    Vector6d b = Vector6d::Zero();
    double sq = 0.0, wsum = 0.0;
    int64_t cells = 0;
    for (int64_t c = 0; c < gh * gw; ++c) {
      const auto& cs = sums[static_cast<size_t>(c)];
      if (cs.count == 0) continue;
      const double n = static_cast<double>(cs.count) * s;
      const Eigen::Vector2d r = cs.flow / n - Eigen::Vector2d(fx[c], fy[c]);
      const Eigen::Matrix<double, 2, 6> J = cs.J / n;
      const double e = r.norm();
      const double huber = e <= options.huber_cells ? 1.0 : options.huber_cells / e;
      const double wt = wc[c] * huber;
      A += wt * J.transpose() * J;
      b += wt * J.transpose() * r;
      sq += wc[c] * e * e;
      wsum += wc[c];
      ++cells;
    }
    result.cells = cells;
    result.rms_cells = wsum > 0.0 ? std::sqrt(sq / wsum) : 0.0;
    if (cells < 3 || it == options.iterations) break;
    const Eigen::MatrixXd Ad = A.topLeftCorner(dof, dof);
    const double lambda = options.damping * Ad.trace() / dof;
    const Eigen::VectorXd delta =
        (Ad + lambda * Eigen::MatrixXd::Identity(dof, dof)).ldlt().solve(-b.head(dof));
    if (!delta.allFinite()) break;
    Vector6d xi = Vector6d::Zero();
    xi.head(dof) = delta;
    result.T_corr = apply_left(xi, result.T_corr);
  }
  return result;
}

}  // namespace calibformer::tensor
