#pragma once
/// @file The flags that control a training run, shared by `train` and `adapt`: --resume,
/// --max-minutes, --max-steps and --device.
#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "calibformer/train/trainer.h"

namespace calibformer::cli {

struct RunControlOptions {
  bool resume = false;
  double max_minutes = 0.0;  ///< 0: no limit
  int64_t max_steps = 0;     ///< 0: no limit; < 0 is refused (run_training)
  std::string device = "cpu";
};

void add_run_control_options(CLI::App* cmd, RunControlOptions* options);

/// Sets the run's resume, limits and device. @throws ConfigError for a device that is unknown.
void apply_run_control_options(const RunControlOptions& options, train::TrainRunOptions* run);

}  // namespace calibformer::cli
