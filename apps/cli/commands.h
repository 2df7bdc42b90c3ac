#pragma once
/// @file Subcommand registration. Each cmd_*.cpp parses its flags and wires library calls;
/// no logic lives here. Only main.cpp catches exceptions.
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "calibformer/geometry/pose.h"

namespace calibformer::cli {

/// Flags every computing command shares.
struct CommonOptions {
  std::optional<int> threads;   ///< --threads N (default: the hardware's core count)
  std::string onednn = "auto";  ///< --onednn auto|on|off (tensor::set_onednn)
};

/// Where a command starts from: the calibration file's extrinsic, --init, or --perturb-*.
struct StartOptions {
  std::string init;  ///< --init FILE (pose JSON with "T_cam_lidar")
  double perturb_t_cm = 0.0, perturb_r_deg = 0.0;
  uint64_t seed = 0;
};

/// The starting extrinsic and what it came from.
struct StartPose {
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();
  std::string source;      ///< "calibration file", "init file" or "perturbed calibration"
  bool perturbed = false;  ///< the calibration file's extrinsic is then the truth
};

/// Adds --init, --perturb-t-cm, --perturb-r-deg (excluding --init) and --seed.
void add_start_options(CLI::App* cmd, StartOptions* options);
/// The start from those flags; T_calib is the calibration file's extrinsic.
/// @throws ConfigError for a bad range, or an --init that is missing, malformed or not rigid.
StartPose resolve_start(const StartOptions& options, const geometry::Pose& T_calib);

/// Adds --threads and --onednn to a subcommand.
void add_common_options(CLI::App* cmd, CommonOptions* options);
/// Applies them (torch's thread count, oneDNN) and returns the thread count in effect.
/// @throws ConfigError for a bad value.
int apply_common_options(const CommonOptions& options);

/// Check for --seed: refuses a negative value, which CLI11 would wrap to 2^64 - 1.
CLI::Validator non_negative_seed();

/// A flag's number must lie in [lo, hi], or in (lo, hi] when `lo_included` is false; NaN never
/// does. @throws ConfigError "FLAG VALUE: expected a value in [lo, hi]" (or "(lo, hi]").
void check_flag_range(const char* flag, double value, double lo, double hi, bool lo_included);

void register_project(CLI::App& app);
void register_synth(CLI::App& app);
void register_model_info(CLI::App& app);
void register_train(CLI::App& app);
void register_eval(CLI::App& app);
void register_perturbations(CLI::App& app);
void register_tables(CLI::App& app);
void register_refine(CLI::App& app);
void register_convert(CLI::App& app);
void register_check(CLI::App& app);

/// The exit code main returns after a command that succeeded (0 unless a command sets one,
/// e.g. check's verdict).
void set_exit_code(int code);
int exit_code();
void register_calibrate(CLI::App& app);
void register_export_model(CLI::App& app);
void register_adapt(CLI::App& app);

/// `v` with `digits` decimals ("%.*f"), for reports.
std::string fixed(double v, int digits);

}  // namespace calibformer::cli
