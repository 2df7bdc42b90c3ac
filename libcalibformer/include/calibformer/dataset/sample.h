#pragma once
/// @file Training/evaluation samples: image, scan, a deviation dT, T_init = dT * T_cam_lidar, the
/// LiDAR image projected with T_init, and the target dT. Random numbers are keyed on
/// (seed, epoch, index), so a sample never depends on thread timing or on other samples.
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <torch/types.h>

#include "calibformer/config/calib_config.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/geometry/input_geometry.h"
#include "calibformer/geometry/perturbation.h"

namespace calibformer::dataset {

struct PhotometricOptions {
  bool enabled = true;      ///< off for evaluation
  double brightness = 0.2;  ///< factor drawn from [1 - b, 1 + b]
  double contrast = 0.2;    ///< factor drawn from [1 - c, 1 + c]
  double saturation = 0.2;  ///< factor drawn from [1 - s, 1 + s]
};

struct SampleOptions {
  geometry::InputGeometry input;          ///< pad / resize geometry of the network input
  geometry::PerturbationRange deviation;  ///< range of dT
  PhotometricOptions photometric;
  int64_t num_loss_points = 2048;  ///< points per sample for the point-distance loss
  uint64_t seed = 0;
  /// > 0: each sample also carries the calibration flow on the grid of this stride (the feature
  /// stride of the correlation), the target of the auxiliary matching loss; 0: none.
  int64_t match_stride = 0;
  /// When set, sample i always gets (*fixed_deviations)[i] instead of a fresh deviation: a fixed,
  /// finite training set (memorisation checks, e.g. the tiny end-to-end test). One per frame.
  std::shared_ptr<const std::vector<geometry::Pose>> fixed_deviations;
  /// @throws ConfigError naming the field.
  void validate() const;
};

struct Sample {
  torch::Tensor camera;       ///< [3, H, W] float32, ImageNet-normalised RGB
  torch::Tensor lidar;        ///< [2, H, W] float32, depth / max_depth and reflectance
  torch::Tensor target;       ///< [4, 4] float32, dT (the network's target)
  torch::Tensor T_init;       ///< [4, 4] float64
  torch::Tensor T_cam_lidar;  ///< [4, 4] float64, ground truth
  torch::Tensor points;       ///< [P, 3] float32, LiDAR points in the true camera frame
  torch::Tensor flow;         ///< [3, H / s, W / s] tensor::calibration_flow; undefined if s = 0
  int64_t index = 0;          ///< dataset index
};

/// A batch: the same fields stacked along a new first dimension B.
struct Batch {
  torch::Tensor camera, lidar, target, T_init, T_cam_lidar, points;
  torch::Tensor flow;  ///< undefined when the samples carry none
  std::vector<int64_t> indices;
  /// Moves every tensor to `device` (non_blocking when pinned).
  Batch to(const torch::Device& device) const;
};

/// Stacks samples into a batch.
Batch collate(const std::vector<Sample>& samples);

/// The geometry of a config's input section.
geometry::InputGeometry input_geometry(const config::InputConfig& input);

class SampleMaker {
 public:
  /// @throws ConfigError when options are invalid. Images of any size are fitted to the input
  /// (dataset::read_network_image).
  SampleMaker(const KittiDataset* dataset, SampleOptions options);
  /// Builds sample `index` of `epoch`; `fixed_dT` replaces the random deviation (evaluation).
  /// @throws IoError / FormatError with "sequence NN, frame NNNNNN: ..." context.
  Sample make(size_t index,
              uint64_t epoch,
              const std::optional<geometry::Pose>& fixed_dT = {}) const;
  const KittiDataset& dataset() const { return *dataset_; }
  const SampleOptions& options() const { return options_; }

 private:
  const KittiDataset* dataset_;
  SampleOptions options_;
};

}  // namespace calibformer::dataset
