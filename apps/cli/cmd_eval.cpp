/// `calibformer eval`: evaluate a checkpoint on a test split with fixed deviations and write
/// metrics.json, per_frame.csv, table.md, histograms and overlays (docs/evaluation.md).

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <c10/util/StringUtil.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/dataset/sample.h"
#include "calibformer/eval/evaluator.h"
#include "calibformer/eval/report.h"
#include "calibformer/io/perturbation_file.h"
#include "calibformer/model/weights.h"
#include "calibformer/tensor/device.h"

#include "commands.h"

namespace calibformer::cli {
namespace {
namespace fs = std::filesystem;

struct EvalArgs {
  CommonOptions common;
  std::string checkpoint, data, preset = "paper", split = "test", perturbations, out;
  std::string device = "cpu", flow_solve = "off";
  std::optional<double> max_t_cm, max_r_deg;  ///< default: the checkpoint's training range
  uint64_t seed = 0;
  // The defaults of the options structs that eval fills.
  double hypothesis_t_cm = inference::default_hypothesis_range().max_translation_m * 100.0;
  double hypothesis_r_deg = inference::default_hypothesis_range().max_rotation_rad * 180.0 / M_PI;
  int64_t hypotheses = inference::NetworkStageOptions{}.hypotheses;
  int64_t iterations = inference::NetworkStageOptions{}.iterations;
  int64_t batch_size = eval::EvalOptions{}.batch_size;
  int64_t overlays = eval::ReportOptions{}.num_overlays;
  int64_t frames = 0, image_offset = 0, image_sequence_offset = 0;
};

/// The test (or validation) dataset of a preset, and a description for the report.
dataset::KittiDataset open_split(const EvalArgs& a, double val_fraction, std::string* description) {
  if (a.split != "test" && a.split != "val") {
    throw ConfigError(c10::str("--split = ", a.split, ", expected test or val"));
  }
  return dataset::open_split(a.data, a.preset, a.split, val_fraction, description);
}

std::vector<geometry::Pose> test_deviations(const EvalArgs& a,
                                            size_t frames,
                                            const eval::RunInfo& run,
                                            std::string* source) {
  if (!a.perturbations.empty()) {
    *source = a.perturbations;
    return io::deviations_for_frames(io::read_deviations(a.perturbations), frames, a.perturbations);
  }
  geometry::PerturbationRange range;
  range.max_translation_m = run.max_translation_m;
  range.max_rotation_rad = run.max_rotation_deg * M_PI / 180.0;
  const auto rows = io::generate_deviations(static_cast<int64_t>(frames), range, a.seed);
  const fs::path path = fs::path(a.out) / "perturbations.csv";
  io::write_deviations(path, rows);
  *source = c10::str(path.string(), " (generated, seed ", a.seed, ")");
  return io::deviations_for_frames(rows, frames, path.string());
}

eval::EvalOptions eval_options(const EvalArgs& a,
                               const model::TrainedModel& loaded,
                               size_t frames,
                               const torch::Device& device) {
  eval::EvalOptions o;
  o.input = dataset::input_geometry(loaded.config.input);
  o.batch_size = a.batch_size;
  o.network.iterations = a.iterations;
  o.image_offset = a.image_offset;
  o.image_sequence_offset = a.image_sequence_offset;
  o.network.flow_solve = eval::parse_flow_solve(a.flow_solve);
  o.network.hypotheses = a.hypotheses;
  o.network.hypothesis_range.max_translation_m = a.hypothesis_t_cm / 100.0;
  o.network.hypothesis_range.max_rotation_rad = a.hypothesis_r_deg * M_PI / 180.0;
  o.max_frames = static_cast<int64_t>(frames);
  o.network.device = device;
  o.progress = true;
  return o;
}

/// The run's description in the report: what was evaluated, and how.
void describe_run(const EvalArgs& a,
                  const model::TrainedModel& loaded,
                  const eval::EvalOptions& o,
                  eval::RunInfo& run) {
  run.checkpoint = a.checkpoint;
  run.data = a.data;
  run.preset = a.preset;
  run.split = a.split;
  run.device = o.network.device.str();
  run.config_yaml = config::config_to_yaml(loaded.config);
  run.iterations = a.iterations;
  run.image_offset = a.image_offset;
  run.image_sequence_offset = a.image_sequence_offset;
  run.flow_solve = eval::to_string(o.network.flow_solve);
  run.hypotheses = a.hypotheses;
  if (a.hypotheses > 1) {
    run.hypothesis_t_cm = a.hypothesis_t_cm;
    run.hypothesis_r_deg = a.hypothesis_r_deg;
  }
  run.feature_stride = loaded.config.model.feature_stride();
  run.cell_width_px = static_cast<double>(run.feature_stride * o.input.pad_width) /
                      static_cast<double>(o.input.net_width);
  run.cell_height_px = static_cast<double>(run.feature_stride * o.input.pad_height) /
                       static_cast<double>(o.input.net_height);
  run.batch_size = a.batch_size;
}

void run_eval(const EvalArgs& a) {
  apply_common_options(a.common);
  const torch::Device device = tensor::parse_device(a.device);
  auto loaded = model::load_trained_model(a.checkpoint, device);
  eval::RunInfo run;
  auto dataset = open_split(a, loaded.config.data.val_fraction, &run.dataset_description);
  size_t frames = dataset.size();
  if (a.frames > 0) frames = std::min(frames, static_cast<size_t>(a.frames));
  if (frames == 0) throw IoError(c10::str(a.data, ": the ", a.split, " split has no frames"));
  run.max_translation_m = a.max_t_cm ? *a.max_t_cm / 100.0 : loaded.config.data.max_translation_m;
  run.max_rotation_deg = a.max_r_deg.value_or(loaded.config.data.max_rotation_deg);
  const eval::EvalOptions o = eval_options(a, loaded, frames, device);
  o.validate_for(dataset);  // before anything is written to --out
  const auto dT = test_deviations(a, frames, run, &run.perturbations);
  eval::Evaluator evaluator(loaded.net, o);
  const auto results = evaluator.run(dataset, dT);
  describe_run(a, loaded, o, run);
  eval::ReportOptions report;
  report.num_overlays = a.overlays;
  eval::write_report(a.out, results, run, dataset, report);
  const auto m = eval::compute_metrics(results, false);
  std::printf(
      "%zu frames: translation mean %.4f cm, rotation mean %.4f deg, network %.2f ms/frame;"
      " correlation flow error %.3f cells (true flow %.3f); report in %s\n",
      results.size(), m.summary.translation_mean_cm, m.summary.rotation_mean_deg, m.network_ms,
      m.match_error_rms_cells, m.match_truth_rms_cells, a.out.c_str());
}

}  // namespace

void register_eval(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Evaluate a checkpoint with fixed test deviations; writes metrics and the table");
  cmd->add_option("--checkpoint", a->checkpoint, "Checkpoint (.pt) from calibformer train")
      ->required();
  cmd->add_option("--data", a->data, "KITTI odometry-layout root (or KITTI raw root for raw)")
      ->required();
  cmd->add_option("--preset", a->preset, "Split preset: paper | by-day | synthetic | raw");
  cmd->add_option("--split", a->split, "test | val");
  cmd->add_option("--perturbations", a->perturbations,
                  "Deviation CSV (configs/perturbations/); row i is test frame i");
  cmd->add_option(
      "--max-t-cm", a->max_t_cm,
      "Deviation range per axis [cm]: draws deviations without --perturbations and "
      "picks the paper's rows in table.md (default: the checkpoint's data.max_translation_m)");
  cmd->add_option(
      "--max-r-deg", a->max_r_deg,
      "Deviation range per axis [deg] (default: the checkpoint's data.max_rotation_deg)");
  cmd->add_option("--seed", a->seed, "Seed of the drawn deviations (without --perturbations)")
      ->check(non_negative_seed());
  cmd->add_option("--frames", a->frames, "Evaluate only the first N frames (0: all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--iterations", a->iterations, "Refinement passes (T_est fed back)")
      ->capture_default_str();
  cmd->add_option("--image-offset", a->image_offset,
                  "Camera-use check: pair each scan with the image K frames later (0: off)");
  cmd->add_option("--image-sequence-offset", a->image_sequence_offset,
                  "Camera-use check across rigs: pair each scan with an image of the sequence K "
                  "places later in the split (0: off)");
  cmd->add_option("--flow-solve", a->flow_solve,
                  "off | pose | translation: correct the network's estimate by a Gauss-Newton "
                  "fit to the correlation's flow (6-DoF, or translation only; default off)");
  cmd->add_option("--hypotheses", a->hypotheses,
                  "Starting points per frame and pass whose estimates are averaged: the "
                  "estimate and K - 1 deviations of it (ours, not the paper's; K forward "
                  "passes)")
      ->capture_default_str();
  cmd->add_option("--hypothesis-t-cm", a->hypothesis_t_cm,
                  "Range of the other starting points per axis [cm]")
      ->capture_default_str();
  cmd->add_option("--hypothesis-r-deg", a->hypothesis_r_deg,
                  "Range of the other starting points per axis [deg]")
      ->capture_default_str();
  cmd->add_option("--batch-size", a->batch_size, "Frames per forward pass")->capture_default_str();
  cmd->add_option("--overlays", a->overlays, "Qualitative overlay frames")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--device", a->device, "cpu | cuda | cuda:N");
  cmd->add_option("--out", a->out, "Report folder")->required();
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_eval(*a); });
}

}  // namespace calibformer::cli
