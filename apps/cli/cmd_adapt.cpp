/// `calibformer adapt`: fine-tune a network on one drive of the user's rig, labelled with the
/// drive's own refined calibration (docs/adapt.md).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"
#include "calibformer/model/weights.h"
#include "calibformer/tensor/device.h"
#include "calibformer/train/adapt.h"

#include "commands.h"
#include "run_control.h"
#include "shipped_models.h"

#ifndef CALIBFORMER_SOURCE_CONFIGS_DIR
#error "CALIBFORMER_SOURCE_CONFIGS_DIR is set by apps/cli/CMakeLists.txt"
#endif

namespace calibformer::cli {
namespace {

struct AdaptArgs {
  CommonOptions common;
  std::string data, labels, checkpoint, out;
  std::string config = std::string(CALIBFORMER_SOURCE_CONFIGS_DIR) + "/adapt.yaml";
  std::vector<std::string> overrides;
  RunControlOptions run;
  double max_sigma_cm = train::AdaptOptions{}.max_sigma_translation_m * 100.0;
  double max_sigma_deg = train::AdaptOptions{}.max_sigma_rotation_rad * kRadToDeg;
  double min_score = train::AdaptOptions{}.min_score;
};

/// The base network's config and where it came from: --checkpoint, or the shipped default.
/// @throws ConfigError for a checkpoint that does not load or no / a damaged shipped model.
config::CalibConfig resolve_base(const AdaptArgs& a, train::AdaptRunOptions* o) {
  if (a.checkpoint.empty()) {
    const model::ShippedModel shipped = load_default_model(torch::kCPU, "adapt");
    o->base_checkpoint = shipped.model.path;
    o->base_shipped = true;
    o->base_sha256 = shipped.manifest.sha256;
    return shipped.model.config;
  }
  o->base_checkpoint = a.checkpoint;
  try {
    return model::load_trained_model(a.checkpoint, torch::kCPU).config;
  } catch (const Error& e) {
    throw ConfigError(str("--checkpoint: ", e.what()));
  }
}

void run_adapt(const AdaptArgs& a) {
  apply_common_options(a.common);
  train::AdaptRunOptions o;
  o.drive = a.data;
  o.labels = a.labels;
  o.overlay = a.config;
  o.overrides = a.overrides;
  o.checks.max_sigma_translation_m = a.max_sigma_cm / 100.0;
  o.checks.max_sigma_rotation_rad = a.max_sigma_deg / kRadToDeg;
  o.checks.min_score = a.min_score;
  o.train.out_dir = a.out;
  apply_run_control_options(a.run, &o.train);
  // Bad thresholds fail before the network loads.
  check_flag_range("--max-sigma-cm", a.max_sigma_cm, 0.0, 100.0, false);
  check_flag_range("--max-sigma-deg", a.max_sigma_deg, 0.0, 10.0, false);
  check_flag_range("--min-score", a.min_score, 0.0, 1.0, true);
  const config::CalibConfig base = resolve_base(a, &o);
  const train::AdaptSummary s = train::run_adaptation(base, o);
  nlohmann::ordered_json j;
  j["adapt_json"] = s.adapt_json.string();
  j["label_source"] = s.label.source;
  j["frames"] = s.frames;
  j["steps"] = s.train.steps;
  j["last_loss"] = s.train.last_loss;
  j["val_translation_l2_cm"] = s.train.val_translation_cm >= 0
                                   ? nlohmann::ordered_json(s.train.val_translation_cm)
                                   : nlohmann::ordered_json(nullptr);
  j["val_geodesic_deg"] = s.train.val_rotation_deg >= 0
                              ? nlohmann::ordered_json(s.train.val_rotation_deg)
                              : nlohmann::ordered_json(nullptr);
  j["stopped_by_time"] = s.train.stopped_by_time;
  j["last_checkpoint"] = (o.train.out_dir / "last.pt").string();
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace

void register_adapt(CLI::App& app) {
  auto a = std::make_shared<AdaptArgs>();
  CLI::App* cmd = app.add_subcommand(
      "adapt",
      "Fine-tune a network on one drive of your rig, labelled with the drive's refined "
      "calibration (a result.json of refine or calibrate; docs/adapt.md)");
  cmd->add_option("--data", a->data,
                  "The drive: a KITTI odometry-layout sequence folder (image_2/, velodyne/, "
                  "calib.txt)")
      ->required();
  cmd->add_option("--labels", a->labels,
                  "result.json of `calibformer refine` or `calibrate` on that drive")
      ->required();
  cmd->add_option("--checkpoint", a->checkpoint,
                  "Network to start from (default: the shipped model generalist.pt, verified; "
                  "docs/models.md)");
  cmd->add_option("--out", a->out, "Run folder: best.pt, last.pt, adapt.json, log.csv, ...")
      ->required();
  cmd->add_option("--config", a->config,
                  "Training settings applied over the base checkpoint's config (default: the "
                  "source tree's configs/adapt.yaml)");
  cmd->add_option("--set", a->overrides,
                  "Config override key=value (repeatable; not model.*, input.*)");
  add_run_control_options(cmd, &a->run);
  cmd->add_option("--max-sigma-cm", a->max_sigma_cm,
                  "Refuse a label whose 1-sigma exceeds this on a translation axis [cm]")
      ->capture_default_str();
  cmd->add_option("--max-sigma-deg", a->max_sigma_deg,
                  "Refuse a label whose 1-sigma exceeds this on a rotation axis [deg]")
      ->capture_default_str();
  cmd->add_option("--min-score", a->min_score,
                  "Refuse a label whose score_after is below this (default 0: only that it is "
                  "at least score_before; scores are not comparable across drives)");
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_adapt(*a); });
}

}  // namespace calibformer::cli
