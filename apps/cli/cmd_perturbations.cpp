/// `calibformer perturbations`: write a fixed test-deviation file (configs/perturbations/).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/io/perturbation_file.h"

#include "commands.h"

namespace calibformer::cli {
namespace {

struct PerturbationArgs {
  CommonOptions common;
  int64_t frames = 0;
  double max_t_cm = 50.0, max_r_deg = 5.0;
  uint64_t seed = 0;
  std::string out;
};

void run_perturbations(const PerturbationArgs& a) {
  apply_common_options(a.common);
  if (a.frames > io::kMaxDeviations) {
    throw ConfigError(str("--frames ", a.frames, ": expected 1 to ", io::kMaxDeviations,
                          " (frame names have six digits)"));
  }
  geometry::PerturbationRange range;
  range.max_translation_m = a.max_t_cm / 100.0;
  range.max_rotation_rad = a.max_r_deg * M_PI / 180.0;
  io::write_deviations(a.out, io::generate_deviations(a.frames, range, a.seed));
  std::fprintf(stderr, "%ld deviations (+-%g cm, +-%g deg, seed %lu) written to %s\n",
               static_cast<long>(a.frames), a.max_t_cm, a.max_r_deg,
               static_cast<unsigned long>(a.seed), a.out.c_str());
}

}  // namespace

void register_perturbations(CLI::App& app) {
  auto a = std::make_shared<PerturbationArgs>();
  CLI::App* cmd = app.add_subcommand(
      "perturbations", "Generate a test-deviation CSV (T_init = dT * T_cam_lidar per frame)");
  cmd->add_option("--frames", a->frames, "Rows (one per test frame)")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-t-cm", a->max_t_cm, "Translation range per axis [cm]")
      ->capture_default_str();
  cmd->add_option("--max-r-deg", a->max_r_deg, "Rotation range per axis [deg]")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed; row i is drawn from KeyedRng(seed, i)")
      ->check(non_negative_seed());
  cmd->add_option("--out", a->out, "Output CSV")->required();
  add_common_options(cmd, &a->common);
  cmd->callback([a] { run_perturbations(*a); });
}

}  // namespace calibformer::cli
