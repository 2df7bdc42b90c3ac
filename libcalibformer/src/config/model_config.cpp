#include "calibformer/config/model_config.h"

#include "calibformer/core/str.h"

#include "validate_util.h"

namespace calibformer::config {

using detail::require_at_least;
using detail::require_in;

void BackboneConfig::validate() const {
  if (widths.size() != 4) {
    throw ConfigError(
        str("model.backbone.widths has ", widths.size(), " entries, expected 4 (layer1..layer4)"));
  }
  for (size_t i = 0; i < widths.size(); ++i) {
    require_in(str("model.backbone.widths[", i, "]"), widths[i], int64_t{1}, int64_t{4096});
  }
  require_in("model.backbone.camera_channels", camera_channels, int64_t{1}, int64_t{64});
  require_in("model.backbone.lidar_channels", lidar_channels, int64_t{1}, int64_t{64});
}

void DlaConfig::validate() const {
  if (upsampling_rate != 1 && upsampling_rate != 2 && upsampling_rate != 4 &&
      upsampling_rate != 8) {
    throw ConfigError(
        str("model.dla.upsampling_rate = ", upsampling_rate, ", expected 1, 2, 4 or 8"));
  }
  require_in("model.dla.out_channels", out_channels, int64_t{1}, int64_t{4096});
  require_in("model.dla.deformable_groups", deformable_groups, int64_t{1}, int64_t{64});
}

void CorrelationConfig::validate() const {
  require_in("model.correlation.num_heads", num_heads, int64_t{1}, int64_t{64});
  require_in("model.correlation.head_dim", head_dim, int64_t{1}, int64_t{1024});
  require_in("model.correlation.max_displacement", max_displacement, int64_t{1}, int64_t{32});
}

void DenseConfig::validate() const {
  require_in("model.dense.num_layers", num_layers, int64_t{0}, int64_t{64});
  require_in("model.dense.growth_rate", growth_rate, int64_t{1}, int64_t{1024});
}

void SwinConfig::validate() const {
  require_in("model.swin.depth", depth, int64_t{1}, int64_t{64});
  require_in("model.swin.num_heads", num_heads, int64_t{1}, int64_t{64});
  require_in("model.swin.window_size", window_size, int64_t{1}, int64_t{64});
  detail::require_positive("model.swin.mlp_ratio", mlp_ratio);
  require_in("model.swin.mlp_ratio", mlp_ratio, 0.0, 16.0);
}

void DecoderConfig::validate() const {
  require_in("model.decoder.num_layers", num_layers, int64_t{1}, int64_t{64});
  require_in("model.decoder.num_heads", num_heads, int64_t{1}, int64_t{64});
  require_in("model.decoder.ffn_dim", ffn_dim, int64_t{1}, int64_t{16384});
  require_in("model.decoder.num_queries", num_queries, int64_t{1}, int64_t{1024});
  require_in("model.decoder.pos_hidden", pos_hidden, int64_t{1}, int64_t{4096});
}

void HeadConfig::validate() const {
  require_in("model.head.hidden_dim", hidden_dim, int64_t{1}, int64_t{16384});
}

int64_t ModelConfig::correlation_heads() const {
  return correlation.mode == CorrelationMode::kMultiHead ? correlation.num_heads : 1;
}

int64_t ModelConfig::correlation_channels() const {
  const int64_t side = 2 * correlation.max_displacement + 1;
  return correlation_heads() * side * side;
}

int64_t ModelConfig::dense_input_channels() const {
  if (!correlation.geometry_features) return correlation_channels();
  return correlation_channels() + 3 * correlation_heads() + kLidarCellChannels;
}

void ModelConfig::validate() const {
  require_in("model.d_model", d_model, int64_t{1}, int64_t{4096});
  backbone.validate();
  dla.validate();
  correlation.validate();
  dense.validate();
  head.validate();
  if (encoder == EncoderType::kSwin) {
    swin.validate();
    detail::require_divisible("model.d_model", d_model, swin.num_heads, "model.swin.num_heads");
  }
  if (regressor == RegressorType::kTransformer) {
    decoder.validate();
    detail::require_divisible("model.d_model", d_model, decoder.num_heads,
                              "model.decoder.num_heads");
  } else if (encoder != EncoderType::kNone) {
    throw ConfigError(
        "model.regressor = mlp requires model.encoder = none (\"w/o transformer\" removes "
        "encoder and decoder), got model.encoder = swin");
  }
}

std::string to_string(CorrelationMode mode) {
  return mode == CorrelationMode::kMultiHead ? "multi_head" : "dot_product";
}
std::string to_string(EncoderType type) { return type == EncoderType::kSwin ? "swin" : "none"; }
std::string to_string(RegressorType type) {
  return type == RegressorType::kTransformer ? "transformer" : "mlp";
}

}  // namespace calibformer::config
