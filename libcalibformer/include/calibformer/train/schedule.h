#pragma once
/// @file Learning-rate schedule and dynamic loss scaling for mixed precision (LibTorch has no C++
/// GradScaler).
#include <cstdint>
#include <vector>

#include <torch/types.h>

#include "calibformer/config/train_config.h"

namespace calibformer::train {

/// Learning rate at optimiser step `step` of `total_steps` (steps_per_epoch for kStep).
/// Linear warm-up over warmup_steps, then constant, cosine to lr * min_lr_ratio, or step decay.
double learning_rate_at(const config::TrainConfig& cfg,
                        int64_t step,
                        int64_t total_steps,
                        int64_t steps_per_epoch);

/// Dynamic loss scaling: the loss is multiplied by scale() before backward; unscale_and_check()
/// divides the gradients back and reports whether all are finite. A non-finite step is skipped and
/// halves the scale; `growth_interval` finite steps in a row double it.
class LossScaler {
 public:
  explicit LossScaler(double initial_scale = 65536.0, int64_t growth_interval = 2000)
      : scale_(initial_scale), growth_interval_(growth_interval) {}
  double scale() const { return scale_; }
  void set_scale(double s) { scale_ = s; }
  /// Divides every defined gradient by scale(); returns true when they are all finite.
  bool unscale_and_check(const std::vector<torch::Tensor>& parameters);
  /// Updates the scale after a step (found_finite = result of unscale_and_check).
  void update(bool found_finite);

 private:
  double scale_;
  int64_t growth_interval_;
  int64_t good_steps_ = 0;
};

}  // namespace calibformer::train
