/// `calibformer calibrate`: from a rough extrinsic and a drive to a checked T_cam_lidar — the
/// network cascade, fusion over frames, geometric refinement and the alignment score
/// (docs/calibrate.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include <c10/util/StringUtil.h>

#include "calibformer/calibrate/report.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/tensor/device.h"

#include "commands.h"
#include "frame_input.h"
#include "rig_runner.h"
#include "shipped_models.h"

namespace calibformer::cli {
namespace {

struct CalibrateArgs {
  CommonOptions common;
  StartOptions start;
  FrameOptions frames;
  BoundOptions bounds;
  std::string checkpoints, gt, out, device = "cpu", refine = "on", objective = "both",
                                    deskew = "auto", hops = "on";
  int64_t iterations = calibrate::CalibrateOptions{}.network.iterations;
  int64_t batch_size = calibrate::CalibrateOptions{}.batch_size;
  bool force = false;
  bool fit_pairs = false;  ///< --fit-pairs (with --rig)
};

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) throw ConfigError(c10::str("--checkpoint '", text, "': an empty entry"));
    out.push_back(item);
  }
  if (out.empty()) throw ConfigError("--checkpoint: expected CKPT[,CKPT2,...]");
  return out;
}

std::vector<model::TrainedModel> load_stages(const std::vector<std::string>& paths,
                                             const torch::Device& device) {
  std::vector<model::TrainedModel> stages;
  for (const auto& p : paths) {
    try {
      stages.push_back(model::load_trained_model(p, device));
    } catch (const Error& e) {
      throw ConfigError(c10::str("--checkpoint: ", e.what()));
    }
  }
  calibrate::cascade_input(stages);  // contradicting input sizes are refused before any work
  return stages;
}

/// The network stages and where they came from: --checkpoint's, or the shipped default model.
struct Network {
  std::vector<model::TrainedModel> stages;
  std::vector<std::string> checkpoints;
  calibrate::NetworkSource source;
};

/// @throws ConfigError for a checkpoint that does not load, or no / a damaged shipped model.
Network load_network(const CalibrateArgs& a, const torch::Device& device) {
  Network n;
  if (!a.checkpoints.empty()) {
    n.checkpoints = split_list(a.checkpoints);
    n.stages = load_stages(n.checkpoints, device);
    return n;
  }
  model::ShippedModel shipped = load_default_model(device, "calibrate");
  n.checkpoints = {shipped.model.path.string()};
  n.source = {true, shipped.manifest.sha256};
  n.stages.push_back(std::move(shipped.model));
  return n;
}

/// One bar per stage; the network stages count frames, the refinement Ceres iterations.
class StageProgress {
 public:
  void operator()(const std::string& stage, int64_t done, int64_t total) {
    if (stage != stage_) {
      if (bar_) bar_->finish();
      // A refinement counts Ceres iterations, a network stage frames.
      bar_ = std::make_unique<core::ProgressBar>(
          stage, total, calibrate::is_refine_stage(stage) ? "it" : "frame");
      stage_ = stage;
    }
    bar_->update(done);
  }
  void finish(const std::string& status) {
    if (bar_) bar_->finish(status);
    bar_.reset();
  }

 private:
  std::string stage_;
  std::unique_ptr<core::ProgressBar> bar_;
};

/// The pipeline's options from the flags. @throws ConfigError naming a bad flag.
calibrate::CalibrateOptions calibrate_options(const CalibrateArgs& a,
                                              const torch::Device& device,
                                              int threads) {
  calibrate::CalibrateOptions options;
  options.refine = parse_on_off("--refine", a.refine);
  if (a.iterations < 1 || a.iterations > inference::NetworkStageOptions::kMaxIterations) {
    throw ConfigError(c10::str("--iterations ", a.iterations, ": expected 1 to ",
                               inference::NetworkStageOptions::kMaxIterations));
  }
  if (a.batch_size < 1 || a.batch_size > 4096) {
    throw ConfigError(c10::str("--batch-size ", a.batch_size, ": expected 1 to 4096"));
  }
  options.network.iterations = a.iterations;
  options.network.device = device;
  options.batch_size = a.batch_size;
  options.solve.objective = refine::parse_objective(a.objective);
  options.solve.hops = parse_on_off("--hops", a.hops);
  apply_bound_options(a.bounds, &options.solve);
  options.solve.threads = threads;
  options.validate();
  return options;
}

/// Runs the pipeline on one camera's frames with `network`'s stages, or with its own copy of
/// them when `own_copy` (so that the cameras of a rig can run at once); `progress` false draws
/// no bars.
calibrate::CalibrateRun calibrate_request(const FrameRequest& request,
                                          const CalibrateArgs& a,
                                          const StartOptions& start_options,
                                          int threads,
                                          bool progress,
                                          Network& network,
                                          bool own_copy) {
  const auto start = std::chrono::steady_clock::now();
  const torch::Device device = tensor::parse_device(a.device);
  calibrate::CalibrateOptions options = calibrate_options(a, device, threads);
  refine::PrepareOptions prepare;
  apply_deskew_mode(a.deskew, &prepare);
  calibrate::CalibrateRun run;
  run.checkpoints = network.checkpoints;
  run.network = network.source;
  run.device = device.str();
  std::vector<model::TrainedModel> own;
  if (own_copy) own = load_stages(run.checkpoints, device);
  std::vector<model::TrainedModel>& stages = own_copy ? own : network.stages;
  auto& rr = run.refine_run;
  prepare.threads = threads;
  const StartPose begin =
      prepare_run(request, start_options, a.gt, prepare, "calibrate", &rr, progress);
  options.solve.estimate_translation =
      rr.prepared.frames.size() >= refine::kMinFramesForTranslation;
  rr.solve = options.solve;
  StageProgress bars;
  const calibrate::CalibrateProgress report =
      progress ? calibrate::CalibrateProgress(std::ref(bars)) : calibrate::CalibrateProgress{};
  run.result = calibrate::calibrate_extrinsic(
      stages, refine::used_sources(request.sources, rr.prepared), rr.prepared.frames, rr.camera,
      begin.T_cam_lidar, options, report);
  bars.finish("done");
  refine::release_features(&rr.prepared);
  for (const auto& w : run.result.warnings) {
    std::fprintf(stderr, "calibformer calibrate: warning: %s\n", w.c_str());
  }
  rr.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  calibrate::summarise_into_refine_run(run);
  return run;
}

void run_calibrate_rig(const CalibrateArgs& a, int threads) {
  const torch::Device device = tensor::parse_device(a.device);
  calibrate_options(a, device, threads);  // bad flags fail before any work
  Network network = load_network(a, device);
  run_rig_command(a.frames, a.start, a.gt, a.out, a.force, threads, "calibrate", a.fit_pairs,
                  [&](const FrameRequest& request, const StartOptions& start, int camera_threads) {
                    auto run = std::make_shared<calibrate::CalibrateRun>(
                        calibrate_request(request, a, start, camera_threads, false, network, true));
                    CameraRun c;
                    c.run = run->refine_run;
                    c.write = [run](const std::filesystem::path& dir) {
                      calibrate::write_calibrate_outputs(dir, *run);
                    };
                    return c;
                  });
}

void run_calibrate(const CalibrateArgs& a) {
  const int threads = apply_common_options(a.common);
  if (!a.frames.rig.empty()) return run_calibrate_rig(a, threads);
  if (a.fit_pairs) throw ConfigError("--fit-pairs: only with --rig (it fits a rig's cameras)");
  const torch::Device device = tensor::parse_device(a.device);
  calibrate_options(a, device, threads);  // bad flags fail before the checkpoints load
  Network network = load_network(a, device);
  core::OutputFolder out(a.out, a.force);
  const calibrate::CalibrateRun run =
      calibrate_request(resolve_frames(a.frames), a, a.start, threads, true, network, false);
  const auto& rr = run.refine_run;
  calibrate::write_calibrate_outputs(out.staging(), run);
  out.commit();
  std::fprintf(stderr, "score %.4f -> %.4f%s; wrote %s/{%s,result.json,report.md}\n",
               rr.result.score_before.value, rr.result.score_after.value,
               rr.result.kept_start ? " (no stage improved it: the start is kept)" : "",
               a.out.c_str(), rr.camera_file ? rr.calib_file.filename().c_str() : "calib.txt");
}

}  // namespace

void register_calibrate(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate T_cam_lidar from a rough start: network cascade, fusion over frames, "
      "geometric refinement, alignment score (no ground truth)");
  cmd->add_option("--checkpoint", a->checkpoints,
                  "Checkpoint(s) of the network cascade, comma-separated: CKPT[,CKPT2,...], "
                  "each a stage trained for a smaller range than the one before (default: the "
                  "shipped model generalist.pt in $CALIBFORMER_MODELS_DIR or the source tree's "
                  "models/, verified; docs/models.md)");
  add_frame_options(cmd, &a->frames);
  add_fit_pairs_option(cmd, &a->fit_pairs);
  add_start_options(cmd, &a->start);
  cmd->add_option("--gt", a->gt, "Calibration file holding the true extrinsic");
  cmd->add_option("--refine", a->refine,
                  "on (default): geometric refinement after the network; off");
  cmd->add_option("--objective", a->objective,
                  "Refinement and score objective: edges, nid or both (default)");
  cmd->add_option("--hops", a->hops,
                  "on (default): the refinement's edge search also hops from its best result "
                  "(docs/refine.md); off");
  cmd->add_option("--deskew", a->deskew, kDeskewHelp);
  add_bound_options(cmd, &a->bounds);
  cmd->add_option("--iterations", a->iterations,
                  "Most network passes per frame and stage (a frame stops earlier "
                  "when its update is below 0.5 cm and 0.05 deg)")
      ->capture_default_str();
  cmd->add_option("--batch-size", a->batch_size, "Frames per forward pass")->capture_default_str();
  cmd->add_option("--device", a->device, "cpu | cuda | cuda:N");
  cmd->add_option("--out", a->out, "Output folder")->required();
  cmd->add_flag("--force", a->force, "Replace an existing output folder");
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_calibrate(*a); });
}

}  // namespace calibformer::cli
