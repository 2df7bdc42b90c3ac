/// `calibformer synth`: writes synthetic LiDAR + camera sequences in the KITTI odometry layout.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "calibformer/data/kitti_calib.h"
#include "calibformer/synth/dataset_writer.h"
#include "calibformer/synth/synth_config.h"
#include "commands.h"

namespace calibformer::cli {
namespace {

struct SynthArgs {
  CommonOptions common;
  std::string out;
  std::string mount;
  synth::SynthConfig config;
  double spread_t_cm = 5.0;
  double spread_r_deg = 2.0;
  bool quiet = false;
};

void run_synth(SynthArgs& a) {
  synth::SynthConfig cfg = a.config;
  cfg.threads = apply_common_options(a.common);
  cfg.mount_spread_m = a.spread_t_cm / 100.0;
  cfg.mount_spread_rad = a.spread_r_deg * M_PI / 180.0;
  if (!a.mount.empty()) cfg.mount = data::read_pose_json(a.mount);
  cfg.validate();
  const synth::SynthSummary s = synth::write_synth_dataset(cfg, a.out, !a.quiet);
  const double rate = s.seconds > 0 ? static_cast<double>(s.frames_rendered) / s.seconds : 0.0;
  std::printf(
      "wrote %s: %ld sequences x %ld frames (%ld rendered, %ld already there), "
      "%.2f frames/s, %.0f points/scan\n",
      a.out.c_str(), static_cast<long>(cfg.num_sequences), static_cast<long>(cfg.num_frames),
      static_cast<long>(s.frames_rendered), static_cast<long>(s.frames_skipped), rate,
      s.frames_rendered > 0
          ? static_cast<double>(s.points_written) / static_cast<double>(s.frames_rendered)
          : 0.0);
}

}  // namespace

void register_synth(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Generate synthetic LiDAR + camera sequences in the KITTI odometry layout");
  cmd->add_option("--out", args->out, "Output folder (DIR/sequences/NN, DIR/poses)")->required();
  cmd->add_option("--sequences", args->config.num_sequences, "Number of sequences")
      ->capture_default_str();
  cmd->add_option("--frames", args->config.num_frames, "Frames per sequence")
      ->capture_default_str();
  cmd->add_option("--seed", args->config.seed, "Random seed")
      ->capture_default_str()
      ->check(non_negative_seed());
  cmd->add_option("--width", args->config.camera.width, "Image width [px]")->capture_default_str();
  cmd->add_option("--height", args->config.camera.height, "Image height [px]")
      ->capture_default_str();
  auto* spread_t = cmd->add_option("--mount-spread-t-cm", args->spread_t_cm,
                                   "Per-axis bound of the mount's translation deviation [cm]")
                       ->capture_default_str();
  auto* spread_r = cmd->add_option("--mount-spread-r-deg", args->spread_r_deg,
                                   "Per-axis bound of the mount's Euler deviation [deg]")
                       ->capture_default_str();
  cmd->add_option("--mount", args->mount,
                  "JSON file with \"T_cam_lidar\" (4x4): the same explicit mount for every "
                  "sequence")
      ->excludes(spread_t)
      ->excludes(spread_r);
  cmd->add_flag("--quiet", args->quiet, "No progress bar");
  add_common_options(cmd, &args->common);
  cmd->callback([args]() { run_synth(*args); });
}

}  // namespace calibformer::cli
