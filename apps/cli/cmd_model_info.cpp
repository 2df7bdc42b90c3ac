/// `calibformer model-info`: module tree, intermediate shapes, parameters and FLOPs of a config.
#include <cstdio>
#include <string>
#include <vector>

#include "calibformer/config/config_io.h"
#include "calibformer/model/model_info.h"

#include "commands.h"

namespace calibformer::cli {
namespace {

struct ModelInfoOptions {
  CommonOptions common;
  std::string config;
  std::vector<std::string> overrides;
  bool json = false;
  int64_t depth = 2;
};

void run_model_info(const ModelInfoOptions& o) {
  apply_common_options(o.common);
  auto cfg = config::load_config(o.config);
  for (const auto& s : o.overrides) config::apply_override(cfg, s);
  cfg.validate();
  model::CalibNet net(cfg.model);
  const auto summary = model::summarize_model(net, cfg, o.depth);
  const auto text = o.json ? model::summary_to_json(summary) : model::summary_to_text(summary);
  std::fputs(text.c_str(), stdout);
}

}  // namespace

void register_model_info(CLI::App& app) {
  auto options = std::make_shared<ModelInfoOptions>();
  auto* cmd = app.add_subcommand("model-info",
                                 "Module tree, parameter counts, feature shapes and forward FLOPs");
  cmd->add_option("--config", options->config, "YAML config (e.g. configs/paper.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", options->overrides, "Override a config key, KEY=VALUE (repeatable)");
  cmd->add_flag(
      "--json", options->json,
      "Print {\"parameters\", \"flops\", \"flops_by_stage\", \"feature_shapes\"} as JSON");
  cmd->add_option("--depth", options->depth, "Levels of the module tree to list")
      ->capture_default_str();
  add_common_options(cmd, &options->common);
  cmd->callback([options] { run_model_info(*options); });
}

}  // namespace calibformer::cli
