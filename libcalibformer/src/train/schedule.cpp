#include "calibformer/train/schedule.h"

#include <algorithm>
#include <cmath>

namespace calibformer::train {

double learning_rate_at(const config::TrainConfig& cfg,
                        int64_t step,
                        int64_t total_steps,
                        int64_t steps_per_epoch) {
  if (cfg.warmup_steps > 0 && step < cfg.warmup_steps) {
    return cfg.lr * static_cast<double>(step + 1) / static_cast<double>(cfg.warmup_steps);
  }
  switch (cfg.schedule) {
    case config::LrSchedule::kConstant:
      return cfg.lr;
    case config::LrSchedule::kStep: {
      const int64_t epoch = steps_per_epoch > 0 ? step / steps_per_epoch : 0;
      return cfg.lr * std::pow(cfg.step_gamma, static_cast<double>(epoch / cfg.step_epochs));
    }
    case config::LrSchedule::kCosine:
    default: {
      const double span = static_cast<double>(std::max<int64_t>(1, total_steps - cfg.warmup_steps));
      const double t = std::clamp(static_cast<double>(step - cfg.warmup_steps) / span, 0.0, 1.0);
      const double floor = cfg.lr * cfg.min_lr_ratio;
      return floor + 0.5 * (cfg.lr - floor) * (1.0 + std::cos(M_PI * t));
    }
  }
}

bool LossScaler::unscale_and_check(const std::vector<torch::Tensor>& parameters) {
  bool finite = true;
  const double inv = 1.0 / scale_;
  for (const auto& p : parameters) {
    auto g = p.grad();
    if (!g.defined()) continue;
    g.mul_(inv);
    if (finite && !torch::isfinite(g).all().item<bool>()) finite = false;
  }
  return finite;
}

void LossScaler::update(bool found_finite) {
  if (!found_finite) {
    scale_ = std::max(1.0, scale_ * 0.5);
    good_steps_ = 0;
    return;
  }
  if (++good_steps_ >= growth_interval_) {
    scale_ *= 2.0;
    good_steps_ = 0;
  }
}

}  // namespace calibformer::train
