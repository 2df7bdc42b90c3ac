#include "calibformer/model/calib_net.h"

#include <torch/nn/functional/activation.h>

#include "calibformer/model/flops.h"
#include "calibformer/tensor/se3.h"

namespace calibformer::model {
namespace {

void report(ForwardObserver* observer,
            const std::string& stage,
            const std::string& name,
            const torch::Tensor& value) {
  if (observer != nullptr) observer->on_feature(stage, name, value);
}

void report_stages(ForwardObserver* observer,
                   const std::string& branch,
                   const ResNetFeatures& features) {
  for (size_t i = 0; i < features.stages.size(); ++i) {
    report(observer, "backbones", branch + ".layer" + std::to_string(i + 1), features.stages[i]);
  }
}

}  // namespace

CalibNetImpl::CalibNetImpl(const config::ModelConfig& cfg) : cfg_(cfg) {
  cfg.validate();
  const auto& b = cfg.backbone;
  const bool transformer = cfg.regressor == config::RegressorType::kTransformer;
  camera_backbone_ = register_module("camera_backbone",
                                     ResNet18(ResNet18Options(b.camera_channels).widths(b.widths)));
  lidar_backbone_ = register_module("lidar_backbone",
                                    ResNet18(ResNet18Options(b.lidar_channels).widths(b.widths)));
  if (transformer) {
    query_backbone_ = register_module(
        "query_backbone", ResNet18(ResNet18Options(b.camera_channels).widths(b.widths)));
  }
  camera_dla_ = register_module("camera_dla", DlaNeck(cfg.dla, b.widths));
  lidar_dla_ = register_module("lidar_dla", DlaNeck(cfg.dla, b.widths));
  correlation_ = register_module("correlation", Correlation(cfg.correlation, cfg.dla.out_channels));
  dense_ = register_module("dense", DenseBlock(cfg.dense, cfg.dense_input_channels(), cfg.d_model));
  if (cfg.encoder == config::EncoderType::kSwin) {
    encoder_ = register_module("encoder", SwinEncoder(cfg.swin, cfg.d_model));
  }
  if (transformer) {
    query_proj_ = register_module(
        "query_proj", torch::nn::Linear(b.widths[3], cfg.decoder.num_queries * cfg.d_model));
    decoder_ = register_module("decoder", PoseDecoder(cfg.decoder, cfg.d_model));
  } else {
    mlp_ = register_module("mlp", torch::nn::Linear(cfg.d_model, cfg.d_model));
  }
  head_ = register_module("head", PoseHead(cfg.head, cfg.d_model));
}

PoseOutput CalibNetImpl::forward(const torch::Tensor& camera, const torch::Tensor& lidar) {
  return forward_observed(camera, lidar, nullptr);
}

PoseOutput CalibNetImpl::forward_observed(const torch::Tensor& camera,
                                          const torch::Tensor& lidar,
                                          ForwardObserver* observer) {
  const auto& b = cfg_.backbone;
  TORCH_CHECK(camera.dim() == 4 && camera.size(1) == b.camera_channels && lidar.dim() == 4 &&
                  lidar.size(1) == b.lidar_channels && camera.size(0) == lidar.size(0) &&
                  camera.sizes().slice(2) == lidar.sizes().slice(2) && camera.size(2) % 32 == 0 &&
                  camera.size(3) % 32 == 0,
              "CalibNet: expected camera [B, ", b.camera_channels, ", H, W] and lidar [B, ",
              b.lidar_channels, ", H, W] with H, W divisible by 32, got ", camera.sizes(), " and ",
              lidar.sizes());
  ResNetFeatures cam, lid, query;
  {
    FlopStage stage("backbones");
    cam = camera_backbone_(camera);
    lid = lidar_backbone_(lidar);
    if (query_backbone_) query = query_backbone_(camera);
  }
  report_stages(observer, "camera_backbone", cam);
  report_stages(observer, "lidar_backbone", lid);
  if (query_backbone_) report_stages(observer, "query_backbone", query);
  torch::Tensor f_cam, f_lidar, f_corr, tokens_map;
  {
    FlopStage stage("dla");
    f_cam = camera_dla_(cam.stages);
    f_lidar = lidar_dla_(lid.stages);
  }
  report(observer, "dla", "F_cam", f_cam);
  report(observer, "dla", "F_lidar", f_lidar);
  {
    FlopStage stage("correlation");
    f_corr = correlation_(f_lidar, f_cam);
  }
  report(observer, "correlation", "F_corr", f_corr);
  torch::Tensor dense_in = f_corr;
  if (cfg_.correlation.geometry_features) {
    FlopStage stage("correlation");
    const auto geometry =
        torch::cat({correlation_flow_features(f_corr, cfg_.correlation_heads(),
                                              cfg_.correlation.max_displacement),
                    lidar_cell_depth(lidar, cfg_.feature_stride()).to(f_corr.dtype())},
                   1);
    report(observer, "correlation", "F_geometry", geometry);
    dense_in = torch::cat({f_corr, geometry}, 1);
  }
  {
    FlopStage stage("dense");
    tokens_map = dense_(dense_in);
  }
  report(observer, "dense", "dense", tokens_map);
  const auto features = regress_features(camera, tokens_map, query.stages, observer);
  PoseOutput out;
  {
    FlopStage stage("head");
    out = head_(features);
  }
  out.correlation = f_corr;
  report(observer, "head", "translation", out.translation);
  report(observer, "head", "rotation", out.rotation);
  return out;
}

torch::Tensor CalibNetImpl::regress_features(const torch::Tensor& camera,
                                             const torch::Tensor& tokens_map,
                                             const std::vector<torch::Tensor>& query_stages,
                                             ForwardObserver* observer) {
  const int64_t B = tokens_map.size(0), H = tokens_map.size(2), W = tokens_map.size(3);
  if (!decoder_) {  // "w/o transformer": pooled features through a fully connected layer
    FlopStage stage("decoder");
    const auto pooled = tokens_map.mean({2, 3});
    auto features = torch::relu(counted_linear(mlp_, pooled));
    report(observer, "decoder", "mlp", features);
    return features;
  }
  torch::Tensor memory;
  {
    FlopStage stage("encoder");
    memory = encoder_ ? encoder_(tokens_map) : tokens_map.flatten(2).transpose(1, 2);
  }
  report(observer, "encoder", "memory", memory);
  FlopStage stage("decoder");
  // Camera-guided query initialisation: GAP of the query branch, projected to the query tokens.
  const auto pooled = query_stages.back().mean({2, 3});
  const auto query =
      counted_linear(query_proj_, pooled).view({B, cfg_.decoder.num_queries, cfg_.d_model});
  report(observer, "decoder", "pose_query", query);
  const auto decoded = decoder_(query, memory, H, W);
  report(observer, "decoder", "decoded", decoded);
  return decoded.mean(1);
}

torch::Tensor prediction_to_pose(const PoseOutput& prediction) {
  return tensor::se3_from_tq(prediction.translation, prediction.rotation);
}

torch::Tensor correct_extrinsic(const torch::Tensor& T_pred, const torch::Tensor& T_init) {
  TORCH_CHECK(T_pred.dim() >= 2 && T_pred.size(-1) == 4 && T_pred.size(-2) == 4 &&
                  T_init.sizes() == T_pred.sizes(),
              "correct_extrinsic: expected equal [..., 4, 4], got ", T_pred.sizes(), " and ",
              T_init.sizes());
  return tensor::se3_compose(tensor::se3_inverse(T_pred), T_init);
}

}  // namespace calibformer::model
