#include "calibformer/eval/evaluator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/core/progress.h"
#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/lidar_image.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/model/correlation.h"
#include "calibformer/tensor/lidar_image.h"

namespace calibformer::eval {
namespace {
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// The frame's network inputs: its image (or the offset one, eval --image-offset) fitted to the
/// network, and its scan, projected as its own sequence's camera sees it.
inference::NetworkFrame load_frame(const dataset::KittiDataset& ds,
                                   size_t i,
                                   const EvalOptions& o) {
  const auto& seq = ds.sequence_of(i);
  try {
    const auto offset = static_cast<size_t>(o.image_offset);
    const auto sequence_offset = static_cast<size_t>(o.image_sequence_offset);
    // A swapped image may come from a sequence of another size: its size is not checked, and
    // the spec stays the scan's own sequence's.
    const bool swapped = offset > 0 || sequence_offset > 0;
    auto image =
        dataset::read_network_image(ds.image_path(i, offset, sequence_offset), seq.calib.K, o.input,
                                    swapped ? 0 : seq.width, swapped ? 0 : seq.height);
    if (swapped) {
      image.spec = geometry::fitted_lidar_spec(o.input, seq.calib.K, seq.width, seq.height);
    }
    return inference::load_network_frame(
        image, dataset::points_tensor(io::read_velodyne_bin(ds.scan_path(i))),
        static_cast<uint64_t>(i), o.network.device);
  } catch (const Error& e) {
    throw FormatError(c10::str("frame ", ds.frame_name(i), ": ", e.what()));
  }
}
}  // namespace

FlowMatch compare_flow(const torch::Tensor& measured,
                       const torch::Tensor& truth,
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

void EvalOptions::validate() const {
  input.validate();
  if (batch_size <= 0)
    throw ConfigError(c10::str("eval.batch_size = ", batch_size, ", expected > 0"));
  if (max_frames < 0)
    throw ConfigError(c10::str("eval.max_frames = ", max_frames, ", expected >= 0"));
  if (image_offset < 0)
    throw ConfigError(c10::str("eval.image_offset = ", image_offset, ", expected >= 0"));
  if (image_sequence_offset < 0) {
    throw ConfigError(
        c10::str("eval.image_sequence_offset = ", image_sequence_offset, ", expected >= 0"));
  }
  network.validate();
}

void EvalOptions::validate_for(const dataset::KittiDataset& dataset) const {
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
    : stage_(std::move(net), (options.validate(), options.network)), options_(std::move(options)) {}

std::vector<FrameResult> Evaluator::run(const dataset::KittiDataset& dataset,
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

void Evaluator::run_batch(const dataset::KittiDataset& dataset,
                          const std::vector<geometry::Pose>& dT,
                          size_t begin,
                          size_t end,
                          std::vector<FrameResult>& results) {
  const auto batch_start = Clock::now();
  std::vector<inference::NetworkFrame> inputs;
  std::vector<geometry::Pose> starts;
  for (size_t i = begin; i < end; ++i) {
    FrameResult& r = results[i];
    r.index = static_cast<int64_t>(i);
    r.name = dataset.frame_name(i);
    r.T_gt = dataset.sequence_of(i).calib.T_cam_lidar;
    r.T_init = dT[i] * r.T_gt;
    inputs.push_back(load_frame(dataset, i, options_));
    starts.push_back(r.T_init);
  }
  torch::Tensor first_f_corr;  // the diagnostic reads the first pass, whose T_init is r.T_init
  const auto estimates = stage_.run(inputs, starts, &first_f_corr);
  const double total_ms = ms_since(batch_start) / static_cast<double>(end - begin);
  const auto& mc = stage_.net()->config();
  const int64_t d = mc.correlation.max_displacement, stride = mc.feature_stride();
  const auto first_flow = model::correlation_cell_flow(first_f_corr, mc.correlation_heads(), d)
                              .to(torch::kCPU, torch::kFloat64);
  for (size_t i = begin; i < end; ++i) {
    FrameResult& r = results[i];
    const auto& e = estimates[i - begin];
    r.T_est = e.T_est;
    r.projection_ms = e.projection_ms;
    r.network_ms = e.network_ms;
    r.solve_ms = e.solve_ms;
    r.total_ms = total_ms;
    r.initial = geometry::pose_error(r.T_init, r.T_gt);
    r.model = geometry::pose_error(r.T_est, r.T_gt);
    const auto& in = inputs[i - begin];
    const auto truth = tensor::calibration_flow(in.scan_cpu, r.T_init, r.T_gt, in.spec, stride);
    r.match = compare_flow(first_flow[static_cast<int64_t>(i - begin)], truth, d);
  }
}

}  // namespace calibformer::eval
