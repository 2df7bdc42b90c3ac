#pragma once
/// @file The training loop: Adam, lr schedule, gradient clipping, optional mixed precision,
/// validation, CSV log + PNG curves, atomic checkpoints (last.pt, best.pt) and exact resume;
/// optionally data parallel over processes (distributed.h, docs/training.md).
#include <filesystem>
#include <optional>
#include <string>

#include <torch/types.h>

#include "calibformer/config/calib_config.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/train/distributed.h"

namespace calibformer::train {

struct TrainRunOptions {
  std::filesystem::path data_root;  ///< KITTI odometry-layout root
  std::filesystem::path
      out_dir;  ///< run folder: last.pt, best.pt, log.csv, curves.png, config.yaml
  std::string preset = "synthetic";  ///< split preset (dataset::split_preset)
  bool resume = false;               ///< continue from out_dir/last.pt when it exists
  double max_minutes = 0.0;  ///< stop (with a checkpoint) after this wall time; 0 = no limit
  std::optional<int64_t> max_steps;  ///< stop after this many optimiser steps (tests, benchmarks)
  torch::Device device = torch::kCPU;
  bool progress = true;  ///< progress bar on stderr (rank 0 only)
  /// Optional perturbation CSV (frame = training-split index): train on these fixed deviations
  /// instead of fresh ones each epoch. For memorisation checks only (docs/training.md).
  std::filesystem::path train_perturbations;
  /// Optional checkpoint whose weights start the run (fine-tuning, `calibformer adapt`), loaded
  /// before step 0 when the run does not resume from out_dir/last.pt. Its weights must fit
  /// cfg.model (checked by name and shape; float16 weights are cast to float32).
  std::filesystem::path init_weights;
  /// Optional text written into every checkpoint of the run (model::kCheckpointMetadataKey).
  std::string checkpoint_metadata;
  /// Data parallel: train.batch_size is the global batch, each rank takes batch_size /
  /// world_size of it; only rank 0 writes into out_dir. world_size 1 = one process.
  DistributedOptions distributed;
};

struct TrainSummary {
  int64_t steps = 0;
  int64_t epochs_done = 0;
  double samples_per_s = 0.0;
  double last_loss = 0.0;
  double best_score = 0.0;           ///< validation score of best.pt (see docs/training.md)
  double val_translation_cm = -1.0;  ///< last validation: mean translation L2 [cm]; -1 = none
  double val_rotation_deg = -1.0;    ///< last validation: mean geodesic angle [deg]; -1 = none
  bool stopped_by_time = false;
};

/// Validation score: translation L2 mean [cm] + 10 * geodesic mean [deg] (1 cm ~ 0.1 deg).
double validation_score(double translation_l2_cm, double geodesic_deg);

/// Runs (or resumes) training. With world_size > 1 every rank calls this with the same config
/// and options except distributed.rank; the summary of rank 0 holds the validation results.
/// @throws ConfigError, IoError, FormatError; Error when the loss becomes NaN/Inf (the last good
/// checkpoint is kept) or, data parallel, when the ranks cannot communicate or start from
/// different checkpoints.
TrainSummary run_training(const config::CalibConfig& cfg, const TrainRunOptions& options);

}  // namespace calibformer::train
