#pragma once
/// @file CalibFormer (paper Fig. 1): feature branches + DLA, multi-head correlation, dense convs,
/// Swin encoder, pose decoder, heads. docs/model.md describes every part and default.
#include <string>

#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "calibformer/config/model_config.h"
#include "calibformer/model/correlation.h"
#include "calibformer/model/dense_block.h"
#include "calibformer/model/dla_up.h"
#include "calibformer/model/pose_decoder.h"
#include "calibformer/model/pose_head.h"
#include "calibformer/model/resnet.h"
#include "calibformer/model/swin.h"

namespace calibformer::model {

/// Receives the intermediates of a forward pass, in order (model-info shapes, benchmark timing).
class ForwardObserver {
 public:
  virtual ~ForwardObserver() = default;
  /// `stage` is one of backbones, dla, correlation, dense, encoder, decoder, head; `name` the
  /// dotted feature name (e.g. "camera_backbone.layer2").
  virtual void on_feature(const std::string& stage,
                          const std::string& name,
                          const torch::Tensor& value) = 0;
};

class CalibNetImpl : public torch::nn::Module {
 public:
  /// Builds only the modules the config's switches keep. @throws ConfigError if cfg is invalid.
  explicit CalibNetImpl(const config::ModelConfig& cfg);
  /// camera: [B, 3, H, W] ImageNet-normalised RGB; lidar: [B, 2, H, W] (depth, intensity);
  /// H, W divisible by 32 (and H / s, W / s by the Swin window) -> T_pred
  PoseOutput forward(const torch::Tensor& camera, const torch::Tensor& lidar);
  /// forward, reporting every intermediate to `observer` (may be null).
  PoseOutput forward_observed(const torch::Tensor& camera,
                              const torch::Tensor& lidar,
                              ForwardObserver* observer);
  const config::ModelConfig& config() const { return cfg_; }
  ResNet18& camera_backbone() { return camera_backbone_; }

 private:
  torch::Tensor regress_features(const torch::Tensor& camera,
                                 const torch::Tensor& tokens_map,
                                 const std::vector<torch::Tensor>& query_stages,
                                 ForwardObserver* observer);

  config::ModelConfig cfg_;
  ResNet18 camera_backbone_{nullptr}, lidar_backbone_{nullptr}, query_backbone_{nullptr};
  DlaNeck camera_dla_{nullptr}, lidar_dla_{nullptr};
  Correlation correlation_{nullptr};
  DenseBlock dense_{nullptr};
  SwinEncoder encoder_{nullptr};
  torch::nn::Linear query_proj_{nullptr};
  PoseDecoder decoder_{nullptr};
  torch::nn::Linear mlp_{nullptr};
  PoseHead head_{nullptr};
};
TORCH_MODULE(CalibNet);

/// T_pred [B, 4, 4] from the network output (paper Eq. 9).
torch::Tensor prediction_to_pose(const PoseOutput& prediction);
/// Calibration inference (Eq. 10): T_camera_lidar = T_pred^-1 * T_init, [B, 4, 4] each.
torch::Tensor correct_extrinsic(const torch::Tensor& T_pred, const torch::Tensor& T_init);

}  // namespace calibformer::model
