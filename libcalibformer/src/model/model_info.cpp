#include "calibformer/model/model_info.h"

#include <sstream>

#include "calibformer/model/flops.h"

namespace calibformer::model {
namespace {

struct ShapeRecorder : ForwardObserver {
  std::vector<std::pair<std::string, std::vector<int64_t>>>* shapes;
  void on_feature(const std::string&, const std::string& name, const torch::Tensor& t) override {
    shapes->emplace_back(name, t.sizes().vec());
  }
};

void print_tree(const torch::nn::Module& module,
                const std::string& name,
                int64_t depth,
                int64_t max_depth,
                std::ostringstream& out) {
  out << std::string(static_cast<size_t>(2 * depth), ' ') << name << " (" << module.name()
      << "): " << count_parameters(module) << " params\n";
  if (depth >= max_depth) return;
  for (const auto& child : module.named_children()) {
    print_tree(*child.value(), child.key(), depth + 1, max_depth, out);
  }
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < shape.size(); ++i) out << (i ? ", " : "") << shape[i];
  out << "]";
  return out.str();
}

}  // namespace

int64_t count_parameters(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters(true)) n += p.numel();
  return n;
}

ModelSummary summarize_model(CalibNet& net, const config::CalibConfig& cfg, int64_t tree_depth) {
  ModelSummary summary;
  summary.parameters = count_parameters(*net);
  std::ostringstream tree;
  print_tree(*net, "calib_net", 0, tree_depth, tree);
  summary.tree = tree.str();
  const bool was_training = net->is_training();
  net->eval();
  torch::NoGradGuard no_grad;
  const auto cam = torch::zeros(
      {1, cfg.model.backbone.camera_channels, cfg.input.net_height, cfg.input.net_width});
  const auto lidar = torch::zeros(
      {1, cfg.model.backbone.lidar_channels, cfg.input.net_height, cfg.input.net_width});
  ShapeRecorder recorder;
  recorder.shapes = &summary.feature_shapes;
  summary.feature_shapes.emplace_back("input.camera", cam.sizes().vec());
  summary.feature_shapes.emplace_back("input.lidar", lidar.sizes().vec());
  {
    FlopCounter counter;
    net->forward_observed(cam, lidar, &recorder);
    summary.flops = counter.total();
    summary.flops_by_stage = counter.by_stage();
  }
  net->train(was_training);
  return summary;
}

std::string summary_to_json(const ModelSummary& s) {
  std::ostringstream out;
  out << "{\"parameters\": " << s.parameters << ", \"flops\": " << s.flops
      << ", \"flops_by_stage\": {";
  bool first = true;
  for (const auto& kv : s.flops_by_stage) {
    out << (first ? "" : ", ") << "\"" << kv.first << "\": " << kv.second;
    first = false;
  }
  out << "}, \"feature_shapes\": {";
  first = true;
  for (const auto& kv : s.feature_shapes) {
    out << (first ? "" : ", ") << "\"" << kv.first << "\": " << shape_string(kv.second);
    first = false;
  }
  out << "}}\n";
  return out.str();
}

std::string summary_to_text(const ModelSummary& s) {
  std::ostringstream out;
  out << "Modules (trainable parameters):\n" << s.tree << "\nFeature shapes (batch 1):\n";
  for (const auto& kv : s.feature_shapes) {
    out << "  " << kv.first << ": " << shape_string(kv.second) << "\n";
  }
  out << "\nForward FLOPs (2 x MACs of conv, linear, matmul):\n";
  for (const auto& kv : s.flops_by_stage) {
    out << "  " << kv.first << ": " << static_cast<double>(kv.second) / 1e9 << " G\n";
  }
  out << "  total: " << static_cast<double>(s.flops) / 1e9 << " G\n"
      << "Parameters: " << s.parameters << " (" << static_cast<double>(s.parameters) / 1e6
      << " M)\n";
  return out.str();
}

}  // namespace calibformer::model
