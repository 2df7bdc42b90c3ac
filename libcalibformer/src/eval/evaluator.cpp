#include "calibformer/eval/evaluator.h"

#include <c10/util/StringUtil.h>
#include <torch/cuda.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "calibformer/core/error.h"
#include "calibformer/core/progress.h"
#include "calibformer/data/image_io.h"
#include "calibformer/data/network_input.h"
#include "calibformer/data/velodyne_io.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/geometry/se3.h"
#include "calibformer/model/correlation.h"

namespace calibformer::eval {
namespace {
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// Waits for queued CUDA work so that wall-clock timings measure it (no-op on CPU).
void sync_device(const torch::Device& device) {
  if (device.is_cuda()) torch::cuda::synchronize(device.index());
}

/// Inputs of one frame that stay fixed across refinement iterations.
struct FrameInput {
  torch::Tensor camera;  ///< [3, H, W] on the device
  torch::Tensor scan;    ///< [N, 4] on the device
  torch::Tensor scan_cpu;  ///< the same on the CPU (flow solve, matching diagnostic)
  geometry::LidarImageSpec spec;
};

/// Keeps the correlation volume of a forward pass (flow solve, matching diagnostic).
class CorrelationGrabber : public model::ForwardObserver {
 public:
  void on_feature(const std::string& stage, const std::string& name,
                  const torch::Tensor& value) override {
    if (stage == "correlation" && name == "F_corr") f_corr = value;
  }
  torch::Tensor f_corr;
};

FrameInput load_frame(const data::KittiDataset& ds, size_t i, const EvalOptions& o) {
  const auto& seq = ds.sequence_of(i);
  try {
    const cv::Mat rgb = data::read_image_rgb(ds.image_path(
        i, static_cast<size_t>(o.image_offset), static_cast<size_t>(o.image_sequence_offset)));
    FrameInput in;
    in.camera = data::image_to_tensor(data::pad_and_resize(rgb, o.input)).to(o.device);
    in.scan_cpu = data::read_velodyne_bin(ds.scan_path(i));
    in.scan = in.scan_cpu.to(o.device);  // no copy on the CPU
    // The scan is projected as its own sequence's camera sees it, whatever image it is paired
    // with (the sizes are equal but for a swapped image of another size).
    in.spec = geometry::network_lidar_spec(o.input, seq.calib.K, seq.width, seq.height);
    return in;
  } catch (const Error& e) {
    throw FormatError(c10::str("frame ", ds.frame_name(i), ": ", e.what()));
  }
}
}  // namespace

FlowMatch compare_flow(const torch::Tensor& measured, const torch::Tensor& truth,
                       int64_t max_displacement) {
  TORCH_CHECK(measured.dim() == 3 && measured.size(0) == 3 && measured.sizes() == truth.sizes(),
              "compare_flow: expected measured and truth [3, h, w] of one size, got ",
              measured.sizes(), " and ", truth.sizes());
  const auto m = measured.to(torch::kCPU, torch::kFloat64);
  const auto t = truth.to(torch::kCPU, torch::kFloat64);
  const auto d = static_cast<double>(max_displacement);
  const auto cells = (t[2] > 0) & (t[0].abs() <= d) & (t[1].abs() <= d);
  FlowMatch out;
  out.cells = cells.sum().item<int64_t>();
  if (out.cells == 0) return out;
  const auto err2 = (m[0] - t[0]).pow(2) + (m[1] - t[1]).pow(2);
  const auto true2 = t[0].pow(2) + t[1].pow(2);
  out.error_rms_cells = std::sqrt(err2.masked_select(cells).mean().item<double>());
  out.truth_rms_cells = std::sqrt(true2.masked_select(cells).mean().item<double>());
  return out;
}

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
  throw ConfigError(c10::str("eval.flow_solve = '", name,
                             "', expected one of: off, pose, translation"));
}

std::string to_string(FlowSolve mode) {
  switch (mode) {
    case FlowSolve::kPose: return "pose";
    case FlowSolve::kTranslation: return "translation";
    case FlowSolve::kOff: break;
  }
  return "off";
}

void EvalOptions::validate() const {
  input.validate();
  if (batch_size <= 0)
    throw ConfigError(c10::str("eval.batch_size = ", batch_size, ", expected > 0"));
  if (iterations <= 0)
    throw ConfigError(c10::str("eval.iterations = ", iterations, ", expected > 0"));
  if (max_frames < 0)
    throw ConfigError(c10::str("eval.max_frames = ", max_frames, ", expected >= 0"));
  if (image_offset < 0)
    throw ConfigError(c10::str("eval.image_offset = ", image_offset, ", expected >= 0"));
  if (image_sequence_offset < 0) {
    throw ConfigError(c10::str("eval.image_sequence_offset = ", image_sequence_offset,
                               ", expected >= 0"));
  }
  flow_solve_options.validate();
  if (hypotheses <= 0)
    throw ConfigError(c10::str("eval.hypotheses = ", hypotheses, ", expected > 0"));
  try {
    hypothesis_range.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(c10::str("eval.hypothesis_range (--hypothesis-t-cm, --hypothesis-r-deg): ",
                               e.what()));
  }
  if (hypotheses > 1 && flow_solve != FlowSolve::kOff) {
    throw ConfigError(c10::str("eval.hypotheses = ", hypotheses, " with flow_solve = ",
                               to_string(flow_solve), ": the flow solve refines one estimate, "
                               "expected hypotheses = 1 or flow_solve = off"));
  }
}

void EvalOptions::validate_for(const data::KittiDataset& dataset) const {
  validate();
  const auto num_sequences = static_cast<int64_t>(dataset.sequences().size());
  if (image_sequence_offset > 0 &&
      (num_sequences < 2 || image_sequence_offset % num_sequences == 0)) {
    throw ConfigError(c10::str("eval.image_sequence_offset = ", image_sequence_offset,
                               " is a multiple of the split's ", num_sequences,
                               " sequence(s): every scan would keep its own sequence's images; "
                               "expected a split of >= 2 sequences and an offset that is not a "
                               "multiple of their number"));
  }
}

Evaluator::Evaluator(model::CalibNet net, EvalOptions options)
    : net_(std::move(net)), options_(std::move(options)) {
  options_.validate();
  net_->to(options_.device);
  net_->eval();
}

std::vector<FrameResult> Evaluator::run(const data::KittiDataset& dataset,
                                        const std::vector<geometry::Pose>& dT) {
  size_t n = dataset.size();
  if (options_.max_frames > 0) n = std::min(n, static_cast<size_t>(options_.max_frames));
  TORCH_CHECK(dT.size() >= n, "Evaluator::run: ", dT.size(), " deviations for ", n, " frames");
  options_.validate_for(dataset);
  torch::NoGradGuard no_grad;
  std::vector<FrameResult> results(n);
  std::unique_ptr<core::ProgressBar> bar;
  if (options_.progress) {
    bar = std::make_unique<core::ProgressBar>("eval", static_cast<int64_t>(n), "frame");
  }
  for (size_t begin = 0; begin < n; begin += static_cast<size_t>(options_.batch_size)) {
    const size_t end = std::min(n, begin + static_cast<size_t>(options_.batch_size));
    run_batch(dataset, dT, begin, end, results);
    if (bar) bar->update(static_cast<int64_t>(end));
  }
  if (bar) bar->finish();
  return results;
}

void Evaluator::run_batch(const data::KittiDataset& dataset,
                          const std::vector<geometry::Pose>& dT,
                          size_t begin,
                          size_t end,
                          std::vector<FrameResult>& results) {
  const auto& o = options_;
  const auto batch_start = Clock::now();
  std::vector<FrameInput> inputs;
  std::vector<torch::Tensor> cameras;
  for (size_t i = begin; i < end; ++i) {
    FrameResult& r = results[i];
    r.index = static_cast<int64_t>(i);
    r.name = dataset.frame_name(i);
    r.T_gt = dataset.sequence_of(i).calib.T_cam_lidar;
    r.T_init = dT[i] * r.T_gt;
    r.T_est = r.T_init;
    inputs.push_back(load_frame(dataset, i, o));
    cameras.push_back(inputs.back().camera);
  }
  const int64_t K = o.hypotheses;
  // [B, 3, H, W], each frame K times in a row (frame-major, as the hypotheses below).
  const auto camera =
      K == 1 ? torch::stack(cameras) : torch::stack(cameras).repeat_interleave(K, 0);
  const auto batch = static_cast<double>(end - begin);
  const auto& mc = net_->config();
  const int64_t d = mc.correlation.max_displacement, stride = mc.feature_stride();
  const auto cell_flow_of = [&](const torch::Tensor& f_corr) {
    return model::correlation_cell_flow(f_corr, mc.correlation_heads(), d)
        .to(torch::kCPU, torch::kFloat64);
  };
  torch::Tensor first_f_corr;  // the diagnostic reads the first pass, whose T_init is r.T_init
  for (int64_t it = 0; it < o.iterations; ++it) {
    std::vector<torch::Tensor> lidars, inits;
    std::vector<geometry::Pose> pass_init;  // this pass's T_init per frame
    for (size_t i = begin; i < end; ++i) {
      sync_device(o.device);
      const auto start = Clock::now();
      const auto& in = inputs[i - begin];
      for (int64_t k = 0; k < K; ++k) {
        // Hypothesis 0 is the estimate itself; the others start from delta_k * T_est.
        const geometry::Pose T_start =
            k == 0 ? results[i].T_est
                   : geometry::sample_perturbation(o.hypothesis_range, kHypothesisSeed, i,
                                                   static_cast<uint64_t>(it * K + k)) *
                         results[i].T_est;
        lidars.push_back(geometry::project_lidar_image(in.scan, T_start, in.spec));
        inits.push_back(geometry::pose_to_tensor(T_start, torch::kFloat64));
      }
      sync_device(o.device);
      results[i].projection_ms += ms_since(start);
      pass_init.push_back(results[i].T_est);
    }
    const auto start = Clock::now();
    CorrelationGrabber grab;
    const auto T_pred =
        model::prediction_to_pose(net_->forward_observed(camera, torch::stack(lidars), &grab))
            .to(torch::kCPU, torch::kFloat64);  // the copy synchronises
    const double network_ms = ms_since(start) / batch;
    TORCH_CHECK(grab.f_corr.defined(), "Evaluator: the model reported no correlation volume");
    // The diagnostic reads hypothesis 0 of every frame, whose T_init is the frame's T_est.
    if (it == 0) first_f_corr = grab.f_corr.slice(0, 0, grab.f_corr.size(0), K);
    const auto T_est = model::correct_extrinsic(T_pred, torch::stack(inits));  // Eq. (10)
    for (size_t i = begin; i < end; ++i) {
      results[i].network_ms += network_ms;
      const auto row = static_cast<int64_t>(i - begin) * K;
      if (K == 1) {
        results[i].T_est = geometry::pose_from_tensor(T_est[row]);
        continue;
      }
      std::vector<geometry::Pose> estimates;
      for (int64_t k = 0; k < K; ++k) {
        estimates.push_back(geometry::pose_from_tensor(T_est[row + k]));
      }
      results[i].T_est = geometry::average_poses(estimates);
    }
    if (o.flow_solve == FlowSolve::kOff) continue;
    const auto solve_start = Clock::now();
    const auto cell_flow = cell_flow_of(grab.f_corr);
    auto so = o.flow_solve_options;
    so.solve_rotation = o.flow_solve == FlowSolve::kPose;
    for (size_t i = begin; i < end; ++i) {
      const auto b = static_cast<int64_t>(i - begin);
      const auto f = cell_flow[b];
      const auto inside = (f[0].abs() < d) & (f[1].abs() < d);
      const auto weight = torch::where(inside, f[2], torch::zeros_like(f[2]));
      const geometry::Pose& T_init = pass_init[i - begin];
      // Gauss-Newton starts from the network's correction T_pred^-1 = T_est * T_init^-1.
      const auto r = geometry::solve_correction_from_flow(
          inputs[i - begin].scan_cpu, T_init, inputs[i - begin].spec, stride, f.slice(0, 0, 2),
          weight, results[i].T_est * T_init.inverse(), so);
      results[i].T_est = r.T_corr * T_init;
    }
    const double solve_ms = ms_since(solve_start) / batch;
    for (size_t i = begin; i < end; ++i) results[i].solve_ms += solve_ms;
  }
  const double total_ms = ms_since(batch_start) / batch;
  const auto first_flow = cell_flow_of(first_f_corr);
  for (size_t i = begin; i < end; ++i) {
    FrameResult& r = results[i];
    r.total_ms = total_ms;
    r.initial = geometry::pose_error(r.T_init, r.T_gt);
    r.model = geometry::pose_error(r.T_est, r.T_gt);
    const auto& in = inputs[i - begin];
    const auto truth = geometry::calibration_flow(in.scan_cpu, r.T_init, r.T_gt, in.spec, stride);
    r.match = compare_flow(first_flow[static_cast<int64_t>(i - begin)], truth, d);
  }
}

}  // namespace calibformer::eval
