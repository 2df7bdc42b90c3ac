/// `calibformer refine`: targetless multi-frame geometric refinement of T_cam_lidar.
#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/progress.h"
#include "calibformer/data/image_io.h"
#include "calibformer/data/kitti_calib.h"
#include "calibformer/refine/report.h"
#include "commands.h"

namespace calibformer::cli {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
/// Frames refined together at most: 60 frames of 1408 x 376 px stay under 4 GB.
constexpr int64_t kMaxFrames = 60;
/// With fewer frames `--translation auto` refines the rotation only (docs/refine.md).
constexpr size_t kMinFramesForTranslation = 3;

struct RefineArgs {
  CommonOptions common;
  StartOptions start;
  std::string sequence, frames, image, cloud, calib, gt, out;
  std::string objective = "both", deskew = "on", translation = "auto";
  int64_t max_frames = 40;
  double bound_t_cm = 30.0, bound_r_deg = 3.0;
  bool force = false;
};

bool parse_on_off(const std::string& flag, const std::string& value) {
  if (value == "on") return true;
  if (value == "off") return false;
  throw ConfigError(c10::str(flag, " ", value, ": expected on or off"));
}

/// Frames whose features fit the memory budget: ~64 bytes a pixel a frame (docs/refine.md).
int64_t frames_in_budget(const std::filesystem::path& first_image) {
  constexpr double kBudgetBytes = 3.5e9, kBytesPerPixel = 64.0;
  try {
    const cv::Size size = data::read_png_size(first_image);
    const double per_frame = kBytesPerPixel * size.width * size.height;
    return std::max<int64_t>(1, static_cast<int64_t>(kBudgetBytes / per_frame));
  } catch (const Error&) {
    return kMaxFrames;  // not a PNG or unreadable: the frame's own check reports it
  }
}

std::vector<refine::FrameSource> frame_sources(const RefineArgs& a,
                                               std::vector<refine::RejectedFrame>* rejected) {
  if (a.sequence.empty()) {
    return {{std::filesystem::path(a.cloud).stem().string(), a.image, a.cloud, {}, 0.0}};
  }
  refine::SequenceSelection selection;
  if (!a.frames.empty()) selection.range = refine::parse_frame_range(a.frames);
  if (a.max_frames < 1 || a.max_frames > kMaxFrames) {
    throw ConfigError(c10::str("--max-frames ", a.max_frames, ": expected 1 to ", kMaxFrames,
                               " (each frame holds ~30 MB of features; docs/refine.md)"));
  }
  selection.max_frames = a.max_frames;
  auto sources = refine::list_sequence_frames(a.sequence, selection,
                                              refine::ScanTiming{}.period_s, rejected);
  const int64_t budget = sources.empty() ? kMaxFrames : frames_in_budget(sources.front().image);
  if (static_cast<int64_t>(sources.size()) > budget) {
    std::fprintf(stderr, "calibformer refine: warning: %lld frames of this image size fit the "
                 "3.5 GB feature budget; using %lld evenly spaced frames\n",
                 static_cast<long long>(budget), static_cast<long long>(budget));
    selection.max_frames = budget;
    rejected->clear();
    sources = refine::list_sequence_frames(a.sequence, selection, refine::ScanTiming{}.period_s,
                                           rejected);
  }
  return sources;
}

refine::SolveOptions solve_options(const RefineArgs& a, int threads) {
  refine::SolveOptions o;
  o.objective = refine::parse_objective(a.objective);
  o.bound_translation_m = a.bound_t_cm / 100.0;
  o.bound_rotation_rad = a.bound_r_deg * kDegToRad;
  o.threads = threads;
  o.validate();
  return o;
}

void run_refine(const RefineArgs& a) {
  const auto start = std::chrono::steady_clock::now();
  const int threads = apply_common_options(a.common);
  if (a.sequence.empty() == (a.image.empty() || a.cloud.empty())) {
    throw ConfigError("give either --sequence DIR or both --image IMG and --cloud BIN");
  }
  if (a.sequence.empty() && !a.frames.empty()) throw ConfigError("--frames needs --sequence");
  refine::RefineRun run;
  run.solve = solve_options(a, threads);
  run.deskew = parse_on_off("--deskew", a.deskew);
  if (a.translation != "auto") parse_on_off("--translation", a.translation);
  core::OutputFolder out(a.out, a.force);
  const std::string calib_path =
      a.calib.empty() && !a.sequence.empty() ? a.sequence + "/calib.txt" : a.calib;
  if (calib_path.empty()) throw ConfigError("--calib is required with --image and --cloud");
  run.calib = data::read_kitti_calib(calib_path);
  const StartPose begin = resolve_start(a.start, run.calib.T_cam_lidar);
  const geometry::Pose& T_start = begin.T_cam_lidar;
  run.start_source = begin.source;
  if (begin.perturbed) run.T_gt = run.calib.T_cam_lidar;
  if (!a.gt.empty()) run.T_gt = data::read_kitti_calib(a.gt).T_cam_lidar;

  run.sources = frame_sources(a, &run.prepared.rejected);
  refine::PrepareOptions prepare;
  prepare.deskew = run.deskew;
  prepare.threads = threads;
  core::ProgressBar frames_bar("frames", static_cast<int64_t>(run.sources.size()), "frame");
  const auto prepare_start = std::chrono::steady_clock::now();
  const auto listed_rejections = run.prepared.rejected;
  run.prepared = refine::prepare_frames(run.sources, run.calib.K, T_start, prepare,
                                        [&](int64_t done) { frames_bar.update(done); });
  run.prepared.rejected.insert(run.prepared.rejected.begin(), listed_rejections.begin(),
                               listed_rejections.end());
  frames_bar.finish(c10::str(run.prepared.frames.size(), " used"));
  for (const auto& f : run.prepared.rejected) {
    std::fprintf(stderr, "calibformer refine: warning: frame %s skipped: %s\n", f.name.c_str(),
                 f.reason.c_str());
  }
  if (run.prepared.frames.empty()) {
    throw Error(c10::str("no usable frame (", run.prepared.rejected.size(),
                         " rejected, reasons above); nothing written"));
  }
  run.prepare_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - prepare_start).count();
  run.solve.estimate_translation =
      a.translation == "auto" ? run.prepared.frames.size() >= kMinFramesForTranslation
                              : parse_on_off("--translation", a.translation);

  const int64_t stages = static_cast<int64_t>(prepare.image.edge_widths_px.size());
  core::ProgressBar refine_bar("refine", stages * run.solve.max_iterations_per_stage, "it");
  run.result = refine::refine_extrinsic(
      run.prepared.frames, T_start, run.solve, refine::VisibilityOptions{},
      [&](int stage, int iteration) {
        refine_bar.update(stage * run.solve.max_iterations_per_stage + iteration,
                          c10::str("stage ", stage + 1, "/", stages));
      });
  refine_bar.finish(run.result.kept_start ? "start kept" : "refined");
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
  cmd->add_option("--sequence", a->sequence,
                  "KITTI odometry sequence folder (image_2/, velodyne/, calib.txt)");
  cmd->add_option("--frames", a->frames, "Frames A:B of the sequence (0-based, B excluded)");
  cmd->add_option("--max-frames", a->max_frames,
                  "At most this many evenly spaced frames (default 40, at most 60)");
  cmd->add_option("--image", a->image, "One image (with --cloud) instead of a sequence");
  cmd->add_option("--cloud", a->cloud, "Its Velodyne scan (.bin)");
  cmd->add_option("--calib", a->calib,
                  "Calibration: odometry calib.txt, object calib or raw calib folder "
                  "(default with --sequence: DIR/calib.txt)");
  add_start_options(cmd, &a->start);
  cmd->add_option("--gt", a->gt, "Calibration file holding the true extrinsic");
  cmd->add_option("--objective", a->objective, "edges, nid or both (default)");
  cmd->add_option("--deskew", a->deskew,
                  "on (default): de-skew scans with the ego-motion from consecutive scans; off");
  cmd->add_option("--translation", a->translation,
                  "auto (default: refined from 3 frames on, kept below), on, off");
  cmd->add_option("--bound-t-cm", a->bound_t_cm, "Largest change per axis [cm] (default 30)");
  cmd->add_option("--bound-r-deg", a->bound_r_deg, "Largest change per axis [deg] (default 3)");
  cmd->add_option("--out", a->out, "Output folder")->required();
  cmd->add_flag("--force", a->force, "Replace an existing output folder");
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_refine(*a); });
}

}  // namespace calibformer::cli
