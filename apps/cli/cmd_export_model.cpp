/// `calibformer export-model`: a training checkpoint as a shipped model NAME.pt with NAME.yaml
/// and the manifest NAME.json (docs/models.md).
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calibformer/train/export_model.h"

#include "commands.h"

namespace calibformer::cli {
namespace {

struct ExportArgs {
  CommonOptions common;
  std::string checkpoint, out;
  train::ExportModelOptions options;
  std::string figures;
};

void run_export_model(const ExportArgs& a) {
  apply_common_options(a.common);
  train::ExportModelOptions options = a.options;
  options.figures = a.figures;
  const auto done = train::export_model(a.checkpoint, a.out, options);
  nlohmann::ordered_json j;
  j["model"] = done.model.string();
  j["config"] = done.config.string();
  j["manifest"] = done.manifest.string();
  j["sha256"] = done.info.sha256;
  j["bytes"] = done.info.bytes;
  j["dtype"] = done.info.dtype;
  j["step"] = done.info.step;
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace

void register_export_model(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "export-model",
      "Export a training checkpoint as a shipped model: NAME.pt (weights and config only), "
      "NAME.yaml and the manifest NAME.json (docs/models.md)");
  cmd->add_option("--checkpoint", a->checkpoint, "Training checkpoint (RUN/best.pt, last.pt)")
      ->required();
  cmd->add_option("--out", a->out, "Shipped model file, models/NAME.pt")->required();
  cmd->add_flag("--half,!--no-half", a->options.half,
                "Store the weights as float16 (default; they load as float32), or as float32 "
                "with --no-half");
  cmd->add_option("--command", a->options.command,
                  "Free text for the manifest, e.g. the training command");
  cmd->add_option("--figures", a->figures,
                  "JSON file embedded in the manifest as \"figures\", e.g. measured errors");
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_export_model(*a); });
}

}  // namespace calibformer::cli
