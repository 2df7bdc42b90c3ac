#include "calibformer/calibrate/report.h"

#include <cmath>

#include <c10/util/StringUtil.h>

#include "calibformer/core/units.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/json_rows.h"

namespace calibformer::calibrate {
namespace {
using nlohmann::ordered_json;

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

/// A network stage's row shows the plain mean of its frames; its fusion decides what goes on.
bool is_network(const StageOutcome& s) { return s.name.rfind("network", 0) == 0; }

ordered_json axes_cm(const Eigen::Vector3d& v_m) {
  return {{"x", v_m.x() * 100}, {"y", v_m.y() * 100}, {"z", v_m.z() * 100}};
}
ordered_json axes_deg(const Eigen::Vector3d& v_rad) {
  return {{"roll", v_rad.x() * kRadToDeg},
          {"pitch", v_rad.y() * kRadToDeg},
          {"yaw", v_rad.z() * kRadToDeg}};
}

ordered_json errors_of(const geometry::Pose& T, const geometry::Pose& T_gt) {
  return io::error_summary_json(geometry::summarize_errors({geometry::pose_error(T, T_gt)}));
}

ordered_json stage_json(const StageOutcome& s, const std::optional<geometry::Pose>& T_gt) {
  ordered_json j;
  j["name"] = s.name;
  j["T_cam_lidar"] = io::json_rows(s.T_estimate.matrix());
  j["t_m"] = {s.T_estimate.translation().x(), s.T_estimate.translation().y(),
              s.T_estimate.translation().z()};
  const Eigen::Vector3d e = geometry::euler_from_rotation(s.T_estimate.linear()) * kRadToDeg;
  j["euler_deg"] = {{"rx", e.x()}, {"ry", e.y()}, {"rz", e.z()}};
  j["score"] = {
      {"value", s.score.value}, {"edge_alignment", s.score.edge_alignment}, {"nid", s.score.nid}};
  if (!is_network(s)) j["kept_previous"] = s.kept_previous;
  if (!s.origin.empty()) j["origin"] = s.origin;
  j["seconds"] = s.seconds;
  if (!s.checkpoint.empty()) j["checkpoint"] = s.checkpoint;
  if (!s.frame_estimates.empty()) {
    j["frames"] = s.frame_estimates.size();
    double passes = 0;
    for (auto p : s.frame_passes) passes += static_cast<double>(p);
    j["mean_passes"] = passes / static_cast<double>(s.frame_passes.size());
  }
  if (s.name != "start" && !is_refine_stage(s.name)) {
    j["spread_cm"] = axes_cm(s.spread_translation_m);
    j["spread_deg"] = axes_deg(s.spread_rotation_rad);
  }
  if (s.name.rfind("fusion", 0) == 0) j["outlier_frames"] = s.outlier_frames;
  if (T_gt) {
    j["errors"] = errors_of(s.T_estimate, *T_gt);
    if (!s.frame_estimates.empty()) {
      std::vector<geometry::PoseError> per_frame;
      for (const auto& T : s.frame_estimates) per_frame.push_back(geometry::pose_error(T, *T_gt));
      j["frame_errors"] = io::error_summary_json(geometry::summarize_errors(per_frame));
    }
  }
  return j;
}

std::string stage_table(const CalibrateRun& run) {
  const auto& T_gt = run.refine_run.T_gt;
  std::string md = "| stage | score | taken | time [s] | spread [cm] | spread [deg] |";
  md += T_gt ? " error [cm] | error [deg] |\n|---|---|---|---|---|---|---|---|\n"
             : "\n|---|---|---|---|---|---|\n";
  for (const auto& s : run.result.stages) {
    const bool spread = s.name != "start" && !is_refine_stage(s.name);
    const bool named_origin = s.origin.empty() || s.name.find(s.origin) != std::string::npos;
    md += c10::str("| ", s.name, named_origin ? "" : c10::str(" (from ", s.origin, ")"), " | ",
                   fixed(s.score.value, 4), " | ",
                   is_network(s) ? "(fused below)" : (s.kept_previous ? "no" : "yes"), " | ",
                   fixed(s.seconds, 2), " | ",
                   spread ? fixed(s.spread_translation_m.norm() * 100, 2) : "", " | ",
                   spread ? fixed(s.spread_rotation_rad.norm() * kRadToDeg, 3) : "", " |");
    if (T_gt) {
      const auto e = geometry::pose_error(s.T_estimate, *T_gt);
      md += c10::str(" ", fixed(e.translation_l2_cm, 2), " | ", fixed(e.geodesic_deg, 3), " |");
    }
    md += "\n";
  }
  return md;
}
}  // namespace

void summarise_into_refine_run(CalibrateRun& run) {
  auto& r = run.refine_run.result;
  const auto& c = run.result;
  const geometry::Pose T_start = c.stages.front().T_estimate;
  if (c.refinement) r = *c.refinement;
  r.T_start = T_start;
  r.T_cam_lidar = c.T_cam_lidar;
  r.score_before = c.stages.front().score;
  // The score of the result: the last stage that was taken (the start if none was).
  r.score_after = c.stages.front().score;
  for (const auto& s : c.stages) {
    if (!s.kept_previous && !is_network(s)) r.score_after = s.score;
  }
  if (!c.refinement) r.T_refined = c.T_cam_lidar;
  if (!c.refinement) r.score_refined = r.score_after;
  r.kept_start = c.T_cam_lidar.matrix() == T_start.matrix();
  r.sigma_translation_m = c.sigma_translation_m;
  r.sigma_rotation_rad = c.sigma_rotation_rad;
}

nlohmann::ordered_json calibrate_result_json(const CalibrateRun& run) {
  ordered_json j = refine::refine_result_json(run.refine_run);
  j["refine"] = run.result.refinement.has_value();
  j["checkpoints"] = run.checkpoints;
  std::string joined;
  for (const auto& c : run.checkpoints) joined += (joined.empty() ? "" : ",") + c;
  j["network"] = {
      {"checkpoint", joined},
      {"shipped", run.network.shipped},
      {"sha256", run.network.shipped ? ordered_json(run.network.sha256) : ordered_json(nullptr)}};
  j["device"] = run.device;
  ordered_json stages = ordered_json::array();
  double network_s = 0.0, fusion_s = 0.0;
  for (const auto& s : run.result.stages) {
    stages.push_back(stage_json(s, run.refine_run.T_gt));
    if (s.name.rfind("network", 0) == 0) network_s += s.seconds;
    if (s.name.rfind("fusion", 0) == 0) fusion_s += s.seconds;
  }
  j["stages"] = stages;
  j["timings_s"]["network"] = network_s;
  j["timings_s"]["fusion"] = fusion_s;
  j["warnings"] = run.result.warnings;
  return j;
}

void write_calibrate_outputs(const std::filesystem::path& dir, const CalibrateRun& run) {
  std::string md = "# Calibration of T_cam_lidar\n\n";
  md += c10::str(run.checkpoints.size(), " network stage(s), refinement ",
                 run.result.refinement ? "on" : "off", "; start from the ",
                 run.refine_run.start_source,
                 ". A stage is taken only when it does not lower "
                 "the alignment score (docs/calibrate.md).\n\n");
  md += stage_table(run);
  for (const auto& w : run.result.warnings) md += "\n**Warning:** " + w + "\n";
  md += "\n";
  refine::write_refine_outputs(dir, run.refine_run, calibrate_result_json(run), md);
}

}  // namespace calibformer::calibrate
