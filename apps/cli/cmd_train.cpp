/// `calibformer train`: train (or resume) a CalibFormer model on a KITTI-layout dataset.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibformer/config/config_io.h"
#include "calibformer/tensor/device.h"
#include "calibformer/train/trainer.h"

#include "commands.h"
#include "run_control.h"

namespace calibformer::cli {
namespace {

struct TrainArgs {
  CommonOptions common;
  std::string config, data, out, preset = "synthetic";
  std::vector<std::string> overrides;
  std::string perturbations;
  RunControlOptions run;
  train::DistributedOptions distributed;
};

void run_train(const TrainArgs& a) {
  apply_common_options(a.common);
  config::CalibConfig cfg = config::load_config(a.config);
  for (const auto& s : a.overrides) config::apply_override(cfg, s);
  cfg.validate();
  train::TrainRunOptions o;
  o.data_root = a.data;
  o.out_dir = a.out;
  o.preset = a.preset;
  apply_run_control_options(a.run, &o);
  o.distributed = a.distributed;
  o.train_perturbations = a.perturbations;
  const auto s = train::run_training(cfg, o);
  nlohmann::json j;
  j["steps"] = s.steps;
  j["epochs_done"] = s.epochs_done;
  j["samples_per_s"] = s.samples_per_s;
  j["last_loss"] = s.last_loss;
  if (s.val_translation_cm >= 0) {  // null when no validation ran in this invocation
    j["val_translation_l2_cm"] = s.val_translation_cm;
    j["val_geodesic_deg"] = s.val_rotation_deg;
  } else {
    j["val_translation_l2_cm"] = nullptr;
    j["val_geodesic_deg"] = nullptr;
  }
  j["stopped_by_time"] = s.stopped_by_time;
  j["last_checkpoint"] = (o.out_dir / "last.pt").string();
  if (o.distributed.world_size > 1) {  // only rank 0 writes the run folder
    j["rank"] = o.distributed.rank;
    j["world_size"] = o.distributed.world_size;
  }
  std::printf("%s\n", j.dump(2).c_str());
}

}  // namespace

void register_train(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand("train", "Train a CalibFormer model (resumable)");
  cmd->add_option("--config", a->config, "YAML config (configs/*.yaml)")->required();
  cmd->add_option("--data", a->data, "KITTI odometry-layout root (sequences/NN/...)")->required();
  cmd->add_option("--out", a->out, "Run folder: checkpoints, log.csv, curves.png")->required();
  cmd->add_option("--preset", a->preset, "Split preset: synthetic | paper | by-day | adapt");
  add_run_control_options(cmd, &a->run);
  cmd->add_option("--set", a->overrides, "Config override key=value (repeatable)");
  cmd->add_option("--perturbations", a->perturbations,
                  "Train on the fixed deviations of this CSV (row frame = training index) instead "
                  "of fresh ones; for memorisation checks");
  cmd->add_option("--world-size", a->distributed.world_size,
                  "Data parallel: number of processes (docs/training.md)")
      ->capture_default_str();
  cmd->add_option("--rank", a->distributed.rank, "Data parallel: this process, 0..N-1");
  cmd->add_option("--master", a->distributed.master,
                  "Data parallel rendezvous: ADDR:PORT of rank 0, or file:PATH (default " +
                      a->distributed.master + ")");
  cmd->add_option("--dist-timeout-s", a->distributed.rendezvous_timeout_s,
                  "Data parallel: how long joining may take before a missing, duplicate or "
                  "mismatched rank ends the run with an error [s]")
      ->capture_default_str();
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_train(*a); });
}

}  // namespace calibformer::cli
