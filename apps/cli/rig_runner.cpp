#include "rig_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <thread>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/geometry/pose_error.h"

#include "commands.h"

namespace calibformer::cli {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

/// The per-camera error block of a run with a known truth (--perturb-*), else null.
ordered_json truth_json(const refine::RefineRun& run) {
  if (!run.T_gt) return nullptr;
  const auto before = geometry::pose_error(run.result.T_start, *run.T_gt);
  const auto after = geometry::pose_error(run.result.T_cam_lidar, *run.T_gt);
  return {{"start_translation_cm", before.translation_l2_cm},
          {"start_rotation_deg", before.geodesic_deg},
          {"result_translation_cm", after.translation_l2_cm},
          {"result_rotation_deg", after.geodesic_deg}};
}
}  // namespace

PairCheck check_pair(const io::RigPair& pair,
                     const geometry::Pose& T_to_lidar,
                     const geometry::Pose& T_from_lidar) {
  const geometry::Pose implied = T_to_lidar * T_from_lidar.inverse();
  const geometry::Pose E = implied * pair.T_to_from.inverse();
  PairCheck c;
  c.from = pair.from;
  c.to = pair.to;
  c.rotation_deg = geometry::rotation_angle(E.linear()) * kRadToDeg;
  c.translation_cm = E.translation().norm() * 100.0;
  return c;
}

RigRunner::RigRunner(io::Rig rig, const FrameOptions& frames, int threads)
    : rig_(std::move(rig)), threads_(std::max(1, threads)) {
  const size_t parallel = std::min(rig_.cameras.size(), static_cast<size_t>(threads_));
  int64_t budget = frames.max_frames;
  for (const auto& cam : rig_.cameras) {
    // Each camera's folder is listed first to size its frames; the smallest budget holds.
    std::vector<refine::RejectedFrame> ignored;
    refine::SequenceSelection all;
    const auto sources = refine::list_folder_frames(cam.images, rig_.lidar.scans, {}, all,
                                                    refine::ScanTiming{}.period_s, &ignored);
    if (!sources.empty()) budget = std::min(budget, frames_in_budget(sources.front().image));
  }
  budget = std::max<int64_t>(1, budget / static_cast<int64_t>(std::max<size_t>(1, parallel)));
  requests_ = resolve_rig_frames(frames, rig_, budget);
}

size_t RigRunner::parallel() const {
  return std::max<size_t>(1, std::min(rig_.cameras.size(), static_cast<size_t>(threads_)));
}

void RigRunner::run(const CameraJob& job) {
  const auto t0 = std::chrono::steady_clock::now();
  outcomes_.assign(rig_.cameras.size(), {});
  const int per_camera = std::max(1, threads_ / static_cast<int>(parallel()));
  std::atomic<size_t> next{0};
  const auto worker = [&] {
    for (size_t i = next++; i < outcomes_.size(); i = next++) {
      CameraOutcome& o = outcomes_[i];
      o.name = rig_.cameras[i].name;
      try {
        o.camera = job(requests_[i], i, per_camera);
        o.ok = true;
      } catch (const std::exception& e) {
        o.error = e.what();
      }
      std::fprintf(stderr, "calibformer: camera %s %s%s\n", o.name.c_str(),
                   o.ok ? "done" : "failed: ", o.ok ? "" : o.error.c_str());
    }
  };
  std::vector<std::thread> pool;
  for (size_t k = 1; k < parallel(); ++k) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<PairCheck> RigRunner::pair_checks() const {
  std::vector<PairCheck> checks;
  const auto find = [&](const std::string& name) -> const CameraOutcome* {
    for (const auto& o : outcomes_) {
      if (o.name == name && o.ok) return &o;
    }
    return nullptr;
  };
  for (const auto& pair : rig_.pairs) {
    const CameraOutcome* from = find(pair.from);
    const CameraOutcome* to = find(pair.to);
    if (from == nullptr || to == nullptr) continue;
    checks.push_back(
        check_pair(pair, to->camera.run.result.T_cam_lidar, from->camera.run.result.T_cam_lidar));
  }
  return checks;
}

io::Rig RigRunner::result_rig() const {
  io::Rig out = rig_;
  for (size_t i = 0; i < out.cameras.size(); ++i) {
    auto& cam = out.cameras[i];
    cam.calib_file.clear();  // written inline: the rig file stands alone
    cam.calib.format = io::CameraCalibFormat::kRig;
    if (outcomes_[i].ok) cam.calib.T_cam_lidar = outcomes_[i].camera.run.result.T_cam_lidar;
  }
  return out;
}

ordered_json RigRunner::summary_json(const std::vector<PairCheck>& pairs) const {
  ordered_json cameras = ordered_json::array();
  for (const auto& o : outcomes_) {
    ordered_json c = {{"name", o.name}, {"status", o.ok ? "ok" : "failed"}};
    if (!o.ok) {
      c["error"] = o.error;
    } else {
      const auto& r = o.camera.run.result;
      c["result"] = o.name + "/result.json";
      c["frames_used"] = o.camera.run.prepared.frames.size();
      c["score_start"] = r.score_before.value;
      c["score_result"] = r.score_after.value;
      c["kept_start"] = r.kept_start;
      c["determined"] = r.determinacy.determined;
      c["errors"] = truth_json(o.camera.run);
    }
    cameras.push_back(c);
  }
  ordered_json pair_rows = ordered_json::array();
  for (const auto& p : pairs) {
    pair_rows.push_back({{"from", p.from},
                         {"to", p.to},
                         {"rotation_deg", p.rotation_deg},
                         {"translation_cm", p.translation_cm}});
  }
  return {{"rig", rig_.cameras.size()},
          {"cameras", cameras},
          {"pairs", pair_rows},
          {"parallel", parallel()},
          {"timings_s", {{"total", seconds_}}},
          {"peak_rss_mb", core::peak_rss_mb()}};
}

std::string RigRunner::summary_markdown(const std::vector<PairCheck>& pairs,
                                        const std::string& command) const {
  std::string md = str("# ", command, " of a rig: ", rig_.cameras.size(), " cameras\n\n");
  md += "| camera | lens | frames | score start -> result | truth: start -> result | status |\n";
  md += "|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < outcomes_.size(); ++i) {
    const auto& o = outcomes_[i];
    const std::string lens = camera::to_string(rig_.cameras[i].calib.camera.model());
    if (!o.ok) {
      md += str("| ", o.name, " | ", lens, " | - | - | - | failed: ", o.error, " |\n");
      continue;
    }
    const auto& run = o.camera.run;
    const auto t = truth_json(run);
    const std::string truth = t.is_null() ? "-"
                                          : str(fixed(t["start_translation_cm"], 2), " cm / ",
                                                fixed(t["start_rotation_deg"], 3), " deg -> ",
                                                fixed(t["result_translation_cm"], 2), " cm / ",
                                                fixed(t["result_rotation_deg"], 3), " deg");
    md +=
        str("| [", o.name, "](", o.name, "/report.md) | ", lens, " | ", run.prepared.frames.size(),
            " | ", fixed(run.result.score_before.value, 4), " -> ",
            fixed(run.result.score_after.value, 4), " | ", truth, " | ",
            run.result.kept_start || !run.result.determinacy.determined ? "start kept" : "refined",
            " |\n");
  }
  if (!pairs.empty()) {
    md +=
        "\nCalibrated pairs: the relative pose the two LiDAR calibrations imply, against the "
        "known one (an accuracy check that needs no LiDAR ground truth).\n\n";
    md += "| from | to | rotation [deg] | translation [cm] |\n|---|---|---|---|\n";
    for (const auto& p : pairs) {
      md += str("| ", p.from, " | ", p.to, " | ", fixed(p.rotation_deg, 4), " | ",
                fixed(p.translation_cm, 3), " |\n");
    }
  }
  md += str("\n", parallel(), " cameras at a time, ", fixed(seconds_, 1), " s in all.\n");
  return md;
}

bool RigRunner::write_outputs(const fs::path& dir, const std::string& command) const {
  bool all_ok = true;
  for (const auto& o : outcomes_) {
    all_ok = all_ok && o.ok;
    if (o.ok) o.camera.write(dir / o.name);
  }
  const auto pairs = pair_checks();
  core::write_file_atomic(dir / "report.md", summary_markdown(pairs, command));
  core::write_file_atomic(dir / "result.json", summary_json(pairs).dump(2) + "\n");
  io::write_rig(dir / "rig.yaml", result_rig());
  return all_ok;
}

void RigRunner::print_summary(const std::string& out) const {
  for (const auto& o : outcomes_) {
    if (!o.ok) continue;
    const auto& r = o.camera.run.result;
    std::fprintf(stderr, "%s: score %.4f -> %.4f%s\n", o.name.c_str(), r.score_before.value,
                 r.score_after.value, refine::outcome_note(r));
  }
  std::fprintf(stderr, "wrote %s/{report.md,result.json,rig.yaml} and a folder per camera\n",
               out.c_str());
}

std::string RigRunner::failure_message() const {
  std::string msg;
  for (const auto& o : outcomes_) {
    if (o.ok) continue;
    msg += str(msg.empty() ? "" : "; ", "camera ", o.name, " failed: ", o.error);
  }
  return msg + " (the other cameras' results are written)";
}

void run_rig_command(const FrameOptions& frames,
                     const StartOptions& start,
                     const std::string& gt,
                     const std::string& out,
                     bool force,
                     int threads,
                     const std::string& command,
                     const RigCameraJob& job) {
  if (!gt.empty())
    throw ConfigError("--gt: not with --rig (with --perturb-* the rig is the truth)");
  const io::Rig rig = io::read_rig(frames.rig);
  core::OutputFolder folder(out, force);
  RigRunner runner(rig, frames, threads);
  runner.run([&](const FrameRequest& request, size_t index, int camera_threads) {
    StartOptions camera_start = start;
    camera_start.seed += index;
    return job(request, camera_start, camera_threads);
  });
  const bool all_ok = runner.write_outputs(folder.staging(), command);
  folder.commit();
  runner.print_summary(out);
  if (!all_ok) throw Error(runner.failure_message());
}

}  // namespace calibformer::cli
