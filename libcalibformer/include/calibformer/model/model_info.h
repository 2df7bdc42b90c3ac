#pragma once
/// @file Inspection of a CalibNet: module tree with parameter counts, intermediate shapes and
/// forward FLOPs for the config's input size (`calibformer model-info`).
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "calibformer/config/calib_config.h"
#include "calibformer/model/calib_net.h"

namespace calibformer::model {

struct ModelSummary {
  int64_t parameters = 0;  ///< trainable parameter count
  int64_t flops = 0;       ///< forward FLOPs at batch 1 (2 x MACs of conv, linear, matmul)
  std::map<std::string, int64_t> flops_by_stage;
  std::vector<std::pair<std::string, std::vector<int64_t>>> feature_shapes;  ///< in forward order
  std::string tree;  ///< indented module tree, "name (Type): N params"
};

/// Runs one batch-1 eval forward of zeros at cfg.input's size (model in eval mode, no grad).
/// @param tree_depth levels of the module tree to list (0: the root only)
ModelSummary summarize_model(CalibNet& net, const config::CalibConfig& cfg, int64_t tree_depth);

/// {"parameters": N, "flops": F, "flops_by_stage": {...}, "feature_shapes": {"name": [..]}}
std::string summary_to_json(const ModelSummary& summary);

/// Human-readable report: tree, shapes, FLOPs per stage.
std::string summary_to_text(const ModelSummary& summary);

/// Trainable parameter count of a module.
int64_t count_parameters(const torch::nn::Module& module);

}  // namespace calibformer::model
