#include "calibformer/config/calib_config.h"

#include "calibformer/core/str.h"

#include "validate_util.h"

namespace calibformer::config {

using detail::require_at_least;

void InputConfig::validate() const {
  detail::require_in("input.pad_width", pad_width, int64_t{1}, int64_t{8192});
  detail::require_in("input.pad_height", pad_height, int64_t{1}, int64_t{8192});
  detail::require_in("input.net_width", net_width, int64_t{32}, int64_t{8192});
  detail::require_in("input.net_height", net_height, int64_t{32}, int64_t{8192});
  detail::require_divisible("input.net_width", net_width, 32, "the backbone stride");
  detail::require_divisible("input.net_height", net_height, 32, "the backbone stride");
  detail::require_positive("input.max_depth_m", max_depth_m);
}

void LossConfig::validate() const {
  require_at_least("loss.lambda_t", lambda_t, 0.0);
  require_at_least("loss.lambda_r", lambda_r, 0.0);
  require_at_least("loss.lambda_p", lambda_p, 0.0);
  detail::require_positive("loss.smooth_l1_beta", smooth_l1_beta);
  require_at_least("loss.num_points", num_points, int64_t{1});
  require_at_least("loss.lambda_match", lambda_match, 0.0);
}

void CalibConfig::validate() const {
  input.validate();
  model.validate();
  loss.validate();
  data.validate();
  train.validate();
  // Cross-section constraints: the Swin windows must tile the feature map exactly.
  if (model.encoder == EncoderType::kSwin) {
    const int64_t stride = model.feature_stride();
    const int64_t w = model.swin.window_size;
    const int64_t map_w = input.net_width / stride, map_h = input.net_height / stride;
    if (map_w % w != 0 || map_h % w != 0) {
      throw ConfigError(str("model.swin.window_size = ", w, " does not divide the ", map_w, "x",
                            map_h, " feature map (input.net_width x net_height / ", stride, ")"));
    }
  }
}

}  // namespace calibformer::config
