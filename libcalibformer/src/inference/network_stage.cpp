#include "calibformer/inference/network_stage.h"

#include <chrono>
#include <cmath>

#include <c10/util/StringUtil.h>
#include <torch/cuda.h>

#include "calibformer/core/error.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/model/correlation.h"
#include "calibformer/tensor/lidar_image.h"
#include "calibformer/tensor/se3.h"

namespace calibformer::inference {
namespace {
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// Waits for queued CUDA work so that wall-clock timings measure it (no-op on CPU).
void sync_device(const torch::Device& device) {
  if (device.is_cuda()) torch::cuda::synchronize(device.index());
}

/// Keeps the correlation volume of a forward pass (flow solve, matching diagnostic).
class CorrelationGrabber : public model::ForwardObserver {
 public:
  void on_feature(const std::string& stage,
                  const std::string& name,
                  const torch::Tensor& value) override {
    if (stage == "correlation" && name == "F_corr") f_corr = value;
  }
  torch::Tensor f_corr;
};
}  // namespace

geometry::PerturbationRange default_hypothesis_range() {
  geometry::PerturbationRange r;
  r.max_translation_m = 0.10;
  r.max_rotation_rad = 1.0 * M_PI / 180.0;
  return r;
}

FlowSolve parse_flow_solve(const std::string& name) {
  if (name == "off") return FlowSolve::kOff;
  if (name == "pose") return FlowSolve::kPose;
  if (name == "translation") return FlowSolve::kTranslation;
  throw ConfigError(
      c10::str("eval.flow_solve = '", name, "', expected one of: off, pose, translation"));
}

std::string to_string(FlowSolve mode) {
  switch (mode) {
    case FlowSolve::kPose:
      return "pose";
    case FlowSolve::kTranslation:
      return "translation";
    case FlowSolve::kOff:
      break;
  }
  return "off";
}

void NetworkStageOptions::validate() const {
  // Passes past a few no longer move the estimate (docs/evaluation.md); a bound stops a typo
  // (1000000) from running for days.
  if (iterations <= 0 || iterations > kMaxIterations) {
    throw ConfigError(
        c10::str("eval.iterations = ", iterations, ", expected 1 to ", kMaxIterations));
  }
  if (!(min_update_m >= 0) || !(min_update_rad >= 0)) {
    throw ConfigError(c10::str("network stage: minimum update ", min_update_m, " m / ",
                               min_update_rad, " rad, expected >= 0"));
  }
  flow_solve_options.validate();
  if (hypotheses <= 0 || hypotheses > kMaxHypotheses) {
    throw ConfigError(
        c10::str("eval.hypotheses = ", hypotheses, ", expected 1 to ", kMaxHypotheses));
  }
  try {
    hypothesis_range.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(
        c10::str("eval.hypothesis_range (--hypothesis-t-cm, --hypothesis-r-deg): ", e.what()));
  }
  if (hypotheses > 1 && flow_solve != FlowSolve::kOff) {
    throw ConfigError(c10::str("eval.hypotheses = ", hypotheses,
                               " with flow_solve = ", to_string(flow_solve),
                               ": the flow solve refines one estimate, "
                               "expected hypotheses = 1 or flow_solve = off"));
  }
}

NetworkFrame load_network_frame(const dataset::NetworkImage& image,
                                const torch::Tensor& scan,
                                uint64_t key,
                                const torch::Device& device) {
  NetworkFrame f;
  f.camera = dataset::image_to_tensor(image.rgb).to(device);
  f.scan_cpu = scan;
  f.scan = scan.to(device);  // no copy on the CPU
  f.spec = image.spec;
  f.key = key;
  return f;
}

NetworkStage::NetworkStage(model::CalibNet net, NetworkStageOptions options)
    : net_(std::move(net)), options_(std::move(options)) {
  options_.validate();
  net_->to(options_.device);
  net_->eval();
}

std::vector<NetworkEstimate> NetworkStage::run(const std::vector<NetworkFrame>& frames,
                                               const std::vector<geometry::Pose>& T_start,
                                               torch::Tensor* first_correlation) {
  TORCH_CHECK(frames.size() == T_start.size(), "NetworkStage::run: ", frames.size(), " frames and ",
              T_start.size(), " starts");
  std::vector<NetworkEstimate> out(frames.size());
  if (frames.empty()) return out;
  torch::NoGradGuard no_grad;
  const int64_t K = options_.hypotheses;
  std::vector<torch::Tensor> cameras;
  for (const auto& f : frames) cameras.push_back(f.camera);
  // [B, 3, H, W], each frame K times in a row (frame-major, as the hypotheses).
  const auto camera_all =
      K == 1 ? torch::stack(cameras) : torch::stack(cameras).repeat_interleave(K, 0);
  std::vector<size_t> active;
  for (size_t i = 0; i < frames.size(); ++i) {
    out[i].T_est = T_start[i];
    active.push_back(i);
  }
  for (int64_t it = 0; it < options_.iterations && !active.empty(); ++it) {
    torch::Tensor camera = camera_all;
    if (active.size() != frames.size()) {
      std::vector<int64_t> rows;
      for (size_t i : active) {
        for (int64_t k = 0; k < K; ++k) rows.push_back(static_cast<int64_t>(i) * K + k);
      }
      camera =
          camera_all.index_select(0, torch::tensor(rows, torch::kInt64).to(camera_all.device()));
    }
    std::vector<geometry::Pose> before;
    for (size_t i : active) before.push_back(out[i].T_est);
    pass(frames, camera, active, it, out, it == 0 ? first_correlation : nullptr);
    const bool adaptive = options_.min_update_m > 0 || options_.min_update_rad > 0;
    std::vector<size_t> still;
    for (size_t a = 0; a < active.size(); ++a) {
      NetworkEstimate& e = out[active[a]];
      const geometry::Pose update = e.T_est * before[a].inverse();
      e.passes = it + 1;
      e.last_update_m = update.translation().norm();
      e.last_update_rad = geometry::rotation_angle(update.linear());
      if (!adaptive || e.last_update_m >= options_.min_update_m ||
          e.last_update_rad >= options_.min_update_rad) {
        still.push_back(active[a]);
      }
    }
    active = std::move(still);
  }
  return out;
}

namespace {
/// The projected LiDAR images and T_init tensors of a pass: `K` hypotheses per active frame.
struct PassInputs {
  std::vector<torch::Tensor> lidars, inits;
  std::vector<geometry::Pose> pass_init;  ///< this pass's T_init per frame
};

PassInputs project_hypotheses(const std::vector<NetworkFrame>& frames,
                              const std::vector<size_t>& active,
                              int64_t it,
                              const NetworkStageOptions& o,
                              std::vector<NetworkEstimate>& out) {
  const int64_t K = o.hypotheses;
  PassInputs in_pass;
  for (size_t i : active) {
    sync_device(o.device);
    const auto start = Clock::now();
    const auto& in = frames[i];
    for (int64_t k = 0; k < K; ++k) {
      // Hypothesis 0 is the estimate itself; the others start from delta_k * T_est.
      const geometry::Pose T_start =
          k == 0 ? out[i].T_est
                 : geometry::sample_perturbation(o.hypothesis_range, kHypothesisSeed, in.key,
                                                 static_cast<uint64_t>(it * K + k)) *
                       out[i].T_est;
      in_pass.lidars.push_back(tensor::project_lidar_image(in.scan, T_start, in.spec));
      in_pass.inits.push_back(tensor::pose_to_tensor(T_start, torch::kFloat64));
    }
    sync_device(o.device);
    out[i].projection_ms += ms_since(start);
    in_pass.pass_init.push_back(out[i].T_est);
  }
  return in_pass;
}

/// Each active frame's estimate from its `K` rows of T_est: the row itself, or the mean of its
/// hypotheses.
void take_estimates(const torch::Tensor& T_est,
                    int64_t K,
                    const std::vector<size_t>& active,
                    double network_ms,
                    std::vector<NetworkEstimate>& out) {
  for (size_t a = 0; a < active.size(); ++a) {
    NetworkEstimate& e = out[active[a]];
    e.network_ms += network_ms;
    const auto row = static_cast<int64_t>(a) * K;
    if (K == 1) {
      e.T_est = tensor::pose_from_tensor(T_est[row]);
      continue;
    }
    std::vector<geometry::Pose> estimates;
    for (int64_t k = 0; k < K; ++k) estimates.push_back(tensor::pose_from_tensor(T_est[row + k]));
    e.T_est = geometry::average_poses(estimates);
  }
}

/// The flow solve: each active frame's correction re-solved from the correlation volume's flow.
void flow_solve_pass(const std::vector<NetworkFrame>& frames,
                     const std::vector<size_t>& active,
                     const torch::Tensor& f_corr,
                     const PassInputs& in_pass,
                     const config::ModelConfig& mc,
                     const NetworkStageOptions& o,
                     std::vector<NetworkEstimate>& out) {
  const auto solve_start = Clock::now();
  const int64_t d = mc.correlation.max_displacement, stride = mc.feature_stride();
  const auto cell_flow = model::correlation_cell_flow(f_corr, mc.correlation_heads(), d)
                             .to(torch::kCPU, torch::kFloat64);
  auto so = o.flow_solve_options;
  so.solve_rotation = o.flow_solve == FlowSolve::kPose;
  for (size_t a = 0; a < active.size(); ++a) {
    NetworkEstimate& e = out[active[a]];
    const auto& in = frames[active[a]];
    const auto f = cell_flow[static_cast<int64_t>(a)];
    const auto inside = (f[0].abs() < d) & (f[1].abs() < d);
    const auto weight = torch::where(inside, f[2], torch::zeros_like(f[2]));
    const geometry::Pose& T_init = in_pass.pass_init[a];
    // Gauss-Newton starts from the network's correction T_pred^-1 = T_est * T_init^-1.
    const auto r =
        tensor::solve_correction_from_flow(in.scan_cpu, T_init, in.spec, stride, f.slice(0, 0, 2),
                                           weight, e.T_est * T_init.inverse(), so);
    e.T_est = r.T_corr * T_init;
  }
  const double solve_ms = ms_since(solve_start) / static_cast<double>(active.size());
  for (size_t i : active) out[i].solve_ms += solve_ms;
}
}  // namespace

void NetworkStage::pass(const std::vector<NetworkFrame>& frames,
                        const torch::Tensor& camera,
                        const std::vector<size_t>& active,
                        int64_t it,
                        std::vector<NetworkEstimate>& out,
                        torch::Tensor* correlation) {
  const int64_t K = options_.hypotheses;
  const PassInputs in_pass = project_hypotheses(frames, active, it, options_, out);
  const auto start = Clock::now();
  CorrelationGrabber grab;
  const auto T_pred =
      model::prediction_to_pose(net_->forward_observed(camera, torch::stack(in_pass.lidars), &grab))
          .to(torch::kCPU, torch::kFloat64);  // the copy synchronises
  const double network_ms = ms_since(start) / static_cast<double>(active.size());
  TORCH_CHECK(grab.f_corr.defined(), "NetworkStage: the model reported no correlation volume");
  // Hypothesis 0 of every frame, whose T_init is the frame's T_est.
  if (correlation) *correlation = grab.f_corr.slice(0, 0, grab.f_corr.size(0), K);
  const auto T_est = model::correct_extrinsic(T_pred, torch::stack(in_pass.inits));  // Eq. (10)
  take_estimates(T_est, K, active, network_ms, out);
  if (options_.flow_solve == FlowSolve::kOff) return;
  flow_solve_pass(frames, active, grab.f_corr, in_pass, net_->config(), options_, out);
}

}  // namespace calibformer::inference
