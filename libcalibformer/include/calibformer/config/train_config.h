#pragma once
/// @file Training and data configuration. Composed into CalibConfig by calib_config.h.
#include <cstdint>
#include <string>

namespace calibformer::config {

/// How training samples are made (paper Sec. IV-A).
struct DataConfig {
  double max_translation_m = 0.5;  ///< deviation bound t per axis [m] (paper: 0.5 or 0.25)
  double max_rotation_deg = 5.0;   ///< deviation bound r per axis [deg] (paper: 5 or 10)
  std::string sampler = "euler";   ///< "euler" (LCCNet, per-axis uniform) or "axis_angle"
  bool photometric = true;         ///< photometric augmentation of the camera image
  double brightness = 0.2;         ///< jitter factor bounds, each in [0, 1)
  double contrast = 0.2;
  double saturation = 0.2;
  double val_fraction = 0.1;     ///< "paper", "adapt": validation = last share of each sequence
  int64_t max_val_frames = 512;  ///< validation frames used per evaluation (evenly spaced)
  void validate() const;
};

enum class LrSchedule { kConstant, kCosine, kStep };

/// Optimiser and loop (paper: Adam, lr 5e-4, batch 256, 500 epochs).
struct TrainConfig {
  double lr = 5e-4;  ///< Adam learning rate
  double weight_decay = 0.0;
  LrSchedule schedule = LrSchedule::kCosine;
  int64_t warmup_steps = 0;    ///< linear warm-up from 0
  double min_lr_ratio = 0.01;  ///< cosine floor as a fraction of lr
  int64_t step_epochs = 100;   ///< kStep: multiply by step_gamma every step_epochs
  double step_gamma = 0.5;
  double grad_clip_norm = 10.0;  ///< global gradient-norm clip; 0 disables
  int64_t batch_size = 256;      ///< global batch (split over data-parallel ranks)
  int64_t epochs = 500;
  int64_t num_workers = 2;  ///< loader threads
  int64_t prefetch = 4;     ///< batches built ahead
  int64_t seed = 0;         ///< model init, sample keys and shuffling
  bool amp = false;         ///< mixed precision with dynamic loss scaling (CUDA only)
  int64_t val_every_epochs = 1;
  int64_t checkpoint_every_steps = 200;  ///< also at every epoch end; 0 = epoch ends only
  void validate() const;
};

}  // namespace calibformer::config
