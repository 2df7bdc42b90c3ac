/// `calibformer refine`: targetless multi-frame geometric refinement of T_cam_lidar.
#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/data/image_io.h"
#include "calibformer/data/kitti_calib.h"
#include "calibformer/refine/report.h"
#include "commands.h"
#include "frame_input.h"

namespace calibformer::cli {
namespace {

struct RefineArgs {
  CommonOptions common;
  StartOptions start;
  FrameOptions frames;
  std::string gt, out;
  std::string objective = "both", deskew = "auto", translation = "auto", hops = "on";
  BoundOptions bounds;
  bool force = false;
};

refine::SolveOptions solve_options(const RefineArgs& a, int threads) {
  refine::SolveOptions o;
  o.objective = refine::parse_objective(a.objective);
  apply_bound_options(a.bounds, &o);
  o.hops = parse_on_off("--hops", a.hops);
  o.threads = threads;
  o.validate();
  return o;
}

void run_refine(const RefineArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  const int threads = apply_common_options(a.common);
  refine::RefineRun run;
  run.solve = solve_options(a, threads);
  refine::PrepareOptions prepare;
  apply_deskew_mode(a.deskew, &prepare);
  const std::optional<bool> translation = parse_auto_on_off("--translation", a.translation);
  core::OutputFolder out(a.out, a.force);
  prepare.threads = threads;
  const StartPose begin =
      prepare_run(resolve_frames(a.frames), a.start, a.gt, prepare, "refine", &run);
  const geometry::Pose& T_start = begin.T_cam_lidar;
  run.solve.estimate_translation =
      translation.value_or(run.prepared.frames.size() >= refine::kMinFramesForTranslation);

  const int64_t stages = static_cast<int64_t>(prepare.image.edge_widths_px.size());
  core::ProgressBar refine_bar("refine", stages * run.solve.max_iterations_per_stage, "it");
  run.result = refine::refine_extrinsic(
      run.prepared.frames, T_start, run.solve, refine::VisibilityOptions{},
      [&](int stage, int iteration) {
        refine_bar.update(stage * run.solve.max_iterations_per_stage + iteration,
                          c10::str("stage ", stage + 1, "/", stages));
      });
  refine_bar.finish(run.result.kept_start ? "start kept" : "refined");
  refine::release_features(&run.prepared);
  run.total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto result = refine::refine_result_json(run);
  refine::write_refine_outputs(out.staging(), run, result);
  out.commit();
  std::fprintf(stderr, "score %.4f -> %.4f%s; wrote %s/{calib.txt,result.json,report.md}\n",
               run.result.score_before.value, run.result.score_refined.value,
               run.result.kept_start ? " (worse: the start is kept)" : "", a.out.c_str());
}

}  // namespace

void register_refine(CLI::App& app) {
  auto a = std::make_shared<RefineArgs>();
  CLI::App* cmd = app.add_subcommand(
      "refine", "Refine T_cam_lidar over frames by edge alignment and NID (no ground truth)");
  add_frame_options(cmd, &a->frames);
  add_start_options(cmd, &a->start);
  cmd->add_option("--gt", a->gt, "Calibration file holding the true extrinsic");
  cmd->add_option("--objective", a->objective, "edges, nid or both (default)");
  cmd->add_option("--deskew", a->deskew, kDeskewHelp);
  cmd->add_option("--translation", a->translation,
                  "auto (default: refined from 3 frames on, kept below), on, off");
  add_bound_options(cmd, &a->bounds);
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
