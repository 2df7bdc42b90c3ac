#include "calibformer/tensor/flow_solve.h"

#include <cmath>
#include <vector>

#include <c10/util/StringUtil.h>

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
  Eigen::Vector2d flow = Eigen::Vector2d::Zero();  ///< sum of pi(T q) - pi(q) [px]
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

namespace {
/// The grid of cells the flow lives on, and the flow and weight of each, as doubles.
struct FlowGrid {
  int64_t gw = 0, gh = 0;
  double stride = 1.0;
  torch::Tensor flow, weight;  ///< [2, gh, gw], [gh, gw]: CPU, float64, contiguous
  const double* fx() const { return flow.data_ptr<double>(); }
  const double* fy() const { return fx() + gh * gw; }
  const double* w() const { return weight.data_ptr<double>(); }
};

FlowGrid checked_grid(const torch::Tensor& points,
                      const LidarImageSpec& spec,
                      int64_t stride,
                      const torch::Tensor& flow,
                      const torch::Tensor& weight) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 4 && points.device().is_cpu(),
              "solve_correction_from_flow: expected CPU points [N, 4], got ", points.sizes());
  TORCH_CHECK(stride >= 1 && spec.width > 0 && spec.height > 0,
              "solve_correction_from_flow: bad stride ", stride, " or size ", spec.width, "x",
              spec.height);
  FlowGrid g;
  g.gw = (spec.width + stride - 1) / stride;
  g.gh = (spec.height + stride - 1) / stride;
  g.stride = static_cast<double>(stride);
  TORCH_CHECK(flow.dim() == 3 && flow.size(0) == 2 && flow.size(1) == g.gh && flow.size(2) == g.gw,
              "solve_correction_from_flow: expected flow [2, ", g.gh, ", ", g.gw, "], got ",
              flow.sizes());
  TORCH_CHECK(weight.dim() == 2 && weight.size(0) == g.gh && weight.size(1) == g.gw,
              "solve_correction_from_flow: expected weight [", g.gh, ", ", g.gw, "], got ",
              weight.sizes());
  g.flow = flow.to(torch::kCPU, torch::kFloat64).contiguous();
  g.weight = weight.to(torch::kCPU, torch::kFloat64).contiguous();
  return g;
}

/// The points that project under T_init into a cell of positive weight.
std::vector<CellPoint> kept_points(const torch::Tensor& points,
                                   const Pose& T_init,
                                   const LidarImageSpec& spec,
                                   const FlowGrid& g) {
  const geometry::detail::Projector init(T_init, spec);
  const auto p = points.to(torch::kFloat32).contiguous();
  const float* data = p.data_ptr<float>();
  const double* wc = g.w();
  std::vector<CellPoint> kept;
  for (int64_t i = 0; i < p.size(0); ++i) {
    double u = 0, v = 0, d = 0;
    if (!init.keep(data + 4 * i, &u, &v, &d)) continue;
    const int64_t cell =
        static_cast<int64_t>(v / g.stride) * g.gw + static_cast<int64_t>(u / g.stride);
    if (!(wc[cell] > 0.0)) continue;
    const Eigen::Vector3d q =
        T_init * Eigen::Vector3d(data[4 * i], data[4 * i + 1], data[4 * i + 2]);
    const Eigen::Vector3d h = spec.K * q;
    kept.push_back({q, h.x() / h.z(), h.y() / h.z(), cell});
  }
  return kept;
}

/// Per-cell sums of the points' flow and Jacobian at the correction T_corr.
void accumulate_cells(const std::vector<CellPoint>& kept,
                      const Pose& T_corr,
                      const Eigen::Matrix3d& K,
                      std::vector<CellSums>& sums) {
  std::fill(sums.begin(), sums.end(), CellSums{});
  for (const auto& cp : kept) {
    const Eigen::Vector3d q = T_corr * cp.q;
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
}

/// The weighted (Huber) normal equations of the cells' flow residuals, in cells.
struct NormalEquations {
  Matrix6d A = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  int64_t cells = 0;
  double rms_cells = 0.0;
};

NormalEquations normal_equations(const std::vector<CellSums>& sums,
                                 const FlowGrid& g,
                                 double huber_cells) {
  const double *fx = g.fx(), *fy = g.fy(), *wc = g.w();
  NormalEquations ne;
  double sq = 0.0, wsum = 0.0;
  for (int64_t c = 0; c < g.gh * g.gw; ++c) {
    const auto& cs = sums[static_cast<size_t>(c)];
    if (cs.count == 0) continue;
    const double n = static_cast<double>(cs.count) * g.stride;
    const Eigen::Vector2d r = cs.flow / n - Eigen::Vector2d(fx[c], fy[c]);
    const Eigen::Matrix<double, 2, 6> J = cs.J / n;
    const double e = r.norm();
    const double huber = e <= huber_cells ? 1.0 : huber_cells / e;
    const double wt = wc[c] * huber;
    ne.A += wt * J.transpose() * J;
    ne.b += wt * J.transpose() * r;
    sq += wc[c] * e * e;
    wsum += wc[c];
    ++ne.cells;
  }
  ne.rms_cells = wsum > 0.0 ? std::sqrt(sq / wsum) : 0.0;
  return ne;
}
}  // namespace

FlowSolveResult solve_correction_from_flow(const torch::Tensor& points,
                                           const Pose& T_init,
                                           const LidarImageSpec& spec,
                                           int64_t stride,
                                           const torch::Tensor& flow,
                                           const torch::Tensor& weight,
                                           const Pose& initial,
                                           const FlowSolveOptions& options) {
  options.validate();
  const FlowGrid g = checked_grid(points, spec, stride, flow, weight);
  const std::vector<CellPoint> kept = kept_points(points, T_init, spec, g);
  FlowSolveResult result;
  result.T_corr = initial;
  const int dof = options.solve_rotation ? 6 : 3;
  std::vector<CellSums> sums(static_cast<size_t>(g.gh * g.gw));
  for (int64_t it = 0; it <= options.iterations; ++it) {
    accumulate_cells(kept, result.T_corr, spec.K, sums);
    const NormalEquations ne = normal_equations(sums, g, options.huber_cells);
    result.cells = ne.cells;
    result.rms_cells = ne.rms_cells;
    if (ne.cells < 3 || it == options.iterations) break;
    const Eigen::MatrixXd Ad = ne.A.topLeftCorner(dof, dof);
    const double lambda = options.damping * Ad.trace() / dof;
    const Eigen::VectorXd delta =
        (Ad + lambda * Eigen::MatrixXd::Identity(dof, dof)).ldlt().solve(-ne.b.head(dof));
    if (!delta.allFinite()) break;
    Vector6d xi = Vector6d::Zero();
    xi.head(dof) = delta;
    result.T_corr = apply_left(xi, result.T_corr);
  }
  return result;
}

}  // namespace calibformer::tensor
