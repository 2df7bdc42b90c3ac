#pragma once
/// @file The training loop: Adam, lr schedule, gradient clipping, optional mixed precision,
/// validation, CSV log + PNG curves, atomic checkpoints (last.pt, best.pt) and exact resume.
#include <filesystem>
#include <optional>
#include <string>

#include <torch/types.h>

#include "calibformer/config/calib_config.h"
#include "calibformer/data/kitti_dataset.h"

namespace calibformer::train {

struct TrainRunOptions {
  std::filesystem::path data_root;   ///< KITTI odometry-layout root
  std::filesystem::path out_dir;     ///< run folder: last.pt, best.pt, log.csv, curves.png, config.yaml
  std::string preset = "synthetic";  ///< split preset (data::split_preset)
  bool resume = false;               ///< continue from out_dir/last.pt when it exists
  double max_minutes = 0.0;          ///< stop (with a checkpoint) after this wall time; 0 = no limit
  std::optional<int64_t> max_steps;  ///< stop after this many optimiser steps (tests, benchmarks)
  torch::Device device = torch::kCPU;
  bool progress = true;              ///< progress bar on stderr
};

struct TrainSummary {
  int64_t steps = 0;
  int64_t epochs_done = 0;
  double samples_per_s = 0.0;
  double last_loss = 0.0;
  double best_score = 0.0;            ///< validation score of best.pt (see docs/training.md)
  double val_translation_cm = -1.0;   ///< last validation: mean translation L2 [cm]; -1 = none
  double val_rotation_deg = -1.0;     ///< last validation: mean geodesic angle [deg]; -1 = none
  bool stopped_by_time = false;
};

/// Validation score: translation L2 mean [cm] + 10 * geodesic mean [deg] (1 cm ~ 0.1 deg).
double validation_score(double translation_l2_cm, double geodesic_deg);

/// Runs (or resumes) training. @throws ConfigError, IoError, FormatError; Error when the loss
/// becomes NaN/Inf (the last good checkpoint is kept).
TrainSummary run_training(const config::CalibConfig& cfg, const TrainRunOptions& options);

}  // namespace calibformer::train
