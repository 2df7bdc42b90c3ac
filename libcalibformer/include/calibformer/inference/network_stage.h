#pragma once
/// @file The network stage of calibration, per frame and without ground truth: from a starting
/// extrinsic T_start, project the scan, run CalibNet, T_est = T_pred^-1 * T_start (paper Eq. 10),
/// and feed T_est back as the next start until the update is small or a pass limit is reached.
/// Optional, ours: several starting hypotheses averaged per pass, and a Gauss-Newton solve on the
/// correlation's flow (docs/evaluation.md). Evaluation scores exactly what this returns; fusion
/// across frames is the caller's (calibrate::fuse_estimates).
#include <cstdint>
#include <string>
#include <vector>

#include <torch/types.h>

#include "calibformer/dataset/network_input.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/tensor/flow_solve.h"

namespace calibformer::inference {

/// What the correlation's flow adds to the network's estimate (docs/evaluation.md "Flow solve").
enum class FlowSolve {
  kOff,          ///< the network's T_pred only (the paper)
  kPose,         ///< 6-DoF Gauss-Newton on the correlation's flow, from the network's estimate
  kTranslation,  ///< rotation from the network, translation from the correlation's flow
};

/// "off" | "pose" | "translation". @throws ConfigError naming the field and the value.
FlowSolve parse_flow_solve(const std::string& name);
std::string to_string(FlowSolve mode);

/// +-10 cm / +-1 deg per axis: a fifth of the paper's +-0.5 m / +-5 deg training range.
geometry::PerturbationRange default_hypothesis_range();
/// Seed of the hypotheses' deviations, keyed on (frame key, pass * K + k).
inline constexpr uint64_t kHypothesisSeed = 0;

struct NetworkStageOptions {
  static constexpr int64_t kMaxIterations = 100;  ///< most passes accepted per frame
  static constexpr int64_t kMaxHypotheses = 256;  ///< most starting points accepted per pass
  /// Most passes per frame; each feeds its estimate back as the next start.
  int64_t iterations = 1;
  /// A frame stops after a pass whose update (T_est * T_start^-1) is below both (0, 0: always
  /// run `iterations` passes, the paper's evaluation).
  double min_update_m = 0.0;
  double min_update_rad = 0.0;
  FlowSolve flow_solve = FlowSolve::kOff;
  tensor::FlowSolveOptions flow_solve_options;
  /// Starting points per frame and pass: T_est and K - 1 others, delta_k * T_est with delta_k
  /// drawn in hypothesis_range (keyed on kHypothesisSeed, the frame key, the pass and k), whose
  /// estimates are averaged (geometry::average_poses). 1: the paper's single estimate.
  int64_t hypotheses = 1;
  geometry::PerturbationRange hypothesis_range = default_hypothesis_range();
  torch::Device device = torch::kCPU;
  /// @throws ConfigError naming the field (prefix "eval." as the evaluation's flags read).
  void validate() const;
};

/// One frame's network inputs, fixed across passes.
struct NetworkFrame {
  torch::Tensor camera;           ///< [3, H, W] on the device (dataset::network_camera_tensor)
  torch::Tensor scan;             ///< [N, 4] on the device
  torch::Tensor scan_cpu;         ///< the same on the CPU (flow solve)
  geometry::LidarImageSpec spec;  ///< the network's LiDAR image of this frame
  uint64_t key = 0;               ///< keys the hypotheses' deviations (the dataset index in eval)
};

/// Reads a frame for the network: the image fitted to the input by dataset::fit_network_image (any
/// size), the scan (io::read_scan) and its LiDAR-image spec. @throws IoError / FormatError.
NetworkFrame load_network_frame(const dataset::NetworkImage& image,
                                const torch::Tensor& scan,
                                uint64_t key,
                                const torch::Device& device);

struct NetworkEstimate {
  geometry::Pose T_est = geometry::Pose::Identity();  ///< after the last pass
  int64_t passes = 0;                                 ///< passes run (<= iterations)
  double last_update_m = 0.0;                         ///< translation of the last pass's update
  double last_update_rad = 0.0;
  double projection_ms = 0.0;  ///< LiDAR-image creation, all passes
  double network_ms = 0.0;     ///< forward pass (batch time / batch size), all passes
  double solve_ms = 0.0;       ///< flow solve, all passes
};

class NetworkStage {
 public:
  /// `net` is switched to eval mode and moved to options.device. @throws ConfigError.
  NetworkStage(model::CalibNet net, NetworkStageOptions options);

  /// Runs the frames as one batch from their starts (one per frame). With `first_correlation`
  /// set, it receives the first pass's correlation volume of hypothesis 0 of each frame, whose
  /// start is T_start (evaluation's matching diagnostic).
  std::vector<NetworkEstimate> run(const std::vector<NetworkFrame>& frames,
                                   const std::vector<geometry::Pose>& T_start,
                                   torch::Tensor* first_correlation = nullptr);

  model::CalibNet& net() { return net_; }
  const NetworkStageOptions& options() const { return options_; }

 private:
  /// One pass over the frames that are still active; returns the per-frame T_est.
  void pass(const std::vector<NetworkFrame>& frames,
            const torch::Tensor& camera,
            const std::vector<size_t>& active,
            int64_t it,
            std::vector<NetworkEstimate>& out,
            torch::Tensor* correlation);
  model::CalibNet net_;
  NetworkStageOptions options_;
};

}  // namespace calibformer::inference
