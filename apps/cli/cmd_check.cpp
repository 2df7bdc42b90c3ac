/// `calibformer check`: is an existing calibration still right? (docs/check.md)
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"
#include "calibformer/refine/check.h"

#include "commands.h"
#include "refine_request.h"
#include "rig_runner.h"

namespace calibformer::cli {
namespace {
using nlohmann::ordered_json;

struct CheckArgs {
  CheckArgs() {
    refine.hops = "off";             // starting at a calibration, the seven starts suffice
    refine.correction_test = false;  // a small deviation is the verdict `ok`, not undetermined
  }
  RefineArgs refine;
  refine::CheckOptions check;
};

ordered_json check_json(const refine::CheckResult& c,
                        const refine::RefineRun& run,
                        const refine::CheckOptions& o) {
  ordered_json j;
  j["verdict"] = refine::to_string(c.verdict);
  j["reason"] = c.reason;
  j["deviation_cm"] = refine::axes_cm(c.deviation_t_m);
  j["deviation_deg"] = refine::axes_deg(c.deviation_r_rad);
  j["deviation_norm_cm"] = c.deviation_t_norm_m * 100.0;
  j["deviation_geodesic_deg"] = c.deviation_r_geodesic_rad * kRadToDeg;
  j["sigma_cm"] = refine::axes_cm(c.sigma_t_m);
  j["sigma_deg"] = refine::axes_deg(c.sigma_r_rad);
  j["translation_checked"] = c.translation_checked;
  j["score_calibration"] = run.result.score_before.value;
  j["score_best"] = run.result.score_refined.value;
  j["score_margin"] = c.score_margin;
  j["thresholds"] = {{"drift_t_cm", o.drift_t_cm},
                     {"drift_r_deg", o.drift_r_deg},
                     {"max_sigma_share", o.max_sigma_share}};
  j["frames_used"] = run.prepared.frames.size();
  j["seconds"] = run.total_s;
  j["refinement"] = "refine/result.json";
  return j;
}

std::string check_report(const refine::CheckResult& c, const refine::RefineRun& run) {
  std::string md = str("# Calibration check: **", refine::to_string(c.verdict), "**\n\n", c.reason,
                       ".\n\n", run.prepared.frames.size(),
                       " frames; the refinement from the "
                       "calibration is in [refine/](refine/report.md).\n\n");
  md +=
      "| | x [cm] | y [cm] | z [cm] | roll [deg] | pitch [deg] | yaw [deg] |\n"
      "|---|---|---|---|---|---|---|\n";
  const auto row = [](const char* name, const Eigen::Vector3d& t, const Eigen::Vector3d& r) {
    return str("| ", name, " | ", t.x() * 100, " | ", t.y() * 100, " | ", t.z() * 100, " | ",
               r.x() * kRadToDeg, " | ", r.y() * kRadToDeg, " | ", r.z() * kRadToDeg, " |\n");
  };
  md += row("deviation", c.deviation_t_m, c.deviation_r_rad);
  md += row("1-sigma", c.sigma_t_m, c.sigma_r_rad);
  md += str("\nScore at the calibration ", run.result.score_before.value,
            ", at the best "
            "alignment ",
            run.result.score_refined.value, " (margin ", c.score_margin, ").\n\n");
  md +=
      "![the calibration](refine/overlay_start.png)\n\n![the best "
      "alignment](refine/overlay_result.png)\n";
  return md;
}

/// Writes one camera's check (check.json, report.md, refine/) into `dir`.
void write_check_outputs(const std::filesystem::path& dir,
                         const refine::CheckResult& c,
                         const refine::RefineRun& run,
                         const refine::CheckOptions& o) {
  refine::write_refine_outputs(dir / "refine", run, refine::refine_result_json(run));
  core::write_file_atomic(dir / "check.json", check_json(c, run, o).dump(2) + "\n");
  core::write_file_atomic(dir / "report.md", check_report(c, run));
}

/// The rig's check.json and report.md: its verdict, each camera's verdict and deviation.
void write_rig_summary(const std::filesystem::path& dir,
                       const RigRunner& runner,
                       const std::vector<refine::CheckResult>& checks,
                       const refine::CheckOptions& o,
                       refine::Verdict verdict) {
  ordered_json cameras = ordered_json::array();
  std::string md = str("# Calibration check of a rig: **", refine::to_string(verdict), "**\n\n",
                       "| camera | verdict | deviation [cm / deg] | reason |\n|---|---|---|---|\n");
  for (size_t i = 0; i < runner.outcomes().size(); ++i) {
    const CameraOutcome& cam = runner.outcomes()[i];
    if (!cam.ok) {
      cameras.push_back({{"name", cam.name}, {"status", "failed"}, {"error", cam.error}});
      md += str("| ", cam.name, " | failed | - | ", cam.error, " |\n");
      continue;
    }
    const refine::CheckResult& c = checks[i];
    cameras.push_back({{"name", cam.name},
                       {"status", "ok"},
                       {"verdict", refine::to_string(c.verdict)},
                       {"reason", c.reason},
                       {"deviation_norm_cm", c.deviation_t_norm_m * 100.0},
                       {"deviation_geodesic_deg", c.deviation_r_geodesic_rad * kRadToDeg},
                       {"check", cam.name + "/check.json"}});
    md += str("| [", cam.name, "](", cam.name, "/report.md) | ", refine::to_string(c.verdict),
              " | ", fixed(c.deviation_t_norm_m * 100.0, 2), " / ",
              fixed(c.deviation_r_geodesic_rad * kRadToDeg, 3), " | ", c.reason, " |\n");
  }
  const ordered_json j = {{"verdict", refine::to_string(verdict)},
                          {"cameras", cameras},
                          {"thresholds",
                           {{"drift_t_cm", o.drift_t_cm},
                            {"drift_r_deg", o.drift_r_deg},
                            {"max_sigma_share", o.max_sigma_share}}},
                          {"seconds", runner.seconds()}};
  core::write_file_atomic(dir / "check.json", j.dump(2) + "\n");
  core::write_file_atomic(dir / "report.md", md);
}

/// check --rig: every camera against its calibration in the rig file; the rig's verdict is
/// the worst (refine::rig_verdict). A camera that fails is named, the others are written, and
/// the exit is 2.
void run_check_rig(const CheckArgs& a, int threads) {
  if (!a.refine.start.init.empty()) {
    throw ConfigError(
        "--init: not with --rig (each camera is checked against its calibration "
        "in the rig file)");
  }
  const io::Rig rig = io::read_rig(a.refine.frames.rig);
  core::OutputFolder folder(a.refine.out, a.refine.force, "check.json");
  RigRunner runner(rig, a.refine.frames, threads);
  runner.run([&](const FrameRequest& request, size_t, int camera_threads) {
    CameraRun c;
    c.run = refine_request(request, a.refine, a.refine.start, camera_threads, false);
    return c;
  });
  std::vector<refine::CheckResult> checks(runner.outcomes().size());
  std::vector<refine::Verdict> verdicts;
  for (size_t i = 0; i < checks.size(); ++i) {
    const CameraOutcome& cam = runner.outcomes()[i];
    if (!cam.ok) continue;
    checks[i] =
        assess_check(cam.camera.run.result, cam.camera.run.solve.estimate_translation, a.check);
    verdicts.push_back(checks[i].verdict);
    write_check_outputs(folder.staging() / cam.name, checks[i], cam.camera.run, a.check);
  }
  const refine::Verdict verdict = refine::rig_verdict(verdicts);
  write_rig_summary(folder.staging(), runner, checks, a.check, verdict);
  folder.commit();
  for (size_t i = 0; i < checks.size(); ++i) {
    const CameraOutcome& cam = runner.outcomes()[i];
    if (cam.ok)
      std::fprintf(stderr, "%s: %s; %s\n", cam.name.c_str(), refine::to_string(checks[i].verdict),
                   checks[i].reason.c_str());
  }
  std::fprintf(stderr, "rig: %s; wrote %s/{check.json,report.md} and a folder per camera\n",
               refine::to_string(verdict), a.refine.out.c_str());
  if (verdicts.size() != checks.size()) throw ConfigError(runner.failure_message());
  set_exit_code(refine::exit_code(verdict));
}

/// Runs `f`, an unreadable or unusable input becoming a ConfigError: exit 2, as check promises.
template <typename F>
void as_bad_input(const F& f) {
  try {
    f();
  } catch (const ConfigError&) {
    throw;
  } catch (const Error& e) {
    throw ConfigError(e.what());
  }
}

void run_check(const CheckArgs& a) {
  const int threads = apply_common_options(a.refine.common);
  a.check.validate();
  if (!a.refine.frames.rig.empty()) return as_bad_input([&] { run_check_rig(a, threads); });
  core::OutputFolder out(a.refine.out, a.refine.force, "check.json");
  refine::RefineRun run;
  as_bad_input([&] {
    run = refine_request(resolve_frames(a.refine.frames), a.refine, a.refine.start, threads, true);
  });
  const refine::CheckResult c = assess_check(run.result, run.solve.estimate_translation, a.check);
  write_check_outputs(out.staging(), c, run, a.check);
  out.commit();
  std::fprintf(stderr, "%s: %s; wrote %s/{check.json,report.md}\n", refine::to_string(c.verdict),
               c.reason.c_str(), a.refine.out.c_str());
  set_exit_code(refine::exit_code(c.verdict));
}

}  // namespace

void register_check(CLI::App& app) {
  auto a = std::make_shared<CheckArgs>();
  CLI::App* cmd = app.add_subcommand(
      "check",
      "Is a calibration still right? Verdict ok (exit 0), drifted (3) or undetermined "
      "(4), with no ground truth (docs/check.md)");
  add_frame_options(cmd, &a->refine.frames);
  cmd->add_option("--init", a->refine.start.init,
                  "JSON file with the T_cam_lidar to check instead of the calibration's");
  cmd->add_option("--drift-t-cm", a->check.drift_t_cm,
                  "A larger translation deviation (norm) is a drift [cm]")
      ->capture_default_str();
  cmd->add_option("--drift-r-deg", a->check.drift_r_deg,
                  "A larger rotation deviation (geodesic) is a drift [deg]")
      ->capture_default_str();
  cmd->add_option("--deskew", a->refine.deskew, kDeskewHelp);
  cmd->add_option("--hops", a->refine.hops,
                  "off (default): the refinement's edge search from its seven starts alone; on: "
                  "also hops from its best result (docs/refine.md), for far drifts")
      ->capture_default_str();
  add_sigma_options(cmd, &a->refine);
  cmd->add_option("--out", a->refine.out, "Output folder")->required();
  cmd->add_flag("--force", a->refine.force, "Replace an existing output folder");
  add_common_options(cmd, &a->refine.common);
  cmd->callback([a]() { run_check(*a); });
}

}  // namespace calibformer::cli
