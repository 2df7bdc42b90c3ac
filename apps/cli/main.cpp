/// calibformer: targetless LiDAR-camera extrinsic calibration. Subcommands live in cmd_*.cpp.
#include <cmath>
#include <cstdio>
#include <exception>

#ifdef CALIBFORMER_WITH_TORCH
#include <c10/util/Exception.h>

#include "calibformer/tensor/device.h"
#endif

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/threads.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/io/kitti_calib.h"

#include "commands.h"

namespace calibformer::cli {

void add_common_options(CLI::App* cmd, CommonOptions* options) {
  cmd->add_option("--threads", options->threads,
                  "CPU threads for LibTorch (default: all hardware threads)");
  cmd->add_option("--onednn", options->onednn,
                  "CPU convolutions through oneDNN: auto (on with LibTorch 1.x, off with 2.x, "
                  "where Debian's 2.6 gives NaN; docs/architecture.md), on, off");
}

void add_start_options(CLI::App* cmd, StartOptions* options) {
  auto* init = cmd->add_option("--init", options->init,
                               "JSON file with the starting T_cam_lidar (4x4 rows)");
  auto* t = cmd->add_option("--perturb-t-cm", options->perturb_t_cm,
                            "Start from the calibration moved by up to T cm per axis");
  auto* r =
      cmd->add_option("--perturb-r-deg", options->perturb_r_deg, "... and by up to R deg per axis");
  t->excludes(init);
  r->excludes(init);
  cmd->add_option("--seed", options->seed, "Seed of the perturbation")->check(non_negative_seed());
}

StartPose resolve_start(const StartOptions& options, const geometry::Pose& T_calib) {
  StartPose start{T_calib, "calibration file", false};
  if (!options.init.empty()) {
    try {
      start.T_cam_lidar = io::read_pose_json(options.init);
    } catch (const Error& e) {
      throw ConfigError(std::string("--init: ") + e.what());
    }
    start.source = "init file";
    return start;
  }
  check_flag_range("--perturb-t-cm", options.perturb_t_cm, 0.0,
                   geometry::PerturbationRange::kMaxTranslationM * 100.0, true);
  check_flag_range("--perturb-r-deg", options.perturb_r_deg, 0.0, 180.0, true);
  if (options.perturb_t_cm > 0 || options.perturb_r_deg > 0) {
    geometry::PerturbationRange range;
    range.max_translation_m = options.perturb_t_cm / 100.0;
    range.max_rotation_rad = options.perturb_r_deg * M_PI / 180.0;
    range.validate();
    start.T_cam_lidar = geometry::sample_perturbation(range, options.seed, 0) * T_calib;
    start.source = "perturbed calibration";
    start.perturbed = true;
  }
  return start;
}

void check_flag_range(const char* flag, double value, double lo, double hi, bool lo_included) {
  const bool above_lo = lo_included ? value >= lo : value > lo;
  if (!(above_lo && value <= hi)) {
    throw ConfigError(str(flag, " ", value, ": expected a value in ", lo_included ? "[" : "(", lo,
                          ", ", hi, "]"));
  }
}

CLI::Validator non_negative_seed() {
  return CLI::Validator(
      [](std::string& value) {
        return value.rfind('-', 0) == 0 ? "expected a seed >= 0, found " + value : std::string();
      },
      "");
}

namespace {
int g_exit_code = 0;
}  // namespace

void set_exit_code(int code) { g_exit_code = code; }
int exit_code() { return g_exit_code; }

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

int apply_common_options(const CommonOptions& options) {
  core::tune_allocator();
#ifdef CALIBFORMER_WITH_TORCH
  tensor::set_onednn(tensor::parse_onednn(options.onednn));
  return tensor::set_num_threads(options.threads);
#else
  if (options.onednn != "auto" && options.onednn != "on" && options.onednn != "off") {
    throw ConfigError("--onednn " + options.onednn + ": expected auto, on or off");
  }
  return core::resolve_num_threads(options.threads);
#endif
}

}  // namespace calibformer::cli

int main(int argc, char** argv) {
  using namespace calibformer;
  CLI::App app{"calibformer: transformer-based targetless LiDAR-camera calibration"};
  app.require_subcommand(1);
  cli::register_project(app);
  cli::register_synth(app);
  cli::register_perturbations(app);
  cli::register_refine(app);
  cli::register_convert(app);
  cli::register_check(app);
#ifdef CALIBFORMER_WITH_TORCH
  cli::register_model_info(app);
  cli::register_train(app);
  cli::register_eval(app);
  cli::register_tables(app);
  cli::register_calibrate(app);
  cli::register_export_model(app);
  cli::register_adapt(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // Bad flags are configuration errors (exit 2), as a bad flag value is.
    app.exit(e);
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "calibformer: configuration error: %s\n", e.what());
    return 2;
#ifdef CALIBFORMER_WITH_TORCH
  } catch (const c10::Error& e) {
    std::fprintf(stderr, "calibformer: %s\n", e.what_without_backtrace());
    return 1;
#endif
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibformer: %s\n", e.what());
    return 1;
  }
  return cli::exit_code();
}
