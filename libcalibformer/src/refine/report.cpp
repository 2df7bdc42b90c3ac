#include "calibformer/refine/report.h"

#include <cmath>
#include <cstdio>

#include <c10/util/StringUtil.h>

#include "calibformer/core/file_util.h"
#include "calibformer/data/image_io.h"
#include "calibformer/data/json_rows.h"
#include "calibformer/data/velodyne_io.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/viz/overlay.h"

namespace calibformer::refine {
namespace fs = std::filesystem;
namespace {
using nlohmann::ordered_json;

constexpr double kRadToDeg = 180.0 / M_PI;

ordered_json pose_keys(const geometry::Pose& T) {
  ordered_json j;
  j["T_cam_lidar"] = data::json_rows(T.matrix());
  j["t_m"] = {T.translation().x(), T.translation().y(), T.translation().z()};
  const Eigen::Vector4d q = geometry::quaternion_from_rotation(T.linear());
  j["q_wxyz"] = {q[0], q[1], q[2], q[3]};
  const Eigen::Vector3d e = geometry::euler_from_rotation(T.linear()) * kRadToDeg;
  j["euler_deg"] = {{"rx", e.x()}, {"ry", e.y()}, {"rz", e.z()}};
  return j;
}

ordered_json score_json(const Score& s) {
  return {{"value", s.value}, {"edge_alignment", s.edge_alignment}, {"nid", s.nid}};
}

ordered_json errors_json(const geometry::Pose& T, const geometry::Pose& T_gt) {
  return data::error_summary_json(geometry::summarize_errors({geometry::pose_error(T, T_gt)}));
}

std::string fixed(double v, int digits) { return c10::str(std::round(v * std::pow(10, digits)) / std::pow(10, digits)); }

/// --deskew as given: auto, on or off.
std::string deskew_mode_name(const RefineRun& run) {
  if (!run.deskew) return "off";
  return run.keep_compensated ? "auto" : "on";
}

/// The elevation correction the scans were read with [deg] (one for all frames of a run).
double elevation_offset_deg(const RefineRun& run) {
  return run.sources.empty() ? 0.0 : run.sources.front().elevation_offset_rad * kRadToDeg;
}

/// The used frame shown in the report: the middle one.
const FrameSource* overlay_frame(const RefineRun& run) {
  const auto& frames = run.prepared.frames;
  if (frames.empty()) return nullptr;
  const std::string& name = frames[frames.size() / 2].name;
  for (const auto& s : run.sources) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

/// Writes overlay_<tag>.png of the frame for each pose; returns the file names.
std::vector<std::pair<std::string, std::string>> write_overlays(
    const fs::path& dir, const RefineRun& run) {
  std::vector<std::pair<std::string, std::string>> written;
  const FrameSource* frame = overlay_frame(run);
  if (frame == nullptr) return written;
  const cv::Mat rgb = data::read_image_rgb(frame->image);
  const auto scan = read_source_scan(*frame, frame->cloud);
  std::vector<std::pair<std::string, geometry::Pose>> poses = {
      {"start", run.result.T_start}, {"result", run.result.T_cam_lidar}};
  if (run.T_gt) poses.emplace_back("truth", *run.T_gt);
  for (const auto& [tag, T] : poses) {
    cv::Mat overlay = viz::draw_lidar_overlay(rgb, scan.data_ptr<float>(), scan.size(0),
                                              run.calib.K, T);
    viz::draw_label(overlay, c10::str(frame->name, ": ", tag));
    const std::string name = "overlay_" + tag + ".png";
    data::write_image_rgb(dir / name, overlay);
    written.emplace_back(tag, name);
  }
  return written;
}

std::string report_markdown(const RefineRun& run,
                            const std::vector<std::pair<std::string, std::string>>& overlays) {
  const RefineResult& r = run.result;
  std::string md = "# Refinement of T_cam_lidar\n\n";
  md += c10::str("Objective `", objective_name(run.solve.objective), "`, ",
                 run.prepared.frames.size(), " frames used, ", run.prepared.rejected.size(),
                 " rejected; start from the ", run.start_source, ".\n\n");
  if (run.solve.objective == Objective::kBoth && r.full_runs > 0 && !r.edge_search) {
    md += "No LiDAR edge sample was in view at the start, so the edge search did not run: the "
          "objective was NID, from the start alone.\n\n";
  }
  if (const double e = elevation_offset_deg(run); e != 0.0) {
    md += c10::str("Every LiDAR return's elevation was raised by ", e,
                   " deg before use (`--lidar-elevation-offset-deg`): the result holds for scans "
                   "corrected so.\n\n");
  }
  int64_t compensated = 0;
  for (const auto& m : run.prepared.motion) compensated += m.compensated;
  if (compensated > 0) {
    md += c10::str(compensated, " of ", run.prepared.motion.size(),
                   " scans were already motion-compensated (their range steps where the sweep "
                   "starts and ends, as de-skewing would make it) and were used as stored "
                   "(`--deskew auto`; `result.json` \"deskew\").\n\n");
  }
  md += "| | score | edge alignment | NID |\n|---|---|---|---|\n";
  md += c10::str("| start | ", fixed(r.score_before.value, 4), " | ",
                 fixed(r.score_before.edge_alignment, 4), " | ", fixed(r.score_before.nid, 4),
                 " |\n");
  md += c10::str("| refined | ", fixed(r.score_refined.value, 4), " | ",
                 fixed(r.score_refined.edge_alignment, 4), " | ", fixed(r.score_refined.nid, 4),
                 " |\n\n");
  md += r.kept_start ? "**The refined score is worse than the start's: the start is kept.**\n\n"
                     : "The refined estimate scores higher than the start and is the result.\n\n";
  const auto sigma = [](double v, double scale, int digits) {
    return std::isfinite(v) ? fixed(v * scale, digits) : std::string("-");
  };
  md += c10::str("1-sigma: ", sigma(r.sigma_translation_m.x(), 100, 2), " / ",
                 sigma(r.sigma_translation_m.y(), 100, 2), " / ",
                 sigma(r.sigma_translation_m.z(), 100, 2), " cm (x / y / z), ",
                 sigma(r.sigma_rotation_rad.x(), kRadToDeg, 3), " / ",
                 sigma(r.sigma_rotation_rad.y(), kRadToDeg, 3), " / ",
                 sigma(r.sigma_rotation_rad.z(), kRadToDeg, 3), " deg",
                 r.kept_start ? " (not known for the kept start)"
                 : !r.sigma_translation_m.allFinite() ? " (the translation was held, not estimated)"
                                                      : "",
                 ".\n\n");
  if (run.T_gt) {
    const auto before = geometry::pose_error(r.T_start, *run.T_gt);
    const auto after = geometry::pose_error(r.T_cam_lidar, *run.T_gt);
    md += "| errors against the truth | translation [cm] | rotation [deg] |\n|---|---|---|\n";
    md += c10::str("| start | ", fixed(before.translation_l2_cm, 2), " | ",
                   fixed(before.geodesic_deg, 3), " |\n");
    md += c10::str("| result | ", fixed(after.translation_l2_cm, 2), " | ",
                   fixed(after.geodesic_deg, 3), " |\n\n");
  }
  md += "| stage | edge width [px] | iterations | time [s] | edge samples | NID points |\n";
  md += "|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < r.stages.size(); ++i) {
    const auto& s = r.stages[i];
    md += c10::str("| ", i + 1, " | ", s.edge_width_px, " | ", s.iterations, " | ",
                   fixed(s.seconds, 2), " | ", s.edge_samples, " | ", s.nid_points, " |\n");
  }
  if (!run.prepared.rejected.empty()) {
    md += "\nRejected frames:\n\n";
    for (const auto& f : run.prepared.rejected) md += "- " + f.name + ": " + f.reason + "\n";
  }
  md += "\n";
  for (const auto& [tag, file] : overlays) md += c10::str("![", tag, "](", file, ")\n\n");
  return md;
}

}  // namespace

std::string output_calib_format(const data::KittiCalib& calib) {
  return calib.format == data::CalibFormat::kObject ? "object" : "odometry";
}

ordered_json refine_result_json(const RefineRun& run) {
  const RefineResult& r = run.result;
  ordered_json j = pose_keys(r.T_cam_lidar);
  j["sigma_cm"] = {{"x", r.sigma_translation_m.x() * 100},
                   {"y", r.sigma_translation_m.y() * 100},
                   {"z", r.sigma_translation_m.z() * 100}};
  j["sigma_deg"] = {{"roll", r.sigma_rotation_rad.x() * kRadToDeg},
                    {"pitch", r.sigma_rotation_rad.y() * kRadToDeg},
                    {"yaw", r.sigma_rotation_rad.z() * kRadToDeg}};
  j["score_before"] = r.score_before.value;
  j["score_after"] = r.score_after.value;
  j["kept_start"] = r.kept_start;
  j["scores"] = {{"start", score_json(r.score_before)},
                 {"refined", score_json(r.score_refined)}};
  j["objective"] = objective_name(run.solve.objective);
  j["translation_refined"] = run.solve.estimate_translation;
  j["at_bound"] = r.at_bound;
  j["bounds"] = {{"t_cm", run.solve.bound_translation_m * 100},
                 {"r_deg", run.solve.bound_rotation_rad * kRadToDeg}};
  j["start"] = pose_keys(r.T_start);
  j["start_source"] = run.start_source;
  if (run.perturbation) {
    j["perturbation"] = {{"t_cm", run.perturbation->t_cm},
                         {"r_deg", run.perturbation->r_deg},
                         {"seed", run.perturbation->seed}};
  }
  ordered_json used = ordered_json::array(), rejected = ordered_json::array();
  for (const auto& f : run.prepared.frames) used.push_back(f.name);
  for (const auto& f : run.prepared.rejected) {
    rejected.push_back({{"frame", f.name}, {"reason", f.reason}});
  }
  j["frames_used"] = used;
  j["frames_rejected"] = rejected;
  ordered_json motion = ordered_json::array();
  auto metres = [](double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); };
  for (const auto& m : run.prepared.motion) {
    motion.push_back({{"frame", m.name}, {"deskewed", m.deskewed},
                      {"already_compensated", m.compensated}, {"speed_m_s", m.speed_m_s},
                      {"yaw_rate_deg_s", m.yaw_rate_deg_s}, {"icp_rms_m", m.icp_rms_m},
                      {"seam_step_m", metres(m.seam_step_m)},
                      {"deskew_step_m", metres(m.deskew_step_m)}, {"note", m.note}});
  }
  j["deskew"] = {{"mode", deskew_mode_name(run)}, {"enabled", run.deskew}, {"frames", motion}};
  j["lidar_elevation_offset_deg"] = elevation_offset_deg(run);
  ordered_json stages = ordered_json::array();
  for (const auto& s : r.stages) {
    stages.push_back({{"edge_width_px", s.edge_width_px}, {"iterations", s.iterations},
                      {"seconds", s.seconds}, {"cost_start", s.cost_start},
                      {"cost_end", s.cost_end}, {"edge_samples", s.edge_samples},
                      {"nid_points", s.nid_points}});
  }
  j["refine_stages"] = stages;
  j["edge_search"] = r.edge_search;
  j["restarts"] = r.restarts;
  j["full_runs"] = r.full_runs;
  j["rounds"] = r.rounds;
  j["iterations"] = [&] {
    int n = 0;
    for (const auto& s : r.stages) n += s.iterations;
    return n;
  }();
  j["timings_s"] = {{"features", run.prepared.features_s},
                    {"motion", run.prepared.motion_s},
                    {"prepare_wall", run.prepare_s},
                    {"edge_search", r.search_seconds},
                    {"refine", r.full_seconds},
                    {"total", run.total_s}};
  j["peak_rss_mb"] = core::peak_rss_mb();
  if (run.T_gt) {
    j["errors_before"] = errors_json(r.T_start, *run.T_gt);
    j["errors_after"] = errors_json(r.T_cam_lidar, *run.T_gt);
  }
  return j;
}

void write_refine_outputs(const fs::path& dir, const RefineRun& run, const ordered_json& result,
                          const std::string& preamble) {
  const auto overlays = write_overlays(dir, run);
  std::string md = report_markdown(run, overlays);
  if (!preamble.empty()) md = preamble + "#" + md;  // the refinement becomes a section
  core::write_file_atomic(dir / "report.md", md);
  core::write_file_atomic(dir / "result.json", result.dump(2) + "\n");
  data::write_calib(dir / "calib.txt", data::with_extrinsic(run.calib, run.result.T_cam_lidar),
                    output_calib_format(run.calib));
}

}  // namespace calibformer::refine
