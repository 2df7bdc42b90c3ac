/// `calibformer refine`: targetless multi-frame geometric refinement of T_cam_lidar.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/core/str.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/refine/report.h"

#include "commands.h"
#include "frame_input.h"
#include "refine_request.h"
#include "rig_runner.h"

namespace calibformer::cli {
namespace {
void run_refine_rig(const RefineArgs& a, int threads);

/// --sigma: jackknife | jackknife-frames | step | covariance (docs/refine.md "Uncertainty").
void apply_sigma_option(const std::string& sigma, refine::UncertaintyOptions* o) {
  if (sigma.empty()) return;
  if (sigma != "jackknife" && sigma != "jackknife-frames" && sigma != "step" &&
      sigma != "covariance") {
    throw ConfigError(
        str("--sigma ", sigma, ": expected jackknife, jackknife-frames, step or covariance"));
  }
  o->jackknife = sigma != "covariance";
  o->resolve = sigma != "step";
  if (sigma == "jackknife-frames") o->grouping = refine::Grouping::kFrames;
}

/// --held-translation-sigma-cm: the start translation's 1-sigma that a held translation's
/// rotation sigma allows for.
void apply_held_sigma_option(const std::optional<double>& cm, refine::UncertaintyOptions* o) {
  if (!cm) return;
  if (!(*cm >= 0.0 && *cm <= 100.0)) {
    throw ConfigError(str("--held-translation-sigma-cm ", *cm, ": expected in [0, 100]"));
  }
  o->held_translation_sigma_m = *cm / 100.0;
}

refine::SolveOptions solve_options(const RefineArgs& a, int threads) {
  refine::SolveOptions o;
  o.objective = refine::parse_objective(a.objective);
  apply_bound_options(a.bounds, &o);
  o.hops = parse_on_off("--hops", a.hops);
  o.determinacy.enabled = parse_on_off("--determinacy", a.determinacy);
  apply_sigma_option(a.sigma, &o.uncertainty);
  apply_held_sigma_option(a.held_translation_sigma_cm, &o.uncertainty);
  if (!a.correction_test) o.determinacy.min_correction_sigma = 0.0;
  o.threads = threads;
  o.validate();
  return o;
}

}  // namespace

void add_sigma_options(CLI::App* cmd, RefineArgs* a) {
  const refine::UncertaintyOptions defaults;
  cmd->add_option(
      "--sigma", a->sigma,
      str("jackknife (default): each axis' 1-sigma from a jackknife over 8 sectors of the "
          "camera's view, each left out of every frame and re-solved, with a localisation floor "
          "(",
          defaults.rotation_floor_px, " pixel for the rotation, ", defaults.translation_floor_px,
          " pixel for the translation); jackknife-frames: the same over blocks of frames; step: "
          "the sector jackknife by one Gauss-Newton step a group; covariance: the solver's "
          "covariance with the floor (docs/refine.md \"Uncertainty\")"));
  cmd->add_option("--held-translation-sigma-cm", a->held_translation_sigma_cm,
                  str("With the translation held (below 3 frames): the start translation's "
                      "1-sigma per axis that the rotation's sigma allows for (default ",
                      refine::UncertaintyOptions{}.held_translation_sigma_m * 100.0,
                      ": a start measured by hand or from drawings; 0: the sigma conditional on "
                      "the held translation; docs/refine.md \"Uncertainty\")"));
}

refine::RefineRun refine_request(const FrameRequest& request,
                                 const RefineArgs& a,
                                 const StartOptions& start,
                                 int threads,
                                 bool progress) {
  const auto t0 = std::chrono::steady_clock::now();
  refine::RefineRun run;
  run.solve = solve_options(a, threads);
  refine::PrepareOptions prepare;
  apply_deskew_mode(a.deskew, &prepare);
  const std::optional<bool> translation = parse_auto_on_off("--translation", a.translation);
  prepare.threads = threads;
  const StartPose begin = prepare_run(request, start, a.gt, prepare, "refine", &run, progress);
  run.solve.estimate_translation =
      translation.value_or(run.prepared.frames.size() >= refine::kMinFramesForTranslation);
  const int64_t stages =
      run.prepared.frames.empty()
          ? 0
          : static_cast<int64_t>(run.prepared.frames.front().image.levels.size());
  std::optional<core::ProgressBar> bar;
  if (progress) bar.emplace("refine", stages * run.solve.max_iterations_per_stage, "it");
  run.result = refine::refine_extrinsic(
      run.prepared.frames, begin.T_cam_lidar, run.solve, refine::VisibilityOptions{},
      [&](int stage, int iteration) {
        if (bar) {
          bar->update(stage * run.solve.max_iterations_per_stage + iteration,
                      str("stage ", stage + 1, "/", stages));
        }
      });
  if (bar) {
    bar->finish(run.result.kept_start || !run.result.determinacy.determined ? "start kept"
                                                                            : "refined");
  }
  refine::release_features(&run.prepared);
  run.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

namespace {

void run_refine(const RefineArgs& a) {
  const int threads = apply_common_options(a.common);
  if (!a.frames.rig.empty()) return run_refine_rig(a, threads);
  if (a.fit_pairs) throw ConfigError("--fit-pairs: only with --rig (it fits a rig's cameras)");
  core::OutputFolder out(a.out, a.force);
  const refine::RefineRun run = refine_request(resolve_frames(a.frames), a, a.start, threads, true);
  const auto result = refine::refine_result_json(run);
  refine::write_refine_outputs(out.staging(), run, result);
  out.commit();
  std::fprintf(stderr, "score %.4f -> %.4f%s; wrote %s/{%s,result.json,report.md}\n",
               run.result.score_before.value, run.result.score_refined.value,
               refine::outcome_note(run.result), a.out.c_str(),
               run.camera_file ? run.calib_file.filename().c_str() : "calib.txt");
}

void run_refine_rig(const RefineArgs& a, int threads) {
  run_rig_command(a.frames, a.start, a.gt, a.out, a.force, threads, "refine", a.fit_pairs,
                  [&](const FrameRequest& request, const StartOptions& start, int camera_threads) {
                    CameraRun c;
                    c.run = refine_request(request, a, start, camera_threads, false);
                    c.result = refine::refine_result_json(c.run);
                    c.write = [run = c.run, result = c.result](const std::filesystem::path& dir) {
                      refine::write_refine_outputs(dir, run, result);
                    };
                    return c;
                  });
}

}  // namespace

void register_refine(CLI::App& app) {
  auto a = std::make_shared<RefineArgs>();
  CLI::App* cmd = app.add_subcommand(
      "refine", "Refine T_cam_lidar over frames by edge alignment and NID (no ground truth)");
  add_frame_options(cmd, &a->frames);
  add_fit_pairs_option(cmd, &a->fit_pairs);
  add_start_options(cmd, &a->start);
  cmd->add_option("--gt", a->gt, "Calibration file holding the true extrinsic");
  cmd->add_option("--objective", a->objective, "edges, nid or both (default)");
  cmd->add_option("--deskew", a->deskew, kDeskewHelp);
  cmd->add_option("--translation", a->translation,
                  "auto (default: refined from 3 frames on, kept below), on, off");
  add_bound_options(cmd, &a->bounds);
  cmd->add_option("--determinacy", a->determinacy,
                  "on (default): keep the start, and say determined: false, where the frames do "
                  "not determine the pose (docs/refine.md \"Never quietly worse\"); off: always "
                  "take the optimiser's estimate when it scores higher");
  add_sigma_options(cmd, a.get());
  cmd->add_option("--hops", a->hops,
                  "on (default): search again from the best edge result moved 6 and 12 cm / "
                  "0.5 and 1 deg along and about each axis (docs/refine.md); off: the seven "
                  "starts alone");
  cmd->add_option("--out", a->out, "Output folder")->required();
  cmd->add_flag("--force", a->force, "Replace an existing output folder");
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_refine(*a); });
}

}  // namespace calibformer::cli
