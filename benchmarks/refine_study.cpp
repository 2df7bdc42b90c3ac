// The targets of the geometric refinement (docs/refine.md, docs/experiments/refine_targets.md).
//
//   refine_study synthetic ROOT [DRIVES=20] [OUT=refine_study]   synthetic drives (seeded trials)
//   refine_study kitti360 SEQUENCE [OUT]                         the real KITTI-360 sequence
//                                            (REFINE_QUICK=N: only N 20-frame trials)
//   refine_study object FRAME_DIR...                             KITTI object frames, one at a time
//   refine_study basin-plot OUT.png NAME=CSV...                  the basin curves in one plot
//   refine_study edge-pitch SEQUENCE [deskew]                    the turn about camera x / y
//                                            each kind of edge sample prefers at the truth
//   refine_study ground-cone SCAN...                             the ground's fall-off with
//                                            distance along the path (LiDAR elevation check)
//   refine_study seam-step SCAN...                               the ground's range step where
//                                            a sweep starts and ends (motion during a sweep)
//   refine_study features-timing SEQUENCE                        the features' cost per frame
//                                            on one thread, and part by part
//   refine_study compensate SEQUENCE OUT                         a copy with motion-compensated
//                                            scans (as KITTI's odometry benchmark ships them)
//
// A trial gives one drive one fixed deviation (per-axis uniform, LCCNet's sampling) and refines
// all its frames together. Mean is the paper-format Mean (mean of the per-axis absolute
// errors) over trials; success is an L2 translation error under 2 cm and a geodesic angle under
// 0.1 deg. Every table also gives the start's figures, measured in the same run, as reference.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibformer/core/str.h"
#include "calibformer/core/threads.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/keyed_rng.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/motion.h"
#include "calibformer/refine/scan.h"
#include "calibformer/refine/update.h"
#include "calibformer/viz/plot.h"

using namespace calibformer;
namespace fs = std::filesystem;

namespace {

constexpr double kDegToRad = M_PI / 180.0;
using Clock = std::chrono::steady_clock;
using core::median;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Range {
  double t_cm, r_deg;
};

struct Drive {
  std::string name;
  io::KittiCalib calib;
  std::vector<refine::RefineFrame> frames;
  std::vector<refine::FrameSource> sources;  ///< the source of each of `frames`
  refine::ImageFeatureOptions image;  ///< the options the frames' features were computed with
  double features_s = 0.0, motion_s = 0.0;
};

/// Study knobs: REFINE_SET="widths=24/12/6/3,neighbours=2,reflectance=0.35,nid_weight=1,frames=0:7"
/// overrides option defaults (the experiments in docs/experiments/ name the settings they ran).
std::string knob(const std::string& key) {
  const char* set = std::getenv("REFINE_SET");
  if (set == nullptr) return "";
  const std::string text = set;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t end = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, end - pos);
    const size_t eq = item.find('=');
    if (eq != std::string::npos && item.substr(0, eq) == key) return item.substr(eq + 1);
    pos = end + 1;
  }
  return "";
}

/// Knob elevation_deg: the scans' elevation correction (--lidar-elevation-offset-deg).
void apply_elevation_knob(std::vector<refine::FrameSource>* sources) {
  if (const auto v = knob("elevation_deg"); !v.empty()) {
    for (auto& s : *sources) s.elevation_offset_rad = std::atof(v.c_str()) * M_PI / 180.0;
  }
}

void apply_knobs(refine::PrepareOptions* p) {
  if (const auto w = knob("widths"); !w.empty()) {
    p->image.edge_widths_px.clear();
    size_t pos = 0;
    while (pos < w.size()) {
      const size_t end = std::min(w.find('/', pos), w.size());
      p->image.edge_widths_px.push_back(std::atof(w.substr(pos, end - pos).c_str()));
      pos = end + 1;
    }
  }
  if (const auto v = knob("neighbours"); !v.empty()) p->lidar.min_neighbours = std::atoi(v.c_str());
  if (const auto v = knob("reflectance"); !v.empty()) p->lidar.reflectance_contrast = std::atof(v.c_str());
  if (const auto v = knob("local_order"); !v.empty()) p->lidar.require_local_order = std::atoi(v.c_str()) != 0;
  if (const auto v = knob("min_jump"); !v.empty()) p->lidar.min_jump_m = std::atof(v.c_str());
  if (const auto v = knob("grey_blur"); !v.empty()) p->image.grey_blur_ratio = std::atof(v.c_str());
  if (const auto v = knob("smoothing"); !v.empty()) p->image.field_smoothing_px = std::atof(v.c_str());
  if (const auto v = knob("pre_blur"); !v.empty()) p->image.pre_blur_sigma_px = std::atof(v.c_str());
  if (const auto v = knob("percentile"); !v.empty()) p->image.edge_percentile = std::atof(v.c_str());
  // deskew_scale: scales every return's de-skewing displacement (through the sweep period).
  if (const auto v = knob("deskew_scale"); !v.empty()) p->timing.period_s *= std::atof(v.c_str());
  if (const auto v = knob("rotation"); !v.empty()) p->timing.rotation = std::atoi(v.c_str());
}

/// Knob top_weight: scales the tops of objects' edge samples.
void apply_edge_weight_knobs(std::vector<refine::RefineFrame>* frames) {
  const auto top = knob("top_weight");
  if (top.empty()) return;
  const auto scale = static_cast<float>(std::atof(top.c_str()));
  for (auto& f : *frames) {
    for (auto& e : f.lidar.edges) {
      if (e.orientation == refine::EdgeOrientation::kHorizontal && !e.reflectance &&
          !e.near_is_first) {
        e.weight *= scale;
      }
    }
  }
}

Drive load_drive(const fs::path& sequence, bool deskew, int64_t max_frames) {
  Drive d;
  d.name = sequence.string();
  d.calib = io::read_kitti_calib(sequence / "calib.txt");
  std::vector<refine::RejectedFrame> rejected;
  refine::SequenceSelection selection;
  selection.max_frames = max_frames;
  if (const auto v = knob("frames"); !v.empty()) selection.range = refine::parse_frame_range(v);
  if (const auto v = knob("max_frames"); !v.empty()) selection.max_frames = std::atoi(v.c_str());
  auto sources = refine::list_sequence_frames(sequence, selection, 0.1, &rejected);
  apply_elevation_knob(&sources);
  refine::PrepareOptions prepare;
  prepare.deskew = deskew;
  prepare.threads = 2;
  apply_knobs(&prepare);
  auto prepared = refine::prepare_frames(sources, refine::pinhole_for_sources(d.calib.K, sources), d.calib.T_cam_lidar, prepare);
  d.sources = refine::used_sources(sources, prepared);
  d.frames = std::move(prepared.frames);
  apply_edge_weight_knobs(&d.frames);
  d.image = prepare.image;
  d.features_s = prepared.features_s;
  d.motion_s = prepared.motion_s;
  return d;
}

/// Knob assumed_speed: de-skews `scan` for a forward speed [m/s] (the default time model).
void deskew_forward(double speed_m_s, refine::Scan* scan) {
  refine::Vector6d velocity = refine::Vector6d::Zero();
  velocity[0] = speed_m_s;
  refine::deskew_scan(*scan, velocity, refine::ScanTiming{});
}

Drive single_frame(const fs::path& image, const fs::path& cloud, const fs::path& calib) {
  Drive d;
  d.name = cloud.stem().string();
  d.calib = io::read_kitti_calib(calib);
  refine::PrepareOptions prepare;
  prepare.deskew = false;
  apply_knobs(&prepare);
  std::vector<refine::FrameSource> sources = {{d.name, image, cloud, {}, 0.0}};
  apply_elevation_knob(&sources);
  if (const auto v = knob("assumed_speed"); !v.empty()) {
    // Knob assumed_speed (m/s, LiDAR x): de-skews the single scan for that forward speed
    // (the default time model), written to a temporary scan that the frame then reads.
    const auto rows = refine::read_source_scan(sources[0], cloud);
    refine::Scan scan = refine::make_scan(rows.data(), rows.size(), 0.0);
    deskew_forward(std::atof(v.c_str()), &scan);
    const fs::path out = fs::temp_directory_path() / ("refine_study_skew_" + d.name + ".bin");
    refine::write_scan(out, scan);
    sources[0].cloud = out;
    sources[0].elevation_offset_rad = 0.0;  // already applied by read_source_scan
  }
  auto prepared = refine::prepare_frames(sources, refine::pinhole_for_sources(d.calib.K, sources), d.calib.T_cam_lidar, prepare);
  d.sources = refine::used_sources(sources, prepared);
  d.frames = std::move(prepared.frames);
  apply_edge_weight_knobs(&d.frames);
  d.image = prepare.image;
  d.features_s = prepared.features_s;
  return d;
}

struct Trial {
  geometry::PoseError start, result;
  bool kept = false;
  double seconds = 0.0;
};

Trial run_trial(const std::vector<refine::RefineFrame>& frames, const geometry::Pose& T_gt,
                const geometry::Pose& dT, refine::SolveOptions options) {
  Trial t;
  // As the command's --translation auto: rotation only below three frames.
  options.estimate_translation = frames.size() >= refine::kMinFramesForTranslation;
  const geometry::Pose T_start = dT * T_gt;
  const auto start = Clock::now();
  const auto r = refine::refine_extrinsic(frames, T_start, options, refine::VisibilityOptions{});
  t.seconds = since(start);
  t.start = geometry::pose_error(T_start, T_gt);
  t.result = geometry::pose_error(r.T_cam_lidar, T_gt);
  t.kept = r.kept_start;
  if (std::getenv("REFINE_VERBOSE")) {
    // Signed residual E = T_est * T_gt^-1: translation [cm] and Euler angles [deg].
    const geometry::Pose E = r.T_cam_lidar * T_gt.inverse();
    const Eigen::Vector3d e = geometry::euler_from_rotation(E.linear()) * (180.0 / M_PI);
    std::printf("    signed: t %+.2f %+.2f %+.2f cm, r %+.3f %+.3f %+.3f deg\n",
                100 * E.translation().x(), 100 * E.translation().y(), 100 * E.translation().z(),
                e.x(), e.y(), e.z());
    std::printf("    trial: %zu frames, start %.2f cm %.3f deg -> %.2f cm %.3f deg (x %.2f y %.2f z %.2f, "
                "%.3f %.3f %.3f deg) score %.4f -> %.4f\n", frames.size(), t.start.translation_l2_cm,
                t.start.geodesic_deg, t.result.translation_l2_cm, t.result.geodesic_deg,
                t.result.translation_cm.x(), t.result.translation_cm.y(), t.result.translation_cm.z(),
                t.result.rotation_deg.x(), t.result.rotation_deg.y(), t.result.rotation_deg.z(),
                r.score_before.value, r.score_refined.value);
  }
  return t;
}

geometry::Pose deviation(const Range& range, uint64_t seed, uint64_t drive, uint64_t trial) {
  geometry::PerturbationRange p;
  p.max_translation_m = range.t_cm / 100.0;
  p.max_rotation_rad = range.r_deg * kDegToRad;
  return geometry::sample_perturbation(p, seed, drive, trial);
}

/// A move of exactly t_m and r_rad in random directions (score validity).
geometry::Pose random_move(double t_m, double r_rad, uint64_t seed, uint64_t k) {
  core::KeyedRng rng(seed, {k});
  const Eigen::Vector3d a(rng.normal(), rng.normal(), rng.normal());
  const Eigen::Vector3d b(rng.normal(), rng.normal(), rng.normal());
  refine::Vector6d xi;
  xi.head<3>() = a.normalized() * t_m;
  xi.tail<3>() = b.normalized() * r_rad;
  return refine::apply_update(xi, geometry::Pose::Identity());
}

struct Summary {
  double mean_cm = 0, mean_deg = 0, success = 0, median_cm = 0, median_deg = 0, spread_cm = 0,
         spread_deg = 0, start_mean_cm = 0, start_mean_deg = 0, seconds = 0;
  int kept = 0;
  size_t trials = 0;
};

double stddev(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

Summary summarize(const std::vector<Trial>& trials) {
  Summary s;
  s.trials = trials.size();
  std::vector<geometry::PoseError> start, result;
  std::vector<double> l2, geo;
  for (const auto& t : trials) {
    start.push_back(t.start);
    result.push_back(t.result);
    l2.push_back(t.result.translation_l2_cm);
    geo.push_back(t.result.geodesic_deg);
    s.kept += t.kept;
    s.seconds += t.seconds / static_cast<double>(trials.size());
  }
  const auto r = geometry::summarize_errors(result), b = geometry::summarize_errors(start);
  s.mean_cm = r.translation_mean_cm;
  s.mean_deg = r.rotation_mean_deg;
  s.start_mean_cm = b.translation_mean_cm;
  s.start_mean_deg = b.rotation_mean_deg;
  s.success = geometry::success_rate(result, 2.0, 0.1);
  s.median_cm = median(l2);
  s.median_deg = median(geo);
  s.spread_cm = stddev(l2);
  s.spread_deg = stddev(geo);
  return s;
}

void print_header(const char* what) {
  std::printf("\n| %s | trials | start Mean cm / deg | Mean cm / deg | ratio t / r | success | "
              "median L2 cm / geodesic deg | spread (std) cm / deg | kept start | s per trial |\n"
              "|---|---|---|---|---|---|---|---|---|---|\n",
              what);
}

void print_row(const std::string& label, const Summary& s) {
  std::printf("| %s | %zu | %.2f / %.3f | %.3f / %.4f | %.3f / %.3f | %.0f %% | %.2f / %.3f | "
              "%.2f / %.3f | %d | %.1f |\n",
              label.c_str(), s.trials, s.start_mean_cm, s.start_mean_deg, s.mean_cm, s.mean_deg,
              s.mean_cm / s.start_mean_cm, s.mean_deg / s.start_mean_deg, 100.0 * s.success,
              s.median_cm, s.median_deg, s.spread_cm, s.spread_deg, s.kept, s.seconds);
  std::fflush(stdout);
}

/// The naive edge score the issue names as the floor: image gradient magnitude, blurred,
/// sampled at LiDAR returns whose range jumps by more than 1 m to their ring neighbour.
double naive_score(const std::vector<refine::RefineFrame>& frames,
                   const std::vector<cv::Mat>& blurred, const geometry::Pose& T) {
  double sum = 0.0;
  int64_t n = 0;
  const double cos_gap = std::cos(1.0 * kDegToRad);
  for (size_t f = 0; f < frames.size(); ++f) {
    const auto& points = frames[f].lidar.points;  // in storage order: ring neighbours
    for (size_t i = 1; i < points.size(); ++i) {
      const auto& a = points[i - 1];
      const auto& b = points[i];
      if (a.dot(b) < cos_gap * a.norm() * b.norm()) continue;
      if (std::fabs(a.norm() - b.norm()) < 1.0F) continue;
      const auto& p = a.norm() < b.norm() ? a : b;
      double u = 0, v = 0;
      if (!refine::project_point(frames[f].camera, frames[f].image.width, frames[f].image.height,
                                 T * p.cast<double>(), &u, &v)) {
        continue;
      }
      sum += blurred[f].at<float>(static_cast<int>(std::lround(v)), static_cast<int>(std::lround(u)));
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

/// The camera's base maps of a drive's frame (read again: a frame keeps only its levels).
refine::ImageBase image_base(const Drive& drive, size_t frame) {
  return refine::compute_image_base(io::read_image_rgb(drive.sources.at(frame).image),
                                    drive.image);
}

/// The naive score's map of a drive's frame: the gradient magnitude, blurred.
cv::Mat naive_map(const Drive& drive, size_t frame) {
  const refine::ImageBase base = image_base(drive, frame);
  cv::Mat m;
  cv::magnitude(base.edge_strength[0], base.edge_strength[1], m);
  cv::GaussianBlur(m, m, cv::Size(0, 0), 2.0);
  return m;
}

std::vector<cv::Mat> naive_maps(const Drive& drive) {
  std::vector<cv::Mat> maps;
  for (size_t f = 0; f < drive.frames.size(); ++f) maps.push_back(naive_map(drive, f));
  return maps;
}

/// Fraction of `trials` random moves of the truth that score lower than the truth (ours and
/// the naive floor with the frames' naive maps, measured on the same moves).
std::pair<double, double> validity(const std::vector<refine::RefineFrame>& frames,
                                   const std::vector<cv::Mat>& maps,
                                   const geometry::Pose& T_gt, double t_m, double r_rad,
                                   int trials, const refine::SolveOptions& options,
                                   uint64_t seed) {
  const refine::VisibilityOptions visibility;
  const double truth = refine::alignment_score(frames, T_gt, options, visibility).value;
  const double naive_truth = naive_score(frames, maps, T_gt);
  int ours = 0, naive = 0;
  for (int k = 0; k < trials; ++k) {
    const geometry::Pose moved = random_move(t_m, r_rad, seed, static_cast<uint64_t>(k)) * T_gt;
    ours += truth > refine::alignment_score(frames, moved, options, visibility).value;
    naive += naive_truth > naive_score(frames, maps, moved);
  }
  return {static_cast<double>(ours) / trials, static_cast<double>(naive) / trials};
}

void print_validity(const std::string& label, std::pair<double, double> v, int trials) {
  std::printf("| %s | %d | %.0f %% | %.0f %% |\n", label.c_str(), trials, 100.0 * v.first,
              100.0 * v.second);
  std::fflush(stdout);
}

const std::vector<Range> kBasin = {{5, 0.5}, {10, 1.0}, {25, 2.5}, {50, 5.0}};

void write_basin_plot(const std::string& path, const std::vector<std::pair<std::string, std::vector<double>>>& curves) {
  std::vector<viz::Series> series;
  const cv::Scalar colours[] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}};
  for (size_t c = 0; c < curves.size(); ++c) {
    viz::Series s;
    s.name = curves[c].first;
    for (size_t i = 0; i < kBasin.size(); ++i) {
      s.x.push_back(kBasin[i].t_cm);
      s.y.push_back(100.0 * curves[c].second[i]);
    }
    s.colour_rgb = colours[c % 4];
    series.push_back(s);
  }
  io::write_image_rgb(path, viz::plot_series("success [%] vs initial deviation",
                                               "per-axis bound t [cm], r = t / 10 [deg]", series,
                                               false, cv::Size(900, 420)));
}

refine::SolveOptions default_options() {
  refine::SolveOptions o;
  o.threads = 2;
  if (const char* obj = std::getenv("REFINE_OBJECTIVE")) o.objective = refine::parse_objective(obj);
  if (const auto v = knob("nid_weight"); !v.empty()) o.nid_weight = std::atof(v.c_str());
  if (const auto v = knob("bound_cm"); !v.empty()) o.bound_translation_m = std::atof(v.c_str()) / 100;
  if (const auto v = knob("bound_deg"); !v.empty()) o.bound_rotation_rad = std::atof(v.c_str()) * M_PI / 180;
  if (const auto v = knob("nid_points"); !v.empty()) o.nid_max_points = std::atoi(v.c_str());
  if (const auto v = knob("candidates"); !v.empty()) o.full_candidates = std::atoi(v.c_str());
  if (const auto v = knob("distinct_m"); !v.empty()) o.distinct_m = std::atof(v.c_str());
  if (const auto v = knob("iterations"); !v.empty()) o.max_iterations_per_stage = std::atoi(v.c_str());
  if (const auto v = knob("hops"); !v.empty()) o.hops = std::atoi(v.c_str()) != 0;
  if (const auto v = knob("hop_m"); !v.empty()) o.hop_m = std::atof(v.c_str());
  if (const auto v = knob("hop_deg"); !v.empty()) o.hop_rad = std::atof(v.c_str()) * M_PI / 180.0;
  if (const auto v = knob("hop_stages"); !v.empty()) o.hop_stages = std::atoi(v.c_str());
  if (const auto v = knob("hop_distances"); !v.empty()) o.hop_distances = std::atoi(v.c_str());
  if (const auto v = knob("rounds"); !v.empty()) o.rounds = std::atoi(v.c_str());
  if (const auto v = knob("held_near_m"); !v.empty()) {
    o.held_translation_near_m = std::atof(v.c_str());
  }
  if (const auto v = knob("held_near_power"); !v.empty()) {
    o.held_translation_near_power = std::atof(v.c_str());
  }
  if (const auto v = knob("hop_growth"); !v.empty()) o.hop_growth = std::atof(v.c_str());
  if (const auto v = knob("fine_full_stages"); !v.empty()) {
    o.fine_full_stages = std::atoi(v.c_str());
  }
  return o;
}

/// One range on the drives, printing every trial (for studies of single settings).
int synthetic_range(const fs::path& root, int drives, double t_cm, double r_deg) {
  const auto options = default_options();
  std::vector<Trial> trials;
  const std::string first = knob("first_drive");  // only drives first_drive..DRIVES-1
  for (int d = first.empty() ? 0 : std::atoi(first.c_str()); d < drives; ++d) {
    char name[16];
    std::snprintf(name, sizeof name, "%02d", d);
    const Drive drive = load_drive(root / "sequences" / name, false, 20);
    std::printf("drive %s:", name);
    trials.push_back(run_trial(drive.frames, drive.calib.T_cam_lidar,
                               deviation({t_cm, r_deg}, 2026, static_cast<uint64_t>(d), 0), options));
  }
  print_header("synthetic");
  print_row(str("+-", t_cm, " cm / +-", r_deg, " deg"), summarize(trials));
  return 0;
}

int synthetic(const fs::path& root, int drives, const std::string& out) {
  const auto options = default_options();
  std::printf("# Synthetic drives: %s, %d drives, objective %s\n", root.c_str(), drives,
              refine::objective_name(options.objective).c_str());
  std::vector<Drive> all;
  double features = 0.0;
  size_t frames = 0;
  for (int d = 0; d < drives; ++d) {
    char name[16];
    std::snprintf(name, sizeof name, "%02d", d);
    all.push_back(load_drive(root / "sequences" / name, false, 20));
    features += all.back().features_s;
    frames += all.back().frames.size();
  }
  std::printf("\nfeatures: %.1f ms per frame over %zu frames\n", 1000.0 * features / frames, frames);
  const uint64_t seed = 2026;
  print_header("synthetic, all frames of a drive together");
  // Knob single_only=1: the single-frame rows alone. REFINE_BASIN_ONLY=1: the single-frame
  // rows, the basin and score validity, without the 20-frame rows (synthetic-range has them).
  const bool single_only = knob("single_only") == "1";
  const bool drives_rows = !single_only && std::getenv("REFINE_BASIN_ONLY") == nullptr;
  for (const Range& range : {Range{10, 1.0}, Range{25, 2.5}}) {
    std::vector<Trial> trials, single;
    for (int d = 0; d < drives; ++d) {
      const auto& drive = all[static_cast<size_t>(d)];
      const auto dT = deviation(range, seed, static_cast<uint64_t>(d), 0);
      if (drives_rows) {
        trials.push_back(run_trial(drive.frames, drive.calib.T_cam_lidar, dT, options));
      }
      single.push_back(run_trial({drive.frames[drive.frames.size() / 2]},
                                 drive.calib.T_cam_lidar, dT, options));
    }
    if (drives_rows) {
      print_row(str("+-", range.t_cm, " cm / +-", range.r_deg, " deg, 20 frames"),
                summarize(trials));
    }
    print_row(str("+-", range.t_cm, " cm / +-", range.r_deg, " deg, 1 frame"),
              summarize(single));
  }
  if (single_only) return 0;
  std::printf("\nBasin (20 frames per trial):\n");
  print_header("deviation");
  std::vector<double> basin;
  for (const Range& range : kBasin) {
    std::vector<Trial> trials;
    for (int d = 0; d < drives; ++d) {
      const auto& drive = all[static_cast<size_t>(d)];
      trials.push_back(run_trial(drive.frames, drive.calib.T_cam_lidar,
                                 deviation(range, seed + 1, static_cast<uint64_t>(d), 0), options));
    }
    const Summary s = summarize(trials);
    basin.push_back(s.success);
    print_row(str("+-", range.t_cm, " cm / +-", range.r_deg, " deg"), s);
  }
  std::printf("\nScore validity, single frames (the truth against a move of 2 cm / 0.2 deg):\n\n"
              "| case | trials | ours | naive edge score |\n|---|---|---|---|\n");
  double ours = 0, naive = 0;
  for (int d = 0; d < drives; ++d) {
    const auto& drive = all[static_cast<size_t>(d)];
    for (size_t f = 0; f < drive.frames.size(); f += 4) {
      const auto v = validity({drive.frames[f]}, {naive_map(drive, f)}, drive.calib.T_cam_lidar,
                              0.02, 0.2 * kDegToRad, 1, options,
                              seed + 100 * static_cast<uint64_t>(d) + f);
      ours += v.first;
      naive += v.second;
    }
  }
  const int cases = drives * 5;
  print_validity("synthetic single frames, 2 cm / 0.2 deg", {ours / cases, naive / cases}, cases);
  std::printf("\nbasin CSV: %s_basin.csv\n", out.c_str());
  std::string csv = "t_cm,r_deg,success\n";
  for (size_t i = 0; i < kBasin.size(); ++i) csv += str(kBasin[i].t_cm, ",", kBasin[i].r_deg, ",", basin[i], "\n");
  core::write_file_atomic(out + "_basin.csv", csv);
  return 0;
}

int kitti360(const fs::path& sequence, const std::string& out) {
  const auto options = default_options();
  // REFINE_QUICK=N: only the first N 20-frame trials on the de-skewed scans (for studies).
  const char* quick_env = std::getenv("REFINE_QUICK");
  const bool quick = quick_env != nullptr && std::atoi(quick_env) > 0;
  const int num_trials = quick ? std::min(20, std::atoi(quick_env)) : 20;
  // REFINE_BASIN_ONLY=1: only the de-skewed basin and score validity (for re-measuring the plot).
  const bool basin_only = std::getenv("REFINE_BASIN_ONLY") != nullptr;
  std::printf("# KITTI-360 dev sequence %s, objective %s\n", sequence.c_str(),
              refine::objective_name(options.objective).c_str());
  const uint64_t seed = 360;
  std::vector<double> basin;
  for (const bool deskew : {true, false}) {
    const auto t0 = Clock::now();
    const Drive drive = load_drive(sequence, deskew, 40);
    std::printf("\n%s: %zu frames, features %.1f ms per frame, motion %.1f ms per frame (%.1f s)\n",
                deskew ? "de-skewed" : "as stored", drive.frames.size(),
                1000 * drive.features_s / drive.frames.size(),
                1000 * drive.motion_s / drive.frames.size(), since(t0));
    const geometry::Pose& T_gt = drive.calib.T_cam_lidar;
    print_header(deskew ? "KITTI-360, de-skewed" : "KITTI-360, as stored");
    std::vector<Trial> trials, single;
    for (int k = 0; k < (basin_only ? 0 : num_trials); ++k) {
      const auto dT = deviation({10, 1.0}, seed, 0, static_cast<uint64_t>(k));
      trials.push_back(run_trial(drive.frames, T_gt, dT, options));
      if (quick) continue;
      single.push_back(run_trial({drive.frames[static_cast<size_t>(k) % drive.frames.size()]},
                                 T_gt, dT, options));
    }
    if (quick) {
      print_row("+-10 cm / +-1 deg, 20 frames", summarize(trials));
      return 0;
    }
    if (!basin_only) {
      print_row("+-10 cm / +-1 deg, 20 frames", summarize(trials));
      print_row("+-10 cm / +-1 deg, 1 frame", summarize(single));
    }
    if (!deskew) continue;
    for (const Range& range : kBasin) {
      std::vector<Trial> b;
      for (int k = 0; k < 10; ++k) {
        b.push_back(run_trial(drive.frames, T_gt, deviation(range, seed + 1, 0, static_cast<uint64_t>(k)), options));
      }
      const Summary s = summarize(b);
      basin.push_back(s.success);
      print_row(str("basin +-", range.t_cm, " cm / +-", range.r_deg, " deg"), s);
    }
    std::printf("\n| case | trials | ours | naive edge score |\n|---|---|---|---|\n");
    const auto maps = naive_maps(drive);
    print_validity("20 frames, 5 cm / 0.5 deg",
                   validity(drive.frames, maps, T_gt, 0.05, 0.5 * kDegToRad, 20, options, seed),
                   20);
    print_validity("20 frames, 2 cm / 0.2 deg",
                   validity(drive.frames, maps, T_gt, 0.02, 0.2 * kDegToRad, 20, options, seed),
                   20);
    double ours = 0, naive = 0;
    for (size_t f = 0; f < drive.frames.size(); ++f) {
      const auto v = validity({drive.frames[f]}, {maps[f]}, T_gt, 0.10, 1.0 * kDegToRad, 5,
                              options, seed + f);
      ours += v.first;
      naive += v.second;
    }
    const double n = static_cast<double>(drive.frames.size());
    print_validity("single frames, 10 cm / 1 deg", {ours / n, naive / n},
                   static_cast<int>(5 * drive.frames.size()));
    if (basin_only) break;
  }
  std::string csv = "t_cm,r_deg,success\n";
  for (size_t i = 0; i < basin.size(); ++i) csv += str(kBasin[i].t_cm, ",", kBasin[i].r_deg, ",", basin[i], "\n");
  core::write_file_atomic(out + "_basin.csv", csv);
  return 0;
}

int object_frames(const std::vector<fs::path>& dirs) {
  const auto options = default_options();
  std::printf("# KITTI object frames, one at a time, from +-5 cm / +-0.5 deg (3 trials each)\n\n"
              "| frame | trials | start L2 cm / deg (median) | result L2 cm / deg (median) | "
              "rotation worse than start | validity 10 cm / 1 deg (ours / naive) |\n"
              "|---|---|---|---|---|---|\n");
  std::vector<double> all_cm, all_deg;
  for (const auto& dir : dirs) {
    fs::path image, cloud, calib;
    for (const auto& e : fs::directory_iterator(dir)) {
      const auto ext = e.path().extension();
      if (ext == ".png") image = e.path();
      if (ext == ".bin") cloud = e.path();
      if (ext == ".txt") calib = e.path();
    }
    const Drive d = single_frame(image, cloud, calib);
    if (d.frames.empty()) continue;
    std::vector<double> s_cm, s_deg, r_cm, r_deg;
    int worse = 0;
    for (int k = 0; k < 3; ++k) {
      geometry::Pose dT = deviation({5, 0.5}, 5, 0, static_cast<uint64_t>(k));
      // Knob start_t_scale: scales the start's translation error (0: rotation error alone).
      if (const auto v = knob("start_t_scale"); !v.empty()) {
        dT.translation() *= std::atof(v.c_str());
      }
      const Trial t = run_trial(d.frames, d.calib.T_cam_lidar, dT, options);
      s_cm.push_back(t.start.translation_l2_cm);
      s_deg.push_back(t.start.geodesic_deg);
      r_cm.push_back(t.result.translation_l2_cm);
      r_deg.push_back(t.result.geodesic_deg);
      all_cm.push_back(t.result.translation_l2_cm);
      all_deg.push_back(t.result.geodesic_deg);
      worse += t.result.geodesic_deg > t.start.geodesic_deg;  // the translation is held
    }
    const auto v = validity(d.frames, naive_maps(d), d.calib.T_cam_lidar, 0.10,
                            1.0 * kDegToRad, 20, options, 9);
    std::printf("| %s | 3 | %.2f / %.3f | %.2f / %.3f | %d | %.0f %% / %.0f %% |\n",
                dir.filename().c_str(), median(s_cm), median(s_deg), median(r_cm), median(r_deg),
                worse, 100 * v.first, 100 * v.second);
    std::fflush(stdout);
  }
  std::printf("\nmedian over all trials: %.2f cm / %.3f deg\n", median(all_cm), median(all_deg));
  return 0;
}

/// kitti360-range SEQUENCE T R: the 20 seeded trials of one range alone (de-skewed).
int kitti360_range(const fs::path& sequence, double t_cm, double r_deg) {
  const auto options = default_options();
  const Drive drive = load_drive(sequence, true, 40);
  // Knob single=1: trial k refines frame k alone (modulo the frames), as the kitti360 mode's
  // single-frame row does.
  const bool single = knob("single") == "1";
  std::vector<Trial> trials;
  for (int k = 0; k < 20; ++k) {
    const auto dT = deviation({t_cm, r_deg}, 360, 0, static_cast<uint64_t>(k));
    trials.push_back(
        single ? run_trial({drive.frames[static_cast<size_t>(k) % drive.frames.size()]},
                           drive.calib.T_cam_lidar, dT, options)
               : run_trial(drive.frames, drive.calib.T_cam_lidar, dT, options));
  }
  print_header("KITTI-360, de-skewed");
  print_row(str("+-", t_cm, " cm / +-", r_deg, " deg"), summarize(trials));
  return 0;
}

/// validity SEQUENCE: the score-validity figures alone (for comparing score variants).
int validity_only(const fs::path& sequence, bool deskew) {
  const auto options = default_options();
  const Drive drive = load_drive(sequence, deskew, 40);
  std::printf("| case | trials | ours | naive edge score |\n|---|---|---|---|\n");
  const auto maps = naive_maps(drive);
  for (const auto& [t, r] : {std::pair{0.05, 0.5}, std::pair{0.02, 0.2}}) {
    print_validity(str(drive.frames.size(), " frames, ", t * 100, " cm / ", r, " deg"),
                   validity(drive.frames, maps, drive.calib.T_cam_lidar, t, r * kDegToRad, 40,
                            options, 360),
                   40);
  }
  return 0;
}

/// basin-plot OUT.png NAME=CSV...: the success curves of earlier runs in one plot.
int basin_plot(const std::string& out, const std::vector<std::string>& inputs) {
  std::vector<std::pair<std::string, std::vector<double>>> curves;
  for (const auto& item : inputs) {
    const size_t eq = item.find('=');
    const std::string name = item.substr(0, eq), text = core::read_file(item.substr(eq + 1));
    std::vector<double> success;
    size_t pos = text.find('\n') + 1;  // skip the header
    while (pos < text.size()) {
      const size_t end = text.find('\n', pos);
      const std::string line = text.substr(pos, end - pos);
      success.push_back(std::atof(line.substr(line.rfind(',') + 1).c_str()));
      pos = end + 1;
    }
    success.resize(kBasin.size(), 0.0);
    curves.emplace_back(name, success);
  }
  write_basin_plot(out, curves);
  return 0;
}

/// The camera's edge strength of one frame (grey), with the frame's LiDAR edge samples projected
/// at the truth moved by dy_cm along camera y: red runs vertically, green horizontally, blue a
/// reflectance edge (to see which structures an objective aligns).
int edge_image(const fs::path& sequence, int frame, const std::string& out, double dy_cm) {
  const Drive drive = load_drive(sequence, true, 40);
  const auto& f = drive.frames.at(static_cast<size_t>(frame));
  const refine::ImageBase base = image_base(drive, static_cast<size_t>(frame));
  cv::Mat strength = cv::max(base.edge_strength[0], base.edge_strength[1]);
  cv::Mat grey8, rgb;
  strength.convertTo(grey8, CV_8U, 160.0);
  cv::cvtColor(grey8, rgb, cv::COLOR_GRAY2RGB);
  geometry::Pose T = drive.calib.T_cam_lidar;
  T.translation().y() += dy_cm / 100.0;
  int drawn = 0;
  for (const auto& e : f.lidar.edges) {
    const Eigen::Vector3d p = T * e.point.cast<double>();
    if (p.z() < 0.5) continue;
    const Eigen::Vector3d uv = f.camera.K() * p;
    const cv::Point c(static_cast<int>(uv.x() / uv.z()), static_cast<int>(uv.y() / uv.z()));
    if (c.x < 0 || c.y < 0 || c.x >= rgb.cols || c.y >= rgb.rows) continue;
    const cv::Scalar colour = e.reflectance ? cv::Scalar(60, 60, 255)
                              : e.orientation == refine::EdgeOrientation::kVertical
                                  ? cv::Scalar(255, 40, 40)
                                  : cv::Scalar(40, 255, 40);
    cv::circle(rgb, c, 1, colour, cv::FILLED);
    ++drawn;
  }
  io::write_image_rgb(out, rgb);
  std::printf("%s: %d edge samples drawn (of %zu)\n", out.c_str(), drawn, f.lidar.edges.size());
  return 0;
}

/// Where each kind of edge sample wants the camera turned: the truth turned by a about camera
/// x (the samples move vertically) and about camera y (horizontally), the edge alignment of
/// each kind of sample at the finest level over all frames, and the angle of its maximum. A
/// kind whose maximum lies off zero pulls the estimate off the truth.
int edge_pitch(const fs::path& sequence, bool deskew) {
  const Drive drive = load_drive(sequence, deskew, 40);
  const geometry::Pose& T_gt = drive.calib.T_cam_lidar;
  const char* names[] = {"vertical depth", "vertical refl", "horiz depth, tops < 15 m",
                         "horiz depth, tops >= 15 m", "horiz depth, bottoms", "horiz refl"};
  auto kind_of = [](const refine::EdgeSample& e) {
    if (e.orientation == refine::EdgeOrientation::kVertical) return e.reflectance ? 1 : 0;
    if (e.reflectance) return 5;
    if (e.near_is_first) return 4;  // the upper ring's return is the near one
    return e.point.norm() < 15.0F ? 2 : 3;
  };
  const int steps = 30;
  const double step_deg = 0.02;
  for (const int axis : {0, 1}) {
    std::vector<std::array<double, 6>> curve(2 * steps + 1);
    std::array<double, 6> weight{};
    for (int k = -steps; k <= steps; ++k) {
      Eigen::Vector3d euler = Eigen::Vector3d::Zero();
      euler[axis] = k * step_deg * kDegToRad;
      geometry::Pose R = geometry::Pose::Identity();
      R.linear() = geometry::rotation_from_euler(euler);
      const geometry::Pose T = R * T_gt;
      std::array<double, 6> sum{}, w{};
      for (const auto& f : drive.frames) {
        const auto& L = f.image.levels.back();
        for (const auto& e : f.lidar.edges) {
          const Eigen::Vector3d p = T * e.point.cast<double>();
          double u = 0, v = 0;
          if (!refine::project_point(f.camera, f.image.width, f.image.height, p, &u, &v)) continue;
          if (u < 1 || v < 1 || u > f.image.width - 2 || v > f.image.height - 2) continue;
          const cv::Mat& field = L.edge_field[static_cast<int>(e.orientation)];
          const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
          const double fx = u - x0, fy = v - y0;
          const double value = (1 - fy) * ((1 - fx) * field.at<float>(y0, x0) + fx * field.at<float>(y0, x0 + 1)) +
                               fy * ((1 - fx) * field.at<float>(y0 + 1, x0) + fx * field.at<float>(y0 + 1, x0 + 1));
          const int kind = kind_of(e);
          sum[kind] += e.weight * value;
          w[kind] += e.weight;
        }
      }
      for (int c = 0; c < 6; ++c) curve[k + steps][c] = w[c] > 0 ? sum[c] / w[c] : 0.0;
      if (k == 0) weight = w;
    }
    std::printf("\nturned about camera %c (finest level, %zu frames):\n", axis == 0 ? 'x' : 'y',
                drive.frames.size());
    for (int c = 0; c < 6; ++c) {
      int best = 0;
      for (int k = 0; k <= 2 * steps; ++k) if (curve[k][c] > curve[best][c]) best = k;
      double peak = (best - steps) * step_deg;
      if (best > 0 && best < 2 * steps) {  // parabola through the three around the maximum
        const double a = curve[best - 1][c], b = curve[best][c], d = curve[best + 1][c];
        const double den = a - 2 * b + d;
        if (den < 0) peak += 0.5 * (a - d) / den * step_deg;
      }
      std::printf("  %-26s weight %8.0f  alignment at 0 %.4f  maximum %.4f at %+.3f deg\n", names[c],
                  weight[c], curve[steps][c], curve[best][c], peak);
    }
  }
  return 0;
}

/// Edge alignment of frames [a, b) at the truth and at the truth moved by dy_cm along camera y,
/// split by sample kind (vertical depth, horizontal depth, reflectance) and by level.
int edge_breakdown(const fs::path& sequence, int a, int b, double dy_cm) {
  const Drive drive = load_drive(sequence, true, 40);
  for (const double dy : {0.0, dy_cm}) {
    geometry::Pose T = drive.calib.T_cam_lidar;
    T.translation().y() += dy / 100.0;
    for (size_t level = 0; level < drive.frames.front().image.levels.size(); ++level) {
      double sum[3] = {0, 0, 0}, weight[3] = {0, 0, 0};
      for (int fi = a; fi < b; ++fi) {
        const auto& f = drive.frames.at(static_cast<size_t>(fi));
        const auto& L = f.image.levels[level];
        for (const auto& e : f.lidar.edges) {
          const Eigen::Vector3d p = T * e.point.cast<double>();
          if (p.z() < 0.5) continue;
          const Eigen::Vector3d uv = f.camera.K() * p;
          const int x = static_cast<int>(std::lround(uv.x() / uv.z()));
          const int y = static_cast<int>(std::lround(uv.y() / uv.z()));
          if (x < 0 || y < 0 || x >= f.image.width || y >= f.image.height) continue;
          const int kind = e.reflectance ? 2 : static_cast<int>(e.orientation);
          const cv::Mat& field = L.edge_field[static_cast<int>(e.orientation)];
          sum[kind] += e.weight * field.at<float>(y, x);
          weight[kind] += e.weight;
        }
      }
      std::printf("dy %+5.1f cm, width %4.1f px: vertical %.4f (W %.0f)  horizontal %.4f (W %.0f)  "
                  "reflectance %.4f (W %.0f)  all %.4f\n", dy, drive.frames.front().image.levels[level].edge_width_px,
                  sum[0] / weight[0], weight[0], sum[1] / weight[1], weight[1], sum[2] / weight[2], weight[2],
                  (sum[0] + sum[1] + sum[2]) / (weight[0] + weight[1] + weight[2]));
    }
  }
  return 0;
}

/// Per edge sample of one frame, its alignment (field of the given level) at a pose from a JSON
/// file minus at the truth, drawn at the truth's projection: green gains, red loses.
int edge_gain(const fs::path& sequence, int frame, const fs::path& pose_json, const std::string& out,
              int level) {
  const Drive drive = load_drive(sequence, true, 40);
  const auto& f = drive.frames.at(static_cast<size_t>(frame));
  const geometry::Pose T_other = io::read_pose_json(pose_json);
  const auto& L = f.image.levels.at(static_cast<size_t>(level));
  cv::Mat grey8, rgb;
  const refine::ImageBase base = image_base(drive, static_cast<size_t>(frame));
  cv::Mat strength = cv::max(base.edge_strength[0], base.edge_strength[1]);
  strength.convertTo(grey8, CV_8U, 120.0);
  cv::cvtColor(grey8, rgb, cv::COLOR_GRAY2RGB);
  auto project = [&](const geometry::Pose& T, const refine::EdgeSample& e, cv::Point* c) {
    const Eigen::Vector3d p = T * e.point.cast<double>();
    if (p.z() < 0.5) return false;
    const Eigen::Vector3d uv = f.camera.K() * p;
    *c = cv::Point(static_cast<int>(std::lround(uv.x() / uv.z())), static_cast<int>(std::lround(uv.y() / uv.z())));
    return c->x >= 0 && c->y >= 0 && c->x < rgb.cols && c->y < rgb.rows;
  };
  double gain_left = 0, gain_right = 0, gain_by_kind[3] = {0, 0, 0};
  for (const auto& e : f.lidar.edges) {
    cv::Point a, b;
    if (!project(drive.calib.T_cam_lidar, e, &a) || !project(T_other, e, &b)) continue;
    const cv::Mat& field = L.edge_field[static_cast<int>(e.orientation)];
    const double g = e.weight * (field.at<float>(b.y, b.x) - field.at<float>(a.y, a.x));
    (a.x < rgb.cols / 2 ? gain_left : gain_right) += g;
    gain_by_kind[e.reflectance ? 2 : static_cast<int>(e.orientation)] += g;
    const int level8 = static_cast<int>(std::min(255.0, 80.0 + 400.0 * std::fabs(g)));
    cv::circle(rgb, a, 2, g > 0 ? cv::Scalar(0, level8, 0) : cv::Scalar(level8, 0, 0), cv::FILLED);
  }
  io::write_image_rgb(out, rgb);
  std::printf("gain: left half %.2f, right half %.2f; vertical %.2f, horizontal %.2f, reflectance %.2f\n",
              gain_left, gain_right, gain_by_kind[0], gain_by_kind[1], gain_by_kind[2]);
  return 0;
}

/// ground-cone SCAN...: the ground along the car's path (|y| < 2.5 m, 4 m < |x| < 30 m, z < -1 m)
/// fitted by z = a + b x + c y + k |x| (least squares, twice trimmed to residuals under 0.15 m and
/// 0.06 m); k < 0 is ground falling away ahead and behind alike, as beams that point too low show
/// it (road crests do too). Prints each scan's k as an angle and the median.
int ground_cone(const std::vector<fs::path>& scans) {
  std::vector<double> angles;
  for (const auto& path : scans) {
    const auto rows = io::read_scan(path);
    const float* p = rows.data();
    std::vector<Eigen::Vector3d> ground;
    for (int64_t i = 0; i < rows.size(); ++i, p += 4) {
      if (std::fabs(p[1]) < 2.5f && std::fabs(p[0]) > 4.0f && std::fabs(p[0]) < 30.0f && p[2] < -1.0f) {
        ground.emplace_back(p[0], p[1], p[2]);
      }
    }
    Eigen::Vector4d c = Eigen::Vector4d::Zero();
    for (const double trim : {1e9, 0.15, 0.06}) {
      Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
      Eigen::Vector4d b = Eigen::Vector4d::Zero();
      for (const auto& q : ground) {
        const Eigen::Vector4d f(1.0, q.x(), q.y(), std::fabs(q.x()));
        if (std::fabs(q.z() - f.dot(c)) >= trim) continue;
        A += f * f.transpose();
        b += f * q.z();
      }
      c = A.ldlt().solve(b);
    }
    angles.push_back(std::atan(c[3]) * 180.0 / M_PI);
    std::printf("%s: %zu ground returns, slope %.4f, k %.5f (%+.3f deg)\n", path.filename().c_str(),
                ground.size(), c[1], c[3], angles.back());
  }
  std::printf("median k: %+.3f deg over %zu scans\n", median(angles), angles.size());
  return 0;
}

/// seam-step SCAN...: refine::seam_step_m of each scan as stored (knob assumed_speed: after
/// de-skewing it for that forward speed, which shows what a motion-compensated scan gives).
int seam_step(const std::vector<fs::path>& scans) {
  for (const auto& path : scans) {
    const auto rows = io::read_scan(path);
    refine::Scan scan = refine::make_scan(rows.data(), rows.size(), 0.0);
    if (const auto v = knob("assumed_speed"); !v.empty()) {
      deskew_forward(std::atof(v.c_str()), &scan);
    }
    std::printf("%s: step %+.3f m\n", path.filename().c_str(),
                refine::seam_step_m(scan, refine::ScanTiming{}));
  }
  return 0;
}

/// compensate SEQUENCE OUT: a copy of the sequence whose scans are motion-compensated (every
/// return moved into the sensor frame of the scan's time stamp with the ego speed and yaw rate
/// that ICP finds), as KITTI's odometry benchmark ships its scans.
int compensate(const fs::path& sequence, const fs::path& out) {
  refine::PrepareOptions prepare;
  prepare.keep_compensated = false;
  prepare.threads = 2;
  std::vector<refine::RejectedFrame> rejected;
  const auto sources = refine::list_sequence_frames(sequence, {}, 0.1, &rejected);
  const auto calib = io::read_kitti_calib(sequence / "calib.txt");
  const auto prepared = refine::prepare_frames(sources, refine::pinhole_for_sources(calib.K, sources), calib.T_cam_lidar, prepare);
  fs::create_directories(out / "image_2");
  fs::create_directories(out / "velodyne");
  fs::copy_file(sequence / "calib.txt", out / "calib.txt", fs::copy_options::overwrite_existing);
  if (fs::exists(sequence / "times.txt")) {
    fs::copy_file(sequence / "times.txt", out / "times.txt", fs::copy_options::overwrite_existing);
  }
  for (size_t k = 0; k < sources.size() && k < prepared.motion.size(); ++k) {
    const auto& m = prepared.motion[k];
    refine::Vector6d velocity = refine::Vector6d::Zero();
    velocity[0] = m.speed_m_s;
    velocity[5] = m.yaw_rate_deg_s * kDegToRad;
    refine::write_compensated_scan(sources[k].cloud, out / "velodyne" / sources[k].cloud.filename(),
                                   velocity);
    fs::copy_file(sources[k].image, out / "image_2" / sources[k].image.filename(),
                  fs::copy_options::overwrite_existing);
    std::printf("%s: %.2f m/s, %.2f deg/s\n", m.name.c_str(), m.speed_m_s, m.yaw_rate_deg_s);
  }
  return 0;
}

/// Per-frame cost of the features on one thread (the 100 ms target of
/// docs/experiments/refine_targets.md): the frames of a sequence prepared as `refine` prepares
/// them (without de-skewing, whose ICP is timed apart as motion), every frame's features kept.
/// Then the parts, in a second pass that keeps no map: what the first pass costs beyond their
/// sum is memory fresh to the process (the kept maps are 60 bytes a pixel).
int features_timing(const fs::path& sequence) {
  const auto calib = io::read_kitti_calib(sequence / "calib.txt");
  std::vector<refine::RejectedFrame> rejected;
  const auto sources = refine::list_sequence_frames(sequence, {}, 0.1, &rejected);
  refine::PrepareOptions options;
  options.deskew = false;
  options.threads = 1;
  const auto prepared = refine::prepare_frames(sources, refine::pinhole_for_sources(calib.K, sources), calib.T_cam_lidar, options);
  enum Part { kImage, kScan, kLuma, kStrength, kFields, kGrey, kLidar, kParts };
  const char* names[kParts] = {"image read",    "scan read, rings", "luma, equalise",
                               "edge strength", "edge fields",      "grey blurs",
                               "LiDAR features"};
  std::array<double, kParts> t{};
  for (const auto& s : sources) {
    auto t0 = Clock::now();
    const cv::Mat rgb = io::read_image_rgb(s.image);
    t[kImage] += since(t0);
    t0 = Clock::now();
    const auto rows = refine::read_source_scan(s, s.cloud);
    const refine::Scan scan = refine::make_scan(rows.data(), rows.size(),
                                                options.lidar.min_range_m);
    t[kScan] += since(t0);
    t0 = Clock::now();
    cv::Mat luma, grey;
    cv::cvtColor(rgb, luma, cv::COLOR_RGB2GRAY);
    cv::equalizeHist(luma, luma);
    luma.convertTo(grey, CV_32F, 1.0 / 255.0);
    t[kLuma] += since(t0);
    t0 = Clock::now();
    cv::Mat edge[2];
    refine::edge_strength(grey, options.image.pre_blur_sigma_px, options.image.edge_percentile,
                          edge);
    t[kStrength] += since(t0);
    for (const double w : options.image.edge_widths_px) {
      t0 = Clock::now();
      for (const auto& e : edge) {
        cv::Mat field;
        cv::GaussianBlur(refine::inverse_distance_transform(e, std::exp(-1.0 / w)), field,
                         cv::Size(0, 0), options.image.field_smoothing_px);
      }
      t[kFields] += since(t0);
      t0 = Clock::now();
      cv::Mat blurred;
      cv::GaussianBlur(grey, blurred, cv::Size(0, 0),
                       std::max(0.5, w * options.image.grey_blur_ratio));
      t[kGrey] += since(t0);
    }
    // The returns that can come into view, as prepare_frames marks them.
    t0 = Clock::now();
    const auto in_view = refine::view_mask(scan, calib.T_cam_lidar,
                                             camera::Camera::pinhole(calib.K, rgb.cols, rgb.rows));
    const auto lidar = refine::extract_lidar_features(scan, in_view, options.lidar);
    t[kLidar] += since(t0);
  }
  const double n = static_cast<double>(sources.size());
  std::printf("# Features of %s, %zu frames, one thread: ms per frame\n", sequence.c_str(),
              sources.size());
  std::printf("%-30s %7.1f\n", "as refine prepares them, kept", 1000.0 * prepared.features_s / n);
  std::printf("parts, keeping nothing:\n");
  for (int k = 0; k < kParts; ++k) {
    std::printf("  %-28s %7.1f\n", names[k], 1000.0 * t[static_cast<size_t>(k)] / n);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  core::tune_allocator();  // as every command does
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s synthetic ROOT [DRIVES] [OUT] | kitti360 SEQUENCE [OUT] | "
                 "object FRAME_DIR...\n", argv[0]);
    return 2;
  }
  try {
    const std::string mode = argv[1];
    if (mode == "synthetic") {
      return synthetic(argv[2], argc > 3 ? std::atoi(argv[3]) : 20, argc > 4 ? argv[4] : "refine_study");
    }
    if (mode == "synthetic-range") {
      return synthetic_range(argv[2], std::atoi(argv[3]), std::atof(argv[4]), std::atof(argv[5]));
    }
    if (mode == "kitti360") return kitti360(argv[2], argc > 3 ? argv[3] : "refine_study_kitti360");
    if (mode == "object") return object_frames({argv + 2, argv + argc});
    if (mode == "kitti360-range") return kitti360_range(argv[2], std::atof(argv[3]), std::atof(argv[4]));
    if (mode == "validity") return validity_only(argv[2], argc > 3 && std::string(argv[3]) == "deskew");
    if (mode == "edge-image") {
      return edge_image(argv[2], std::atoi(argv[3]), argv[4], argc > 5 ? std::atof(argv[5]) : 0.0);
    }
    if (mode == "edge-pitch") return edge_pitch(argv[2], argc > 3 && std::string(argv[3]) == "deskew");
    if (mode == "edge-breakdown") {
      return edge_breakdown(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), std::atof(argv[5]));
    }
    if (mode == "edge-gain") {
      return edge_gain(argv[2], std::atoi(argv[3]), argv[4], argv[5], argc > 6 ? std::atoi(argv[6]) : 3);
    }
    if (mode == "basin-plot") return basin_plot(argv[2], {argv + 3, argv + argc});
    if (mode == "ground-cone") return ground_cone({argv + 2, argv + argc});
    if (mode == "seam-step") return seam_step({argv + 2, argv + argc});
    if (mode == "compensate") return compensate(argv[2], argv[3]);
    if (mode == "features-timing") return features_timing(argv[2]);
    std::fprintf(stderr, "unknown mode %s\n", mode.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "refine_study: %s\n", e.what());
    return 1;
  }
}
