/// refine_targets: does the geometric refinement meet its accuracy targets
/// (docs/refine.md, docs/experiments/refine_targets.md)? Synthetic drives and the KITTI-360
/// sequence from +-10 cm / +-1 deg and +-25 cm / +-2.5 deg, their basins (success against the
/// start's deviation) and score validity; KITTI object frames one at a time.
///
///   refine_targets synthetic ROOT [--drives 20] [--out PREFIX]   seeded trials, PREFIX_basin.csv
///   refine_targets kitti360 SEQUENCE [--out PREFIX]              as stored and de-skewed
///   refine_targets object FRAME_DIR...                           3 trials a frame
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calibformer/core/order_stats.h"
#include "calibformer/core/str.h"
#include "calibformer/refine/objectives.h"

#include "study/drive.h"
#include "study/flags.h"
#include "study/refine_trials.h"

using namespace calibformer;
using namespace calibformer::study;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

struct TargetArgs {
  DriveOptions drive;
  TrialOptions trial;
  std::string data;               ///< synthetic root or KITTI-360 sequence
  std::string out;                ///< prefix of the basin CSV
  std::vector<std::string> dirs;  ///< KITTI object frame folders
  int drives = 20, quick = 0;
  bool single_only = false, basin_only = false;
  std::optional<double> start_t_scale, assumed_speed_m_s;
};

std::string range_label(const Range& range) {
  return str("+-", range.t_cm, " cm / +-", range.r_deg, " deg");
}

// ---- synthetic drives ----------------------------------------------------------------------

std::vector<Drive> load_synthetic(const TargetArgs& a) {
  std::vector<Drive> all;
  double features = 0.0;
  size_t frames = 0;
  for (int d = 0; d < a.drives; ++d) {
    all.push_back(load_drive(synthetic_sequence(a.data, d), false, 20, a.drive));
    features += all.back().features_s;
    frames += all.back().frames.size();
  }
  std::printf("\nfeatures: %.1f ms per frame over %zu frames\n", 1000.0 * features / frames,
              frames);
  return all;
}

/// The 20-frame rows (unless --single-only or --basin-only) and the middle frames' rows.
void synthetic_rows(const std::vector<Drive>& all, const TargetArgs& a, uint64_t seed) {
  print_header("synthetic, all frames of a drive together");
  const bool drives_rows = !a.single_only && !a.basin_only;
  for (const Range& range : {Range{10, 1.0}, Range{25, 2.5}}) {
    std::vector<Trial> trials, single;
    for (size_t d = 0; d < all.size(); ++d) {
      const auto& drive = all[d];
      const auto dT = deviation(range, seed, d, 0);
      if (drives_rows) {
        trials.push_back(run_trial(drive.frames, drive.calib.T_cam_lidar, dT, a.trial));
      }
      single.push_back(
          run_trial({drive.frames[drive.frames.size() / 2]}, drive.calib.T_cam_lidar, dT, a.trial));
    }
    if (drives_rows) print_row(range_label(range) + ", 20 frames", summarize(trials));
    print_row(range_label(range) + ", 1 frame", summarize(single));
  }
}

/// The basin rows (deviations keyed by seed + 1); returns their success rates.
std::vector<double> synthetic_basin(const std::vector<Drive>& all,
                                    const TargetArgs& a,
                                    uint64_t seed) {
  std::printf("\nBasin (20 frames per trial):\n");
  print_header("deviation");
  std::vector<double> basin;
  for (const Range& range : kBasin) {
    std::vector<Trial> trials;
    for (size_t d = 0; d < all.size(); ++d) {
      trials.push_back(run_trial(all[d].frames, all[d].calib.T_cam_lidar,
                                 deviation(range, seed + 1, d, 0), a.trial));
    }
    const Summary s = summarize(trials);
    basin.push_back(s.success);
    print_row(range_label(range), s);
  }
  return basin;
}

/// Score validity of every fourth frame of each drive alone, one move of 2 cm / 0.2 deg each.
void synthetic_validity(const std::vector<Drive>& all, const TargetArgs& a, uint64_t seed) {
  std::printf("\nScore validity, single frames (the truth against a move of 2 cm / 0.2 deg):\n\n");
  print_validity_header();
  double ours = 0, naive = 0;
  for (size_t d = 0; d < all.size(); ++d) {
    const auto& drive = all[d];
    for (size_t f = 0; f < drive.frames.size(); f += 4) {
      const auto v = validity({drive.frames[f]}, {naive_map(drive, f)}, drive.calib.T_cam_lidar,
                              0.02, 0.2 * kDegToRad, 1, a.trial.solve, seed + 100 * d + f);
      ours += v.first;
      naive += v.second;
    }
  }
  const int cases = a.drives * 5;
  print_validity("synthetic single frames, 2 cm / 0.2 deg", {ours / cases, naive / cases}, cases);
}

void run_synthetic(const TargetArgs& a) {
  std::printf("# Synthetic drives: %s, %d drives, objective %s\n", a.data.c_str(), a.drives,
              refine::objective_name(a.trial.solve.objective).c_str());
  const std::vector<Drive> all = load_synthetic(a);
  const uint64_t seed = 2026;
  synthetic_rows(all, a, seed);
  if (a.single_only) return;
  const std::vector<double> basin = synthetic_basin(all, a, seed);
  synthetic_validity(all, a, seed);
  std::printf("\nbasin CSV: %s_basin.csv\n", a.out.c_str());
  write_basin_csv(a.out, basin);
}

// ---- KITTI-360 -----------------------------------------------------------------------------

/// The +-10 cm / +-1 deg rows, 20 frames and 1 frame (--quick N: the first N 20-frame trials).
void kitti360_rows(const Drive& drive, const TargetArgs& a, uint64_t seed) {
  const bool quick = a.quick > 0;
  const int num_trials = quick ? std::min(20, a.quick) : 20;
  const geometry::Pose& T_gt = drive.calib.T_cam_lidar;
  std::vector<Trial> trials, single;
  for (int k = 0; k < (a.basin_only ? 0 : num_trials); ++k) {
    const auto dT = deviation({10, 1.0}, seed, 0, static_cast<uint64_t>(k));
    trials.push_back(run_trial(drive.frames, T_gt, dT, a.trial));
    if (quick) continue;
    single.push_back(
        run_trial({drive.frames[static_cast<size_t>(k) % drive.frames.size()]}, T_gt, dT, a.trial));
  }
  if (quick || !a.basin_only) print_row("+-10 cm / +-1 deg, 20 frames", summarize(trials));
  if (!quick && !a.basin_only) print_row("+-10 cm / +-1 deg, 1 frame", summarize(single));
}

/// The basin rows, 10 trials each (deviations keyed by seed + 1); returns their success rates.
std::vector<double> kitti360_basin(const Drive& drive, const TargetArgs& a, uint64_t seed) {
  std::vector<double> basin;
  for (const Range& range : kBasin) {
    std::vector<Trial> b;
    for (int k = 0; k < 10; ++k) {
      b.push_back(run_trial(drive.frames, drive.calib.T_cam_lidar,
                            deviation(range, seed + 1, 0, static_cast<uint64_t>(k)), a.trial));
    }
    const Summary s = summarize(b);
    basin.push_back(s.success);
    print_row("basin " + range_label(range), s);
  }
  return basin;
}

/// Score validity of all frames together and of each frame alone.
void kitti360_validity(const Drive& drive, const TargetArgs& a, uint64_t seed) {
  const geometry::Pose& T_gt = drive.calib.T_cam_lidar;
  const refine::SolveOptions& options = a.trial.solve;
  std::printf("\n");
  print_validity_header();
  const auto maps = naive_maps(drive);
  print_validity("20 frames, 5 cm / 0.5 deg",
                 validity(drive.frames, maps, T_gt, 0.05, 0.5 * kDegToRad, 20, options, seed), 20);
  print_validity("20 frames, 2 cm / 0.2 deg",
                 validity(drive.frames, maps, T_gt, 0.02, 0.2 * kDegToRad, 20, options, seed), 20);
  double ours = 0, naive = 0;
  for (size_t f = 0; f < drive.frames.size(); ++f) {
    const auto v =
        validity({drive.frames[f]}, {maps[f]}, T_gt, 0.10, 1.0 * kDegToRad, 5, options, seed + f);
    ours += v.first;
    naive += v.second;
  }
  const double n = static_cast<double>(drive.frames.size());
  print_validity("single frames, 10 cm / 1 deg", {ours / n, naive / n},
                 static_cast<int>(5 * drive.frames.size()));
}

Drive load_kitti360(const TargetArgs& a, bool deskew) {
  const auto t0 = Clock::now();
  Drive drive = load_drive(a.data, deskew, 40, a.drive);
  const double n = static_cast<double>(drive.frames.size());
  std::printf("\n%s: %zu frames, features %.1f ms per frame, motion %.1f ms per frame (%.1f s)\n",
              deskew ? "de-skewed" : "as stored", drive.frames.size(), 1000 * drive.features_s / n,
              1000 * drive.motion_s / n, std::chrono::duration<double>(Clock::now() - t0).count());
  return drive;
}

void run_kitti360(const TargetArgs& a) {
  std::printf("# KITTI-360 dev sequence %s, objective %s\n", a.data.c_str(),
              refine::objective_name(a.trial.solve.objective).c_str());
  const uint64_t seed = 360;
  std::vector<double> basin;
  for (const bool deskew : {true, false}) {
    const Drive drive = load_kitti360(a, deskew);
    print_header(deskew ? "KITTI-360, de-skewed" : "KITTI-360, as stored");
    kitti360_rows(drive, a, seed);
    if (a.quick > 0) return;
    if (!deskew) continue;
    basin = kitti360_basin(drive, a, seed);
    kitti360_validity(drive, a, seed);
    if (a.basin_only) break;
  }
  write_basin_csv(a.out, basin);
}

// ---- KITTI object frames -------------------------------------------------------------------

/// One frame folder's row: 3 trials from +-5 cm / +-0.5 deg and score validity.
void object_row(const fs::path& dir,
                const TargetArgs& a,
                std::vector<double>* all_cm,
                std::vector<double>* all_deg) {
  fs::path image, cloud, calib;
  for (const auto& e : fs::directory_iterator(dir)) {
    const auto ext = e.path().extension();
    if (ext == ".png") image = e.path();
    if (ext == ".bin") cloud = e.path();
    if (ext == ".txt") calib = e.path();
  }
  const Drive d = single_frame(image, cloud, calib, a.drive, a.assumed_speed_m_s);
  if (d.frames.empty()) return;
  std::vector<double> s_cm, s_deg, r_cm, r_deg;
  int worse = 0;
  for (int k = 0; k < 3; ++k) {
    geometry::Pose dT = deviation({5, 0.5}, 5, 0, static_cast<uint64_t>(k));
    if (a.start_t_scale) dT.translation() *= *a.start_t_scale;
    const Trial t = run_trial(d.frames, d.calib.T_cam_lidar, dT, a.trial);
    s_cm.push_back(t.start.translation_l2_cm);
    s_deg.push_back(t.start.geodesic_deg);
    r_cm.push_back(t.result.translation_l2_cm);
    r_deg.push_back(t.result.geodesic_deg);
    all_cm->push_back(t.result.translation_l2_cm);
    all_deg->push_back(t.result.geodesic_deg);
    worse += t.result.geodesic_deg > t.start.geodesic_deg;  // the translation is held
  }
  const auto v = validity(d.frames, naive_maps(d), d.calib.T_cam_lidar, 0.10, 1.0 * kDegToRad, 20,
                          a.trial.solve, 9);
  std::printf("| %s | 3 | %.2f / %.3f | %.2f / %.3f | %d | %.0f %% / %.0f %% |\n",
              dir.filename().c_str(), core::median(s_cm), core::median(s_deg), core::median(r_cm),
              core::median(r_deg), worse, 100 * v.first, 100 * v.second);
  std::fflush(stdout);
}

void run_object(const TargetArgs& a) {
  std::printf(
      "# KITTI object frames, one at a time, from +-5 cm / +-0.5 deg (3 trials each)\n\n"
      "| frame | trials | start L2 cm / deg (median) | result L2 cm / deg (median) | "
      "rotation worse than start | validity 10 cm / 1 deg (ours / naive) |\n"
      "|---|---|---|---|---|---|\n");
  std::vector<double> all_cm, all_deg;
  for (const auto& dir : a.dirs) object_row(dir, a, &all_cm, &all_deg);
  std::printf("\nmedian over all trials: %.2f cm / %.3f deg\n", core::median(all_cm),
              core::median(all_deg));
}

// ---- command line --------------------------------------------------------------------------

void register_synthetic(CLI::App& app) {
  auto a = std::make_shared<TargetArgs>();
  a->out = "refine_targets_synthetic";
  CLI::App* cmd = app.add_subcommand(
      "synthetic",
      "Synthetic drives ROOT/sequences/NN (20 frames each): the target rows, the "
      "basin (PREFIX_basin.csv) and score validity");
  cmd->add_option("root", a->data, "Synthetic dataset root (calibformer synth --out)")->required();
  cmd->add_option("--drives", a->drives, "Drives 00 to DRIVES-1 (default 20)");
  cmd->add_option("--out", a->out, "Prefix of the basin CSV (default refine_targets_synthetic)");
  cmd->add_flag("--single-only", a->single_only, "Only the single-frame rows");
  cmd->add_flag("--basin-only", a->basin_only,
                "The single-frame rows, the basin and score validity, without the 20-frame "
                "rows (refine_range synthetic has them)");
  add_feature_flags(cmd, &a->drive);
  add_selection_flags(cmd, &a->drive);
  add_trial_flags(cmd, &a->trial);
  cmd->callback([a] { run_synthetic(*a); });
}

void register_kitti360(CLI::App& app) {
  auto a = std::make_shared<TargetArgs>();
  a->out = "refine_targets_kitti360";
  CLI::App* cmd = app.add_subcommand(
      "kitti360",
      "The KITTI-360 sequence (40 frames) de-skewed and as stored: the target rows, "
      "the de-skewed basin (PREFIX_basin.csv) and score validity");
  cmd->add_option("sequence", a->data, "Sequence folder (calib.txt, image_2/, velodyne/)")
      ->required();
  cmd->add_option("--out", a->out, "Prefix of the basin CSV (default refine_targets_kitti360)");
  cmd->add_option("--quick", a->quick,
                  "Only the first N (at most 20) 20-frame trials on the de-skewed scans; "
                  "writes no CSV (default 0: all)");
  cmd->add_flag("--basin-only", a->basin_only,
                "Only the de-skewed basin and score validity (to measure the plot again)");
  add_feature_flags(cmd, &a->drive);
  add_selection_flags(cmd, &a->drive);
  add_trial_flags(cmd, &a->trial);
  cmd->callback([a] { run_kitti360(*a); });
}

void register_object(CLI::App& app) {
  auto a = std::make_shared<TargetArgs>();
  CLI::App* cmd = app.add_subcommand(
      "object",
      "KITTI object frames one at a time (image, scan, calibration in each folder): "
      "3 trials from +-5 cm / +-0.5 deg and score validity");
  cmd->add_option("dirs", a->dirs, "Frame folders (one .png, .bin and .txt each)")->required();
  add_double_flag(cmd, "--start-t-scale", &a->start_t_scale,
                  "Scales the start's translation error (0: the rotation error alone)");
  add_assumed_speed_flag(cmd, &a->assumed_speed_m_s);
  add_feature_flags(cmd, &a->drive);
  add_trial_flags(cmd, &a->trial);
  cmd->callback([a] { run_object(*a); });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Does the geometric refinement meet its accuracy targets? Synthetic drives, KITTI-360 and "
      "KITTI object frames (docs/experiments/refine_targets.md)",
      "refine_targets"};
  app.require_subcommand(1);
  register_synthetic(app);
  register_kitti360(app);
  register_object(app);
  return run_study(app, argc, argv);
}
