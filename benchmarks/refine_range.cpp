/// refine_range: how the refinement does from one deviation range (one setting at a time, as
/// the experiments in docs/experiments/ compare them): synthetic drives, one trial each, or the
/// 20 seeded trials of the KITTI-360 sequence, in one table row (every trial with --verbose).
///
///   refine_range synthetic ROOT --drives 20 --t-cm 25 --r-deg 2.5 [flags]
///   refine_range kitti360 SEQUENCE --t-cm 10 --r-deg 1 [--single] [flags]
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "calibformer/core/str.h"

#include "study/drive.h"
#include "study/flags.h"
#include "study/refine_trials.h"

using namespace calibformer;
using namespace calibformer::study;

namespace {

struct RangeArgs {
  DriveOptions drive;
  TrialOptions trial;
  std::string data;  ///< synthetic root or KITTI-360 sequence
  double t_cm = 0.0, r_deg = 0.0;
  int drives = 20, first_drive = 0;
  bool single = false;
};

std::string range_label(const RangeArgs& a) {
  return str("+-", a.t_cm, " cm / +-", a.r_deg, " deg");
}

/// Drives first_drive..drives-1, each its 20 frames (not de-skewed) from its own deviation.
void run_synthetic(const RangeArgs& a) {
  std::vector<Trial> trials;
  for (int d = a.first_drive; d < a.drives; ++d) {
    const Drive drive = load_drive(synthetic_sequence(a.data, d), false, 20, a.drive);
    std::printf("drive %02d:", d);
    trials.push_back(run_trial(drive.frames, drive.calib.T_cam_lidar,
                               deviation({a.t_cm, a.r_deg}, 2026, static_cast<uint64_t>(d), 0),
                               a.trial));
  }
  print_header("synthetic");
  print_row(range_label(a), summarize(trials));
}

/// The 20 seeded trials of the de-skewed sequence (40 frames); with --single trial k refines
/// frame k alone (modulo the frames), as refine_targets kitti360's single-frame row does.
void run_kitti360(const RangeArgs& a) {
  const Drive drive = load_drive(a.data, true, 40, a.drive);
  std::vector<Trial> trials;
  for (int k = 0; k < 20; ++k) {
    const auto dT = deviation({a.t_cm, a.r_deg}, 360, 0, static_cast<uint64_t>(k));
    trials.push_back(a.single
                         ? run_trial({drive.frames[static_cast<size_t>(k) % drive.frames.size()]},
                                     drive.calib.T_cam_lidar, dT, a.trial)
                         : run_trial(drive.frames, drive.calib.T_cam_lidar, dT, a.trial));
  }
  print_header("KITTI-360, de-skewed");
  print_row(range_label(a), summarize(trials));
}

void add_range_flags(CLI::App* cmd, RangeArgs* a) {
  add_double_flag(
      cmd, "--t-cm", [a](double v) { a->t_cm = v; },
      "Deviation bound of the translation per axis [cm]")
      ->required();
  add_double_flag(
      cmd, "--r-deg", [a](double v) { a->r_deg = v; },
      "Deviation bound of the rotation per axis [deg]")
      ->required();
  add_feature_flags(cmd, &a->drive);
  add_selection_flags(cmd, &a->drive);
  add_trial_flags(cmd, &a->trial);
}

void register_synthetic(CLI::App& app) {
  auto a = std::make_shared<RangeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synthetic", "Synthetic drives ROOT/sequences/NN, 20 frames each, one trial a drive");
  cmd->add_option("root", a->data, "Synthetic dataset root (calibformer synth --out)")->required();
  cmd->add_option("--drives", a->drives, "Drives 00 to DRIVES-1 (default 20)");
  cmd->add_option("--first-drive", a->first_drive, "Only drives from this one on (default 0)");
  add_range_flags(cmd, a.get());
  cmd->callback([a] { run_synthetic(*a); });
}

void register_kitti360(CLI::App& app) {
  auto a = std::make_shared<RangeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "kitti360", "The KITTI-360 sequence de-skewed (40 frames), 20 seeded trials");
  cmd->add_option("sequence", a->data, "Sequence folder (calib.txt, image_2/, velodyne/)")
      ->required();
  cmd->add_flag("--single", a->single, "Trial k refines frame k alone");
  add_range_flags(cmd, a.get());
  cmd->callback([a] { run_kitti360(*a); });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "How the refinement does from one deviation range: synthetic drives or KITTI-360, in one "
      "table row (docs/experiments/refine_*.md)",
      "refine_range"};
  app.require_subcommand(1);
  register_synthetic(app);
  register_kitti360(app);
  return run_study(app, argc, argv);
}
