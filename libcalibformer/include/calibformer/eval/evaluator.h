#pragma once
/// @file Evaluation of a trained CalibNet on a test split with fixed deviations (paper Sec. IV-C):
/// per frame the initial error (T_init vs T_gt), the model's error (T_est = T_pred^-1 * T_init vs
/// T_gt) and the latency of the projection, the network and the whole frame. The estimates are
/// inference::NetworkStage's, per frame and without fusion; evaluation only scores them.
#include <cstdint>
#include <string>
#include <vector>

#include <torch/types.h>

#include "calibformer/config/calib_config.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/inference/network_stage.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/model/calib_net.h"
#include "calibformer/tensor/flow_solve.h"

namespace calibformer::eval {

// The network stage's options, under the names evaluation has always used.
using inference::default_hypothesis_range;
using inference::FlowSolve;
using inference::kHypothesisSeed;
using inference::parse_flow_solve;
using inference::to_string;

/// Evaluation's options: the network stage's, and evaluation's own.
struct EvalOptions {
  /// iterations: passes with T_est fed back as the next T_init, run in full (the minimum update
  /// stays 0); flow_solve; hypotheses (docs/evaluation.md "Hypotheses"); device.
  inference::NetworkStageOptions network;
  geometry::InputGeometry input;  ///< must match the checkpoint's input config
  int64_t batch_size = 8;         ///< frames per forward pass
  int64_t max_frames = 0;         ///< evaluate only the first N frames; 0 = all
  /// > 0: pair each scan with the image this many frames later in its sequence (wrapping), the
  /// check that a model uses the camera: a model that calibrates must get much worse (a model
  /// that reads the deviation from the LiDAR image alone does not). 0: the true pairs.
  int64_t image_offset = 0;
  /// > 0: pair each scan with an image of the sequence this many places later in the dataset's
  /// list (wrapping; same frame position, plus image_offset), i.e. of another rig where the
  /// sequences' mounts differ. A model that reads the camera's pose from the road scene
  /// (horizon, road plane) survives image_offset but not this (docs/evaluation.md).
  int64_t image_sequence_offset = 0;
  bool progress = false;  ///< draw a progress bar on stderr
  /// @throws ConfigError naming the field.
  void validate() const;
  /// validate(), and image_sequence_offset against the dataset (run() calls it too).
  /// @throws ConfigError when the offset is > 0 and the dataset has < 2 sequences or the offset
  /// is a multiple of their number (every scan would keep its own sequence's images).
  void validate_for(const dataset::KittiDataset& dataset) const;
};

/// How well the correlation matches (docs/evaluation.md "Matching quality"): its flow per cell
/// (model::correlation_cell_flow) against the true calibration flow (tensor::calibration_flow
/// from T_init to T_gt), over the cells that hold points and whose true flow lies inside the
/// window (the cells the matching loss trains). A correlation that matches nothing scores
/// error ~ truth; a perfect one error 0.
struct FlowMatch {
  int64_t cells = 0;
  double error_rms_cells = 0.0;  ///< rms over cells of |measured - true flow| [cells]
  double truth_rms_cells = 0.0;  ///< rms over the same cells of |true flow| (= a zero flow's error)
};

/// @param measured [3, h, w] flow x, flow y [cells], confidence (model::correlation_cell_flow)
/// @param truth [3, h, w] flow x, flow y [cells], point count (tensor::calibration_flow)
FlowMatch compare_flow(const torch::Tensor& measured,
                       const torch::Tensor& truth,
                       int64_t max_displacement);

/// One test frame. Errors follow docs/frames.md: E = T_est * T_gt^-1.
struct FrameResult {
  int64_t index = 0;                                   ///< dataset index
  std::string name;                                    ///< "00/000123"
  geometry::Pose T_gt = geometry::Pose::Identity();    ///< ground-truth T_cam_lidar
  geometry::Pose T_init = geometry::Pose::Identity();  ///< dT * T_gt
  geometry::Pose T_est = geometry::Pose::Identity();   ///< after the last iteration
  geometry::PoseError initial;                         ///< pose_error(T_init, T_gt)
  geometry::PoseError model;                           ///< pose_error(T_est, T_gt)
  double projection_ms = 0.0;                          ///< LiDAR-image creation, all iterations
  double network_ms = 0.0;  ///< forward pass (batch time / batch size), all iterations
  double solve_ms = 0.0;    ///< flow solve, all iterations (0 with FlowSolve::kOff)
  double total_ms = 0.0;    ///< whole frame incl. image and scan loading (batch time / B)
  FlowMatch match;          ///< the first pass's correlation against the truth (not timed)
};

class Evaluator {
 public:
  /// `net` is switched to eval mode and moved to options.device. @throws ConfigError.
  Evaluator(model::CalibNet net, EvalOptions options);

  /// Runs the model over the dataset (photometric augmentation off). `dT` holds one deviation
  /// per evaluated frame (see io::deviations_for_frames); T_init = dT * T_gt.
  /// @throws IoError / FormatError with the frame's name.
  std::vector<FrameResult> run(const dataset::KittiDataset& dataset,
                               const std::vector<geometry::Pose>& dT);

  const EvalOptions& options() const { return options_; }

 private:
  void run_batch(const dataset::KittiDataset& dataset,
                 const std::vector<geometry::Pose>& dT,
                 size_t begin,
                 size_t end,
                 std::vector<FrameResult>& results);
  inference::NetworkStage stage_;
  EvalOptions options_;
};

}  // namespace calibformer::eval
