#include "rig_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <optional>
#include <thread>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/json_rows.h"

#include "commands.h"

namespace calibformer::cli {
namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace {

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

/// The camera of group `group` that its fit left out, if any.
std::optional<size_t> group_outlier(const std::vector<refine::RigFitResult>& fit, size_t group) {
  for (size_t k = 0; k < fit.size(); ++k) {
    if (fit[k].outlier && fit[k].group == group) return k;
  }
  return std::nullopt;
}

/// A fitted camera's entry of result.json's `joint_fit.cameras`.
ordered_json fitted_camera_json(const std::string& name,
                                const refine::RigFitResult& f,
                                const CameraOutcome& own) {
  ordered_json c = {{"name", name},
                    {"fitted", f.fitted},
                    {"consistent", f.consistent},
                    {"outlier", f.outlier},
                    {"taken", f.fitted && f.consistent}};
  if (!f.fitted) return c;
  c["T_cam_lidar"] = io::json_rows(f.T_cam_lidar.matrix());
  const auto axes = [](const Eigen::Vector3d& v) { return ordered_json{v.x(), v.y(), v.z()}; };
  c["sigma_cm"] = axes(100.0 * f.sigma_translation_m);
  c["sigma_deg"] = axes(kRadToDeg * f.sigma_rotation_rad);
  if (!own.ok) return c;
  const auto& run = own.camera.run;
  const auto shift = geometry::pose_error(f.T_cam_lidar, run.result.T_cam_lidar);
  c["shift_from_own"] = {{"translation_cm", shift.translation_l2_cm},
                         {"rotation_deg", shift.geodesic_deg}};
  if (run.T_gt) {
    const auto e = geometry::pose_error(f.T_cam_lidar, *run.T_gt);
    c["errors"] = {{"result_translation_cm", e.translation_l2_cm},
                   {"result_rotation_deg", e.geodesic_deg}};
  }
  return c;
}

/// result.json's `joint_fit`: one entry per group with a fit, one per camera.
ordered_json joint_fit_json(const io::Rig& rig,
                            const std::vector<refine::RigFitResult>& fit,
                            const std::vector<CameraOutcome>& outcomes) {
  ordered_json groups = ordered_json::array(), cameras = ordered_json::array();
  for (size_t i = 0; i < fit.size(); ++i) {
    const auto& f = fit[i];
    cameras.push_back(fitted_camera_json(rig.cameras[i].name, f, outcomes[i]));
    if (f.group != i || !f.fitted) continue;
    ordered_json members = ordered_json::array();
    for (size_t k = 0; k < fit.size(); ++k) {
      if (fit[k].fitted && fit[k].group == i) members.push_back(rig.cameras[k].name);
    }
    const auto outlier = group_outlier(fit, i);
    groups.push_back({{"cameras", members},
                      {"usable", f.group_usable},
                      {"outlier", outlier ? ordered_json(rig.cameras[*outlier].name) : nullptr},
                      {"chi2", f.chi2},
                      {"chi2_limit", f.chi2_limit},
                      {"consistent", f.consistent}});
  }
  return {{"groups", groups}, {"cameras", cameras}};
}

/// report.md's section of the joint fit.
std::string joint_fit_markdown(const io::Rig& rig,
                               const std::vector<refine::RigFitResult>& fit,
                               const std::vector<CameraOutcome>& outcomes) {
  std::string md =
      "\nJoint fit under the pairs (`--fit-pairs`): each group's cameras moved together to the "
      "information-weighted mean of their estimates, the pairs held exactly; taken where the "
      "estimates agree with the pairs (chi-square test).\n\n"
      "| camera | group | chi2 / limit | shift from its own [cm / deg] | truth: own -> joint "
      "| taken |\n|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < fit.size(); ++i) {
    const auto& f = fit[i];
    const std::string& name = rig.cameras[i].name;
    if (!f.fitted) {
      md += str("| ", name, " | ", rig.cameras[f.group].name, " | - | - | - | no: ", f.group_usable,
                " usable camera(s) in the group |\n");
      continue;
    }
    std::string shift = "-", truth = "-";
    if (outcomes[i].ok) {
      const auto& run = outcomes[i].camera.run;
      const auto d = geometry::pose_error(f.T_cam_lidar, run.result.T_cam_lidar);
      shift = str(fixed(d.translation_l2_cm, 2), " / ", fixed(d.geodesic_deg, 3));
      if (run.T_gt) {
        const auto own = geometry::pose_error(run.result.T_cam_lidar, *run.T_gt);
        const auto joint = geometry::pose_error(f.T_cam_lidar, *run.T_gt);
        truth =
            str(fixed(own.translation_l2_cm, 2), " cm / ", fixed(own.geodesic_deg, 3), " deg -> ",
                fixed(joint.translation_l2_cm, 2), " cm / ", fixed(joint.geodesic_deg, 3), " deg");
      }
    }
    md += str("| ", name, " | ", rig.cameras[f.group].name, " | ", fixed(f.chi2, 1), " / ",
              fixed(f.chi2_limit, 1), " | ", shift, " | ", truth, " | ",
              !f.consistent ? "no: inconsistent"
              : f.outlier   ? "yes: its own estimate disagreed, left out of the fit"
                            : "yes",
              " |\n");
  }
  return md;
}

void print_fit_summary(const io::Rig& rig, const std::vector<refine::RigFitResult>& fit) {
  for (size_t i = 0; i < fit.size(); ++i) {
    const auto& f = fit[i];
    if (f.group != i) continue;
    if (!f.fitted) continue;
    const auto outlier = group_outlier(fit, i);
    const std::string left_out = outlier ? ", " + rig.cameras[*outlier].name + " left out" : "";
    std::fprintf(stderr, "joint fit of %s's group: chi2 %.1f (limit %.1f)%s, %s\n",
                 rig.cameras[i].name.c_str(), f.chi2, f.chi2_limit, left_out.c_str(),
                 f.consistent ? "taken into rig.yaml" : "inconsistent with the pairs, not taken");
  }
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

namespace {

/// The angle across a camera's image at its principal row [rad]: a wider view holds more of the
/// scan, and its refinement takes longer. A ray that does not exist (beyond a fisheye's image
/// circle) counts as the lens's widest.
double view_width_rad(const camera::Camera& camera) {
  const double row = camera.cy();
  Eigen::Vector3d left, right;
  const bool ok = camera.unproject(Eigen::Vector2d(0.0, row), &left) &&
                  camera.unproject(Eigen::Vector2d(camera.width() - 1.0, row), &right);
  if (!ok) return 2.0 * camera.max_angle_rad();
  return std::atan2(left.cross(right).norm(), left.dot(right));
}

/// The cameras' indices, widest view first (the longest refinements start first, so that two
/// cores are not left with one fisheye at the end); ties keep the rig's order.
std::vector<size_t> widest_first(const io::Rig& rig) {
  std::vector<double> width;
  for (const auto& cam : rig.cameras) width.push_back(view_width_rad(cam.calib.camera));
  std::vector<size_t> order(rig.cameras.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return width[a] > width[b] + 1e-9; });
  return order;
}

}  // namespace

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
  const std::vector<size_t> order = widest_first(rig_);
  std::atomic<size_t> next{0};
  const auto worker = [&] {
    for (size_t k = next++; k < order.size(); k = next++) {
      const size_t i = order[k];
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

size_t RigRunner::camera_index(const std::string& name) const {
  for (size_t i = 0; i < rig_.cameras.size(); ++i) {
    if (rig_.cameras[i].name == name) return i;
  }
  throw Error("the rig names no camera " + name);  // read_rig checks the pairs' names
}

std::vector<PairCheck> RigRunner::pair_checks() const {
  std::vector<PairCheck> checks;
  for (const auto& pair : rig_.pairs) {
    const CameraOutcome& from = outcomes_[camera_index(pair.from)];
    const CameraOutcome& to = outcomes_[camera_index(pair.to)];
    if (!from.ok || !to.ok) continue;
    checks.push_back(
        check_pair(pair, to.camera.run.result.T_cam_lidar, from.camera.run.result.T_cam_lidar));
  }
  return checks;
}

std::vector<refine::RigFitResult> RigRunner::fit_pairs() const {
  std::vector<refine::RigFitCamera> cameras(outcomes_.size());
  for (size_t i = 0; i < outcomes_.size(); ++i) {
    if (!outcomes_[i].ok) continue;
    const refine::RefineResult& r = outcomes_[i].camera.run.result;
    cameras[i].T_cam_lidar = r.T_cam_lidar;
    cameras[i].sigma_translation_m = r.sigma_translation_m;
    cameras[i].sigma_rotation_rad = r.sigma_rotation_rad;
    cameras[i].usable = !r.kept_start && r.determinacy.determined;
  }
  std::vector<refine::RigFitPair> pairs;
  for (const auto& p : rig_.pairs) {
    pairs.push_back({camera_index(p.from), camera_index(p.to), p.T_to_from});
  }
  return refine::fit_rig(cameras, pairs);
}

io::Rig RigRunner::result_rig(const std::vector<refine::RigFitResult>& fit) const {
  io::Rig out = rig_;
  for (size_t i = 0; i < out.cameras.size(); ++i) {
    auto& cam = out.cameras[i];
    cam.calib_file.clear();  // written inline: the rig file stands alone
    cam.calib.format = io::CameraCalibFormat::kRig;
    if (outcomes_[i].ok) cam.calib.T_cam_lidar = outcomes_[i].camera.run.result.T_cam_lidar;
    if (i < fit.size() && fit[i].fitted && fit[i].consistent) {
      cam.calib.T_cam_lidar = fit[i].T_cam_lidar;
    }
  }
  return out;
}

ordered_json RigRunner::summary_json(const std::vector<PairCheck>& pairs,
                                     const std::vector<refine::RigFitResult>& fit) const {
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
  ordered_json j = {{"rig", rig_.cameras.size()}, {"cameras", cameras}, {"pairs", pair_rows}};
  if (!fit.empty()) j["joint_fit"] = joint_fit_json(rig_, fit, outcomes_);
  j["parallel"] = parallel();
  j["timings_s"] = {{"total", seconds_}};
  j["peak_rss_mb"] = core::peak_rss_mb();
  return j;
}

std::string RigRunner::summary_markdown(const std::vector<PairCheck>& pairs,
                                        const std::vector<refine::RigFitResult>& fit,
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
  if (!fit.empty()) md += joint_fit_markdown(rig_, fit, outcomes_);
  md += str("\n", parallel(), " cameras at a time, ", fixed(seconds_, 1), " s in all.\n");
  return md;
}

bool RigRunner::write_outputs(const fs::path& dir,
                              const std::string& command,
                              const std::vector<refine::RigFitResult>& fit) const {
  bool all_ok = true;
  for (const auto& o : outcomes_) {
    all_ok = all_ok && o.ok;
    if (o.ok) o.camera.write(dir / o.name);
  }
  const auto pairs = pair_checks();
  core::write_file_atomic(dir / "report.md", summary_markdown(pairs, fit, command));
  core::write_file_atomic(dir / "result.json", summary_json(pairs, fit).dump(2) + "\n");
  io::write_rig(dir / "rig.yaml", result_rig(fit));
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

void add_fit_pairs_option(CLI::App* cmd, bool* fit_pairs) {
  cmd->add_flag("--fit-pairs", *fit_pairs,
                "With --rig: also fit the cameras jointly under the rig's pairs: each group's "
                "information-weighted mean, taken into rig.yaml where the estimates agree with "
                "the pairs (docs/cameras.md \"Joint fit\")");
}

void run_rig_command(const FrameOptions& frames,
                     const StartOptions& start,
                     const std::string& gt,
                     const std::string& out,
                     bool force,
                     int threads,
                     const std::string& command,
                     bool fit_pairs,
                     const RigCameraJob& job) {
  if (!gt.empty())
    throw ConfigError("--gt: not with --rig (with --perturb-* the rig is the truth)");
  const io::Rig rig = io::read_rig(frames.rig);
  if (fit_pairs && rig.pairs.empty()) {
    throw ConfigError(str("--fit-pairs: ", frames.rig, " has no pairs: entries to fit under"));
  }
  core::OutputFolder folder(out, force);
  RigRunner runner(rig, frames, threads);
  runner.run([&](const FrameRequest& request, size_t index, int camera_threads) {
    StartOptions camera_start = start;
    camera_start.seed += index;
    return job(request, camera_start, camera_threads);
  });
  const auto fit = fit_pairs ? runner.fit_pairs() : std::vector<refine::RigFitResult>{};
  const bool all_ok = runner.write_outputs(folder.staging(), command, fit);
  folder.commit();
  runner.print_summary(out);
  print_fit_summary(rig, fit);
  if (!all_ok) throw Error(runner.failure_message());
}

}  // namespace calibformer::cli
