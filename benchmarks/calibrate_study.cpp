// Measures `calibformer calibrate`'s targets (docs/calibrate.md, docs/experiments/
// calibrate_pipeline.md): per trial one drive with one fixed deviation, the frames prepared at
// the start as the command does, and the errors after every stage. `calibrate_study --help`.
// Mean is the paper-format Mean averaged over trials; success is an L2 error under 2 cm and a
// geodesic angle under 0.1 deg.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <c10/util/StringUtil.h>

#include "calibformer/calibrate/calibrate.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/core/units.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/tensor/device.h"

namespace {
using namespace calibformer;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using core::median;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::vector<model::TrainedModel> load_cascade(const std::string& list) {
  std::vector<model::TrainedModel> out;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(model::load_trained_model(item, torch::kCPU));
  return out;
}

geometry::Pose deviation(double t_cm, double r_deg, uint64_t drive, uint64_t trial) {
  geometry::PerturbationRange p;
  p.max_translation_m = t_cm / 100.0;
  p.max_rotation_rad = r_deg * kDegToRad;
  return geometry::sample_perturbation(p, 2026, drive, trial);  // as the refinement studies
}

/// The study's command line; the refinement's bounds default to the command's.
struct StudyArgs {
  std::string checkpoints, root;
  int count = 0;
  double t_cm = 0.0, r_deg = 0.0;
  bool no_refine = false;
  double elevation_deg = 0.0;
  double bound_t_cm = refine::SolveOptions{}.bound_translation_m * 100.0;
  double bound_r_deg = refine::SolveOptions{}.bound_rotation_rad / kDegToRad;
};

/// stage label -> per-trial errors; "network"/"fusion" are the last network stage's.
using StageErrors = std::map<std::string, std::vector<geometry::PoseError>>;

struct Totals {
  StageErrors errors;
  std::vector<double> seconds;
  int kept_previous_network = 0;
  int taken_from_start = 0;  ///< trials whose result came from the refinement from the start
};

void run_trial(std::vector<model::TrainedModel>& cascade,
               const fs::path& sequence,
               const geometry::Pose& dT,
               bool deskew,
               const StudyArgs& args,
               Totals& totals) {
  const bool refine_on = !args.no_refine;
  const double elevation_deg = args.elevation_deg;
  const auto calib = io::read_kitti_calib(sequence / "calib.txt");
  const geometry::Pose T_gt = calib.T_cam_lidar, T_start = dT * T_gt;
  const auto t0 = Clock::now();
  refine::SequenceSelection selection;
  selection.max_frames = 20;
  std::vector<refine::RejectedFrame> rejected;
  auto sources = refine::list_sequence_frames(sequence, selection, 0.1, &rejected);
  for (auto& s : sources) s.elevation_offset_rad = elevation_deg * M_PI / 180.0;
  refine::PrepareOptions prepare;
  prepare.deskew = deskew;
  prepare.threads = 2;
  const camera::Camera camera = refine::pinhole_for_sources(calib.K, sources);
  const auto prepared = refine::prepare_frames(sources, camera, T_start, prepare);
  calibrate::CalibrateOptions o;
  o.refine = refine_on;
  o.solve.threads = 2;
  o.solve.estimate_translation = prepared.frames.size() >= refine::kMinFramesForTranslation;
  o.solve.bound_translation_m = args.bound_t_cm / 100.0;
  o.solve.bound_rotation_rad = args.bound_r_deg * kDegToRad;
  const auto r = calibrate::calibrate_extrinsic(cascade, refine::used_sources(sources, prepared),
                                                prepared.frames, camera, T_start, o);
  totals.seconds.push_back(since(t0));
  for (const auto& s : r.stages) {
    std::string key = s.name;
    if (key.rfind("network", 0) == 0) key = "network";
    if (key.rfind("fusion", 0) == 0) {
      key = "fusion";
      if (s.kept_previous) ++totals.kept_previous_network;
    }
    if (key == "refine from start" && !s.kept_previous) ++totals.taken_from_start;
    auto& v = totals.errors[key];
    const auto e = geometry::pose_error(s.T_estimate, T_gt);
    if (v.size() < totals.seconds.size())
      v.push_back(e);
    else
      v.back() = e;  // a later cascade stage replaces the earlier's
  }
  totals.errors["result"].push_back(geometry::pose_error(r.T_cam_lidar, T_gt));
  const auto& res = totals.errors["result"].back();
  std::printf("  trial %zu: start %.2f cm / %.3f deg -> %.2f cm / %.3f deg (%.1f s)\n",
              totals.seconds.size(), totals.errors["start"].back().translation_l2_cm,
              totals.errors["start"].back().geodesic_deg, res.translation_l2_cm, res.geodesic_deg,
              totals.seconds.back());
  std::fflush(stdout);
}

void print(const std::string& what, const Totals& t) {
  std::printf(
      "\n%s\n\n| stage | trials | Mean cm / deg | median L2 cm / geodesic deg | success |\n"
      "|---|---|---|---|---|\n",
      what.c_str());
  for (const char* stage :
       {"start", "network", "fusion", "refine", "refine from start", "result"}) {
    const auto it = t.errors.find(stage);
    if (it == t.errors.end()) continue;
    const auto s = geometry::summarize_errors(it->second);
    std::printf("| %s | %zu | %.3f / %.4f | %.2f / %.3f | %.0f %% |\n", stage, it->second.size(),
                s.translation_mean_cm, s.rotation_mean_deg, s.translation_l2_median_cm,
                s.geodesic_median_deg, 100.0 * geometry::success_rate(it->second, 2.0, 0.1));
  }
  double total = 0;
  for (double s : t.seconds) total += s;
  std::printf(
      "\nfusion not taken (worse score) in %d of %zu trials; the refinement from the "
      "start taken in %d; %.1f s per trial (median %.1f s), prepare included\n",
      t.kept_previous_network, t.seconds.size(), t.taken_from_start,
      total / static_cast<double>(t.seconds.size()), median(t.seconds));
  std::fflush(stdout);
}

/// Drives 00..N-1 of a synthetic root, 20 frames each, one deviation per drive (no de-skewing).
void drives(const StudyArgs& a) {
  auto cascade = load_cascade(a.checkpoints);
  Totals t;
  for (int d = 0; d < a.count; ++d) {
    char name[16];
    std::snprintf(name, sizeof name, "%02d", d);
    run_trial(cascade, fs::path(a.root) / "sequences" / name,
              deviation(a.t_cm, a.r_deg, static_cast<uint64_t>(d), 0), false, a, t);
  }
  print(
      c10::str("drives of ", a.root, ", +-", a.t_cm, " cm / +-", a.r_deg, " deg, ", a.checkpoints),
      t);
}

/// One real sequence (de-skewed), TRIALS deviations.
void sequence(const StudyArgs& a) {
  auto cascade = load_cascade(a.checkpoints);
  Totals t;
  for (int k = 0; k < a.count; ++k) {
    run_trial(cascade, a.root, deviation(a.t_cm, a.r_deg, 0, static_cast<uint64_t>(k)), true, a, t);
  }
  print(c10::str(a.root, ", +-", a.t_cm, " cm / +-", a.r_deg, " deg, ", a.checkpoints,
                 a.elevation_deg != 0.0 ? c10::str(", elevation +", a.elevation_deg, " deg") : ""),
        t);
}

CLI::App* add_study(CLI::App& app,
                    const std::string& name,
                    const std::string& what,
                    const std::string& root,
                    const std::string& count,
                    StudyArgs* a) {
  CLI::App* cmd = app.add_subcommand(name, what);
  cmd->add_option("checkpoints", a->checkpoints, "Network cascade, CKPT[,CKPT2,...]")->required();
  cmd->add_option("root", a->root, root)->required();
  cmd->add_option("count", a->count, count)->required();
  cmd->add_option("t_cm", a->t_cm, "Deviation per axis [cm]")->required();
  cmd->add_option("r_deg", a->r_deg, "Deviation per axis [deg]")->required();
  cmd->add_option("--bound-t-cm", a->bound_t_cm, "The refinement's bound [cm], as calibrate's")
      ->capture_default_str();
  cmd->add_option("--bound-r-deg", a->bound_r_deg, "The refinement's bound [deg], as calibrate's")
      ->capture_default_str();
  return cmd;
}
}  // namespace

int main(int argc, char** argv) {
  tensor::set_num_threads(2);
  CLI::App app{"How far does `calibformer calibrate` get, stage by stage?"};
  app.require_subcommand(1);
  StudyArgs a;
  auto* d = add_study(app, "drives", "Synthetic drives 00..N-1 of ROOT, 20 frames each",
                      "Synthetic root (sequences/NN)", "Drives", &a);
  d->add_flag("--no-refine", a.no_refine, "Network and fusion only");
  auto* s = add_study(app, "sequence", "One real sequence, de-skewed, TRIALS deviations",
                      "Sequence folder", "Trials", &a);
  s->add_option("--lidar-elevation-offset-deg", a.elevation_deg, "As calibrate's flag")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (d->parsed()) drives(a);
    if (s->parsed()) sequence(a);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_study: %s\n", e.what());
    return 1;
  }
  return 0;
}
