#include "calibformer/config/train_config.h"

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

#include "validate_util.h"

namespace calibformer::config {

using detail::require_at_least;

void DataConfig::validate() const {
  require_at_least("data.max_translation_m", max_translation_m, 0.0);
  require_at_least("data.max_rotation_deg", max_rotation_deg, 0.0);
  if (max_rotation_deg > 180.0) {
    throw ConfigError(str("data.max_rotation_deg = ", max_rotation_deg, ", expected <= 180"));
  }
  if (sampler != "euler" && sampler != "axis_angle") {
    throw ConfigError(str("data.sampler = ", sampler, ", expected euler | axis_angle"));
  }
  for (const auto& [name, v] : {std::pair<const char*, double>{"data.brightness", brightness},
                                {"data.contrast", contrast},
                                {"data.saturation", saturation}}) {
    if (!(v >= 0.0 && v < 1.0)) throw ConfigError(str(name, " = ", v, ", expected in [0, 1)"));
  }
  if (!(val_fraction > 0.0 && val_fraction < 1.0)) {
    throw ConfigError(str("data.val_fraction = ", val_fraction, ", expected in (0, 1)"));
  }
  require_at_least("data.max_val_frames", max_val_frames, int64_t{1});
}

void TrainConfig::validate() const {
  detail::require_positive("train.lr", lr);
  require_at_least("train.weight_decay", weight_decay, 0.0);
  require_at_least("train.warmup_steps", warmup_steps, int64_t{0});
  if (!(min_lr_ratio >= 0.0 && min_lr_ratio <= 1.0)) {
    throw ConfigError(str("train.min_lr_ratio = ", min_lr_ratio, ", expected in [0, 1]"));
  }
  require_at_least("train.step_epochs", step_epochs, int64_t{1});
  detail::require_positive("train.step_gamma", step_gamma);
  require_at_least("train.grad_clip_norm", grad_clip_norm, 0.0);
  require_at_least("train.batch_size", batch_size, int64_t{1});
  require_at_least("train.epochs", epochs, int64_t{1});
  require_at_least("train.num_workers", num_workers, int64_t{0});
  require_at_least("train.prefetch", prefetch, int64_t{1});
  require_at_least("train.seed", seed, int64_t{0});
  require_at_least("train.val_every_epochs", val_every_epochs, int64_t{1});
  require_at_least("train.checkpoint_every_steps", checkpoint_every_steps, int64_t{0});
}

}  // namespace calibformer::config
