#pragma once
/// @file Network configuration (docs/model.md lists every default and where it comes from).
#include <cstdint>
#include <string>
#include <vector>

namespace calibformer::config {

/// ResNet-18 feature branches (camera, LiDAR, query). Widths other than torchvision's
/// {64, 128, 256, 512} make the backbone narrower (configs/cpu.yaml, configs/tiny.yaml);
/// pretrained weights then no longer load.
struct BackboneConfig {
  std::vector<int64_t> widths = {64, 128, 256, 512};  ///< channels of layer1..layer4
  int64_t camera_channels = 3;                        ///< camera image channels (RGB)
  int64_t lidar_channels = 2;                         ///< LiDAR image channels (depth, intensity)
  void validate() const;
};

/// Enhanced deep layer aggregation (CenterTrack's DLAUp + IDAUp with DCNv2 nodes).
struct DlaConfig {
  int64_t upsampling_rate = 4;    ///< in {1, 2, 4, 8}; output stride = 32 / rate
  int64_t out_channels = 64;      ///< channels of F_cam and F_lidar
  int64_t deformable_groups = 1;  ///< offset groups of every DCN node
  void validate() const;
};

enum class CorrelationMode { kMultiHead, kDotProduct };

/// Multi-head windowed correlation (paper Sec. III-C).
struct CorrelationConfig {
  CorrelationMode mode = CorrelationMode::kMultiHead;  ///< kDotProduct: no projections, 1 head
  int64_t num_heads = 4;                               ///< n, sets of linear projections
  int64_t head_dim = 32;                               ///< d_head of each projection
  int64_t max_displacement = 4;                        ///< d [feature-map cells]; window (2d+1)^2
  /// Ours, not the paper's (docs/model.md "Geometry features"): the dense block also sees each
  /// head's expected displacement and peak probability and the LiDAR depth per cell.
  bool geometry_features = false;
  void validate() const;
};

/// DenseNet-style convolutions on F_corr, then a 1x1 conv to d_model.
struct DenseConfig {
  int64_t num_layers = 4;    ///< 3x3 conv-BN-ReLU layers, each sees all previous outputs
  int64_t growth_rate = 64;  ///< channels each layer adds
  void validate() const;
};

enum class EncoderType { kSwin, kNone };

/// Swin Transformer encoder (one stage, no patch merging).
struct SwinConfig {
  int64_t depth = 2;  ///< blocks; odd-indexed blocks use shifted windows
  int64_t num_heads = 8;
  int64_t window_size = 8;  ///< tokens per window side; must divide the map size
  double mlp_ratio = 4.0;   ///< MLP hidden = mlp_ratio * d_model
  void validate() const;
};

enum class RegressorType { kTransformer, kMlp };

/// Transformer decoder (post-norm, Vaswani et al.).
struct DecoderConfig {
  int64_t num_layers = 6;
  int64_t num_heads = 8;
  int64_t ffn_dim = 1024;
  int64_t num_queries = 1;   ///< pose-query tokens from the camera-guided query branch
  int64_t pos_hidden = 128;  ///< hidden width of the position-encoding MLP
  void validate() const;
};

/// Regression heads for t (3) and q (4).
struct HeadConfig {
  int64_t hidden_dim = 256;  ///< hidden width of each head's FFN (and of the MLP regressor)
  void validate() const;
};

/// Channels of model::lidar_cell_depth: occupancy, mean depth, mean inverse depth.
inline constexpr int64_t kLidarCellChannels = 3;

struct ModelConfig {
  int64_t d_model = 256;                                  ///< token width of encoder and decoder
  EncoderType encoder = EncoderType::kSwin;               ///< kNone: "w/o swin"
  RegressorType regressor = RegressorType::kTransformer;  ///< kMlp: "w/o transformer"
  BackboneConfig backbone;
  DlaConfig dla;
  CorrelationConfig correlation;
  DenseConfig dense;
  SwinConfig swin;
  DecoderConfig decoder;
  HeadConfig head;
  /// Output stride of F_cam / F_lidar: 32 / dla.upsampling_rate.
  int64_t feature_stride() const { return 32 / dla.upsampling_rate; }
  /// Heads of the correlation: correlation.num_heads, 1 for kDotProduct.
  int64_t correlation_heads() const;
  /// Channels of F_corr: correlation_heads() * (2d+1)^2.
  int64_t correlation_channels() const;
  /// Input channels of the dense block: correlation_channels(), plus 3 per head and
  /// kLidarCellChannels with correlation.geometry_features.
  int64_t dense_input_channels() const;
  /// @throws ConfigError naming the dotted field, e.g. "model.swin.depth = 0, expected >= 1"
  void validate() const;
};

std::string to_string(CorrelationMode mode);
std::string to_string(EncoderType type);
std::string to_string(RegressorType type);

}  // namespace calibformer::config
