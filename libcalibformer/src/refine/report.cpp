#include "calibformer/refine/report.h"

#include <cmath>
#include <cstdio>

#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/json_rows.h"
#include "calibformer/io/rig.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/viz/overlay.h"

namespace calibformer::refine {
namespace fs = std::filesystem;
namespace {
using nlohmann::ordered_json;

ordered_json pose_keys(const geometry::Pose& T) {
  ordered_json j;
  j["T_cam_lidar"] = io::json_rows(T.matrix());
  j["t_m"] = {T.translation().x(), T.translation().y(), T.translation().z()};
  const Eigen::Vector4d q = geometry::quaternion_from_rotation(T.linear());
  j["q_wxyz"] = {q[0], q[1], q[2], q[3]};
  const Eigen::Vector3d e = geometry::euler_from_rotation(T.linear()) * kRadToDeg;
  j["euler_deg"] = {{"rx", e.x()}, {"ry", e.y()}, {"rz", e.z()}};
  return j;
}

/// The frames' camera: lens model, image size, K and the model's coefficients.
ordered_json camera_json(const camera::Camera& c) {
  return {{"model", camera::to_string(c.model())},
          {"width", c.width()},
          {"height", c.height()},
          {"K", {{c.fx(), c.skew(), c.cx()}, {0.0, c.fy(), c.cy()}, {0.0, 0.0, 1.0}}},
          {"coeffs", c.coeffs()}};
}

ordered_json score_json(const Score& s) {
  return {{"value", s.value}, {"edge_alignment", s.edge_alignment}, {"nid", s.nid}};
}

ordered_json errors_json(const geometry::Pose& T, const geometry::Pose& T_gt) {
  return io::error_summary_json(geometry::summarize_errors({geometry::pose_error(T, T_gt)}));
}

std::string fixed(double v, int digits) {
  return str(std::round(v * std::pow(10, digits)) / std::pow(10, digits));
}

/// The report's score table and which estimate is the result.
std::string scores_and_outcome(const RefineResult& r) {
  std::string md = "| | score | edge alignment | NID |\n|---|---|---|---|\n";
  md += str("| start | ", fixed(r.score_before.value, 4), " | ",
            fixed(r.score_before.edge_alignment, 4), " | ", fixed(r.score_before.nid, 4), " |\n");
  md +=
      str("| refined | ", fixed(r.score_refined.value, 4), " | ",
          fixed(r.score_refined.edge_alignment, 4), " | ", fixed(r.score_refined.nid, 4), " |\n\n");
  md += r.kept_start ? "**The refined score is worse than the start's: the start is kept.**\n\n"
        : !r.determinacy.determined
            ? str("**The frames do not determine the pose: the start is kept.** ",
                  r.determinacy.reason, " (`result.json` \"determinacy\").\n\n")
            : "The refined estimate scores higher than the start and is the result.\n\n";
  return md;
}

/// The report's 1-sigma line, saying why a part is not known.
std::string sigma_line(const RefineResult& r) {
  const auto sigma = [](double v, double scale, int digits) {
    return std::isfinite(v) ? fixed(v * scale, digits) : std::string("-");
  };
  const Uncertainty& u = r.uncertainty;
  const std::string per_cm = fixed(u.held_translation_rad_per_m * kRadToDeg / 100.0, 3);
  const std::string note =
      r.kept_start || !r.determinacy.determined ? " (not known for the kept start)"
      : r.sigma_translation_m.allFinite()       ? ""
      : u.held_translation_sigma_m > 0.0
          ? str(" (the translation was held, not estimated: the rotation's sigma allows for a "
                "start translation of ",
                fixed(u.held_translation_sigma_m * 100.0, 1),
                " cm 1-sigma per axis, each cm of it turning the rotation by up to ", per_cm,
                " deg)")
          : str(" (the translation was held, not estimated: each cm of its error turns the "
                "rotation by up to ",
                per_cm, " deg more)");
  return str("1-sigma: ", sigma(r.sigma_translation_m.x(), 100, 2), " / ",
             sigma(r.sigma_translation_m.y(), 100, 2), " / ",
             sigma(r.sigma_translation_m.z(), 100, 2), " cm (x / y / z), ",
             sigma(r.sigma_rotation_rad.x(), kRadToDeg, 3), " / ",
             sigma(r.sigma_rotation_rad.y(), kRadToDeg, 3), " / ",
             sigma(r.sigma_rotation_rad.z(), kRadToDeg, 3), " deg", note, ".\n\n");
}

/// --deskew as given: auto, on or off.
std::string deskew_mode_name(const RefineRun& run) {
  if (!run.prepare.deskew) return "off";
  return run.prepare.keep_compensated ? "auto" : "on";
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
std::vector<std::pair<std::string, std::string>> write_overlays(const fs::path& dir,
                                                                const RefineRun& run) {
  std::vector<std::pair<std::string, std::string>> written;
  const FrameSource* frame = overlay_frame(run);
  if (frame == nullptr) return written;
  const cv::Mat rgb = io::read_image_rgb(frame->image);
  const auto scan = read_source_scan(*frame, frame->cloud);
  std::vector<std::pair<std::string, geometry::Pose>> poses = {{"start", run.result.T_start},
                                                               {"result", run.result.T_cam_lidar}};
  if (run.T_gt) poses.emplace_back("truth", *run.T_gt);
  for (const auto& [tag, T] : poses) {
    cv::Mat overlay = viz::draw_lidar_overlay(rgb, scan.data(), scan.size(), run.camera, T);
    viz::draw_label(overlay, str(frame->name, ": ", tag));
    const std::string name = "overlay_" + tag + ".png";
    io::write_image_rgb(dir / name, overlay);
    written.emplace_back(tag, name);
  }
  return written;
}

std::string report_markdown(const RefineRun& run,
                            const std::vector<std::pair<std::string, std::string>>& overlays) {
  const RefineResult& r = run.result;
  std::string md = "# Refinement of T_cam_lidar\n\n";
  md += str("Objective `", objective_name(run.solve.objective), "`, ", run.prepared.frames.size(),
            " frames used, ", run.prepared.rejected.size(), " rejected; start from the ",
            run.start_source, ".\n\n");
  if (run.solve.objective == Objective::kBoth && r.full_runs > 0 && !r.edge_search) {
    md +=
        "No LiDAR edge sample was in view at the start, so the edge search did not run: the "
        "objective was NID, from the start alone.\n\n";
  }
  if (const double e = elevation_offset_deg(run); e != 0.0) {
    md += str("Every LiDAR return's elevation was raised by ", e,
              " deg before use (`--lidar-elevation-offset-deg`): the result holds for scans "
              "corrected so.\n\n");
  }
  int64_t compensated = 0;
  for (const auto& m : run.prepared.motion) compensated += m.compensated;
  if (compensated > 0) {
    md += str(compensated, " of ", run.prepared.motion.size(),
              " scans were already motion-compensated (their range steps where the sweep "
              "starts and ends, as de-skewing would make it) and were used as stored "
              "(`--deskew auto`; `result.json` \"deskew\").\n\n");
  }
  md += scores_and_outcome(r);
  md += sigma_line(r);
  if (run.T_gt) {
    const auto before = geometry::pose_error(r.T_start, *run.T_gt);
    const auto after = geometry::pose_error(r.T_cam_lidar, *run.T_gt);
    md += "| errors against the truth | translation [cm] | rotation [deg] |\n|---|---|---|\n";
    md += str("| start | ", fixed(before.translation_l2_cm, 2), " | ",
              fixed(before.geodesic_deg, 3), " |\n");
    md += str("| result | ", fixed(after.translation_l2_cm, 2), " | ", fixed(after.geodesic_deg, 3),
              " |\n\n");
  }
  md += "| stage | edge width [px] | iterations | time [s] | edge samples | NID points |\n";
  md += "|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < r.stages.size(); ++i) {
    const auto& s = r.stages[i];
    md += str("| ", i + 1, " | ", s.edge_width_px, " | ", s.iterations, " | ", fixed(s.seconds, 2),
              " | ", s.edge_samples, " | ", s.nid_points, " |\n");
  }
  if (r.failed_solves > 0) {
    md += str("\n**", r.failed_solves, " of ", r.solves,
              " solver runs failed** and were not taken "
              "(their stages end where they began): ",
              r.solve_failure, "\n");
  }
  if (!run.prepared.rejected.empty()) {
    md += "\nRejected frames:\n\n";
    for (const auto& f : run.prepared.rejected) md += "- " + f.name + ": " + f.reason + "\n";
  }
  md += "\n";
  for (const auto& [tag, file] : overlays) md += str("![", tag, "](", file, ")\n\n");
  return md;
}

ordered_json determinacy_json(const RefineResult& r) {
  const Determinacy& d = r.determinacy;
  ordered_json j = {{"tested", d.tested}, {"determined", d.determined}, {"reason", d.reason}};
  if (!d.tested) return j;
  j["edge_samples"] = d.edge_samples;
  j["prominence"] = d.prominence;
  j["relative_height"] = d.relative_height;
  j["probe_median"] = d.probe_median;
  j["probe_spread"] = d.probe_spread;
  if (std::isfinite(d.correction_sigma)) j["correction_sigma"] = d.correction_sigma;
  if (std::isfinite(d.rival_score)) {
    j["rival"] = {{"score", d.rival_score},
                  {"distance_cm", d.rival_distance_m * 100.0},
                  {"distance_deg", d.rival_distance_deg}};
  }
  j["seconds"] = r.determinacy_seconds;
  return j;
}

/// The estimates behind the 1-sigma (uncertainty.h).
ordered_json uncertainty_json(const RefineResult& r) {
  const Uncertainty& u = r.uncertainty;
  ordered_json j = {{"method", u.jackknife ? "jackknife and floor" : "covariance and floor"},
                    {"covariance_cm", axes_cm(u.covariance_translation_m)},
                    {"covariance_deg", axes_deg(u.covariance_rotation_rad)}};
  if (u.jackknife) {
    j["jackknife_cm"] = axes_cm(u.jackknife_translation_m);
    j["jackknife_deg"] = axes_deg(u.jackknife_rotation_rad);
    j["groups"] = u.groups;
    j["grouping"] = grouping_name(u.grouping);
  }
  j["floor_cm"] = u.floor_translation_m * 100.0;
  j["floor_deg"] = u.floor_rotation_rad * kRadToDeg;
  j["edge_range_m"] = u.edge_range_m;
  j["translation_range_m"] = u.translation_range_m;
  if (u.held_translation_rad_per_m > 0.0) {
    j["held_translation_deg_per_cm"] = u.held_translation_rad_per_m * kRadToDeg / 100.0;
  }
  if (u.held_translation_sigma_m > 0.0) {
    j["held_translation_sigma_cm"] = u.held_translation_sigma_m * 100.0;
    j["held_translation_deg"] = axes_deg(u.held_translation_rotation_rad);
  }
  j["seconds"] = u.seconds;
  return j;
}

/// The frames used and rejected, and what the de-skewing did to each.
void add_frame_keys(const RefineRun& run, ordered_json* out) {
  ordered_json& j = *out;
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
    motion.push_back({{"frame", m.name},
                      {"deskewed", m.deskewed},
                      {"already_compensated", m.compensated},
                      {"speed_m_s", m.speed_m_s},
                      {"yaw_rate_deg_s", m.yaw_rate_deg_s},
                      {"icp_rms_m", m.icp_rms_m},
                      {"seam_step_m", metres(m.seam_step_m)},
                      {"deskew_step_m", metres(m.deskew_step_m)},
                      {"note", m.note}});
  }
  j["deskew"] = {
      {"mode", deskew_mode_name(run)}, {"enabled", run.prepare.deskew}, {"frames", motion}};
  j["lidar_elevation_offset_deg"] = elevation_offset_deg(run);
}

/// The errors against the truth, where it is known.
void add_truth_keys(const RefineRun& run, ordered_json* out) {
  if (!run.T_gt) return;
  const RefineResult& r = run.result;
  ordered_json& j = *out;
  j["errors_before"] = errors_json(r.T_start, *run.T_gt);
  j["errors_after"] = errors_json(r.T_cam_lidar, *run.T_gt);
  // The optimiser's estimate where the result is not it (a kept start, an undetermined pose).
  if (!r.T_refined.isApprox(r.T_cam_lidar, 0.0)) {
    j["errors_refined"] = errors_json(r.T_refined, *run.T_gt);
  }
}

/// How the solve went: its stages, solver counts, search, and timings.
void add_solver_keys(const RefineRun& run, ordered_json* out) {
  const RefineResult& r = run.result;
  ordered_json& j = *out;
  ordered_json stages = ordered_json::array();
  int iterations = 0;
  for (const auto& s : r.stages) {
    stages.push_back({{"edge_width_px", s.edge_width_px},
                      {"iterations", s.iterations},
                      {"seconds", s.seconds},
                      {"cost_start", s.cost_start},
                      {"cost_end", s.cost_end},
                      {"edge_samples", s.edge_samples},
                      {"nid_points", s.nid_points},
                      {"termination", s.termination},
                      {"usable", s.usable}});
    iterations += s.iterations;
  }
  j["refine_stages"] = stages;
  j["solver"] = {{"solves", r.solves},
                 {"failed", r.failed_solves},
                 {"first_failure",
                  r.solve_failure.empty() ? ordered_json(nullptr) : ordered_json(r.solve_failure)}};
  j["edge_search"] = r.edge_search;
  j["restarts"] = r.restarts;
  j["full_runs"] = r.full_runs;
  j["rounds"] = r.rounds;
  j["iterations"] = iterations;
  j["timings_s"] = {{"features", run.prepared.features_s},
                    {"motion", run.prepared.motion_s},
                    {"prepare_wall", run.prepare_s},
                    {"edge_search", r.search_seconds},
                    {"refine", r.full_seconds},
                    {"total", run.total_s}};
}
}  // namespace

ordered_json axes_cm(const Eigen::Vector3d& t_m) {
  return {{"x", t_m.x() * 100}, {"y", t_m.y() * 100}, {"z", t_m.z() * 100}};
}

ordered_json axes_deg(const Eigen::Vector3d& r_rad) {
  return {{"roll", r_rad.x() * kRadToDeg},
          {"pitch", r_rad.y() * kRadToDeg},
          {"yaw", r_rad.z() * kRadToDeg}};
}

const char* outcome_note(const RefineResult& r) {
  if (r.kept_start) return " (worse: the start is kept)";
  if (!r.determinacy.determined) return " (not determined: the start is kept)";
  return "";
}

std::string output_calib_format(const io::KittiCalib& calib) {
  return calib.format == io::CalibFormat::kObject ? "object" : "odometry";
}

ordered_json refine_result_json(const RefineRun& run) {
  const RefineResult& r = run.result;
  ordered_json j = pose_keys(r.T_cam_lidar);
  j["sigma_cm"] = axes_cm(r.sigma_translation_m);
  j["sigma_deg"] = axes_deg(r.sigma_rotation_rad);
  j["uncertainty"] = uncertainty_json(r);
  j["score_before"] = r.score_before.value;
  j["score_after"] = r.score_after.value;
  j["kept_start"] = r.kept_start;
  j["determined"] = r.determinacy.determined;
  j["determinacy"] = determinacy_json(r);
  j["scores"] = {{"start", score_json(r.score_before)}, {"refined", score_json(r.score_refined)}};
  j["objective"] = objective_name(run.solve.objective);
  j["translation_refined"] = run.solve.estimate_translation;
  j["at_bound"] = r.at_bound;
  j["bounds"] = {{"t_cm", run.solve.bound_translation_m * 100},
                 {"r_deg", run.solve.bound_rotation_rad * kRadToDeg}};
  j["start"] = pose_keys(r.T_start);
  j["start_source"] = run.start_source;
  j["camera"] = camera_json(run.camera);
  if (!run.pairing.empty()) {
    j["pairing"] = {{"method", run.pairing}, {"largest_gap_ms", run.largest_pair_gap_ms}};
  }
  if (run.perturbation) {
    j["perturbation"] = {{"t_cm", run.perturbation->t_cm},
                         {"r_deg", run.perturbation->r_deg},
                         {"seed", run.perturbation->seed}};
  }
  add_frame_keys(run, &j);
  add_solver_keys(run, &j);
  j["peak_rss_mb"] = core::peak_rss_mb();
  add_truth_keys(run, &j);
  return j;
}

io::Rig result_rig(const RefineRun& run, const geometry::Pose& T_cam_lidar) {
  io::Rig rig;
  io::RigCamera cam;
  cam.name = run.camera_file && !run.camera_file->name.empty() ? run.camera_file->name : "cam0";
  if (!run.sources.empty()) cam.images = fs::absolute(run.sources.front().image).parent_path();
  cam.calib.camera = run.camera;
  cam.calib.T_cam_lidar = T_cam_lidar;
  cam.calib.format = io::CameraCalibFormat::kRig;
  cam.calib.name = cam.name;
  rig.cameras.push_back(cam);
  if (!run.sources.empty()) {
    const FrameSource& s = run.sources.front();
    rig.lidar.scans = fs::absolute(s.cloud).parent_path();
    rig.lidar.format = io::to_string(s.cloud_format);
    rig.lidar.elevation_offset_rad = s.elevation_offset_rad;
  }
  return rig;
}

std::vector<std::string> write_result_calibrations(const fs::path& dir,
                                                   const RefineRun& run,
                                                   const geometry::Pose& T_cam_lidar) {
  std::vector<std::string> written;
  const auto format = run.camera_file ? run.camera_file->format : io::CameraCalibFormat::kRig;
  if (run.camera_file && format == io::CameraCalibFormat::kRig) {
    // a camera given inline in a rig.yaml: rig.yaml alone holds it
  } else if (run.camera_file && format != io::CameraCalibFormat::kKitti360Perspective) {
    io::CameraCalib out = *run.camera_file;
    out.T_cam_lidar = T_cam_lidar;
    const std::string name = run.calib_file.filename().string();
    io::write_camera_calib(dir / name, out);
    written.push_back(name);
  } else {
    io::write_calib(dir / "calib.txt", io::with_extrinsic(run.calib, T_cam_lidar),
                    output_calib_format(run.calib));
    written.push_back("calib.txt");
  }
  io::write_rig(dir / "rig.yaml", result_rig(run, T_cam_lidar));
  written.push_back("rig.yaml");
  return written;
}

void write_refine_outputs(const fs::path& dir,
                          const RefineRun& run,
                          const ordered_json& result,
                          const std::string& preamble) {
  const auto overlays = write_overlays(dir, run);
  std::string md = report_markdown(run, overlays);
  if (!preamble.empty()) md = preamble + "#" + md;  // the refinement becomes a section
  core::write_file_atomic(dir / "report.md", md);
  core::write_file_atomic(dir / "result.json", result.dump(2) + "\n");
  write_result_calibrations(dir, run, run.result.T_cam_lidar);
}

}  // namespace calibformer::refine
