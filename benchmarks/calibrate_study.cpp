// Measures `calibformer calibrate`'s targets (docs/calibrate.md, docs/experiments/
// calibrate_pipeline.md): per trial one drive with one fixed deviation, the frames prepared at
// the start as the command does, and the errors after every stage.
//
//   calibrate_study drives CKPTS ROOT N T_CM R_DEG [refine|norefine]
//       sequences 00..N-1 of ROOT, 20 frames each, one deviation per drive (no de-skewing)
//   calibrate_study sequence CKPTS SEQ TRIALS T_CM R_DEG [ELEVATION_DEG]
//       one real sequence (de-skewed), TRIALS deviations; ELEVATION_DEG as the command's
//       --lidar-elevation-offset-deg (default 0)
// CALIBRATE_BOUNDS=T_CM,R_DEG sets the refinement's bounds as the command's --bound-t-cm and
// --bound-r-deg do (default 30,3).
// CKPTS is a comma-separated cascade. Mean is the paper-format Mean averaged over trials; success
// is an L2 error under 2 cm and a geodesic angle under 0.1 deg.

#include <c10/util/StringUtil.h>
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

#include "calibformer/calibrate/calibrate.h"
#include "calibformer/tensor/device.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/geometry/pose_error.h"

namespace {
using namespace calibformer;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using core::median;
constexpr double kDegToRad = M_PI / 180.0;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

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
  return geometry::sample_perturbation(p, 2026, drive, trial);  // as benchmarks/refine_study
}

/// stage label -> per-trial errors; "network"/"fusion" are the last network stage's.
using StageErrors = std::map<std::string, std::vector<geometry::PoseError>>;

struct Totals {
  StageErrors errors;
  std::vector<double> seconds;
  int kept_previous_network = 0;
  int taken_from_start = 0;  ///< trials whose result came from the refinement from the start
};

void run_trial(std::vector<model::TrainedModel>& cascade, const fs::path& sequence,
               const geometry::Pose& dT, bool deskew, bool refine_on, Totals& totals,
               double elevation_deg = 0.0) {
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
  if (const char* bounds = std::getenv("CALIBRATE_BOUNDS")) {
    double t_cm = 0.0, r_deg = 0.0;
    if (std::sscanf(bounds, "%lf,%lf", &t_cm, &r_deg) != 2) {
      std::fprintf(stderr, "CALIBRATE_BOUNDS=%s: expected T_CM,R_DEG\n", bounds);
      std::exit(2);
    }
    o.solve.bound_translation_m = t_cm / 100.0;
    o.solve.bound_rotation_rad = r_deg * M_PI / 180.0;
  }
  const auto r =
      calibrate::calibrate_extrinsic(cascade, refine::used_sources(sources, prepared),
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
    if (v.size() < totals.seconds.size()) v.push_back(e);
    else v.back() = e;  // a later cascade stage replaces the earlier's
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
  std::printf("\n%s\n\n| stage | trials | Mean cm / deg | median L2 cm / geodesic deg | success |\n"
              "|---|---|---|---|---|\n", what.c_str());
  for (const char* stage : {"start", "network", "fusion", "refine", "refine from start", "result"}) {
    const auto it = t.errors.find(stage);
    if (it == t.errors.end()) continue;
    const auto s = geometry::summarize_errors(it->second);
    std::printf("| %s | %zu | %.3f / %.4f | %.2f / %.3f | %.0f %% |\n", stage, it->second.size(),
                s.translation_mean_cm, s.rotation_mean_deg, s.translation_l2_median_cm,
                s.geodesic_median_deg, 100.0 * geometry::success_rate(it->second, 2.0, 0.1));
  }
  double total = 0;
  for (double s : t.seconds) total += s;
  std::printf("\nfusion not taken (worse score) in %d of %zu trials; the refinement from the "
              "start taken in %d; %.1f s per trial (median %.1f s), prepare included\n",
              t.kept_previous_network, t.seconds.size(), t.taken_from_start,
              total / static_cast<double>(t.seconds.size()), median(t.seconds));
  std::fflush(stdout);
}
}  // namespace

int main(int argc, char** argv) {
  tensor::set_num_threads(2);
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "drives" && argc >= 7) {
      auto cascade = load_cascade(argv[2]);
      const fs::path root = argv[3];
      const int n = std::atoi(argv[4]);
      const double t_cm = std::atof(argv[5]), r_deg = std::atof(argv[6]);
      const bool refine_on = argc < 8 || std::string(argv[7]) != "norefine";
      Totals t;
      for (int d = 0; d < n; ++d) {
        char name[16];
        std::snprintf(name, sizeof name, "%02d", d);
        run_trial(cascade, root / "sequences" / name,
                  deviation(t_cm, r_deg, static_cast<uint64_t>(d), 0), false, refine_on, t);
      }
      print(c10::str("drives of ", root.string(), ", +-", t_cm, " cm / +-", r_deg, " deg, ",
                     argv[2]), t);
      return 0;
    }
    if (mode == "sequence" && argc >= 7) {
      auto cascade = load_cascade(argv[2]);
      const int trials = std::atoi(argv[4]);
      const double t_cm = std::atof(argv[5]), r_deg = std::atof(argv[6]);
      const double elevation_deg = argc > 7 ? std::atof(argv[7]) : 0.0;
      Totals t;
      for (int k = 0; k < trials; ++k) {
        run_trial(cascade, argv[3], deviation(t_cm, r_deg, 0, static_cast<uint64_t>(k)), true,
                  true, t, elevation_deg);
      }
      print(c10::str(argv[3], ", +-", t_cm, " cm / +-", r_deg, " deg, ", argv[2],
                     elevation_deg != 0.0 ? c10::str(", elevation +", elevation_deg, " deg") : ""),
            t);
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibrate_study: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: calibrate_study drives CKPTS ROOT N T_CM R_DEG [refine|norefine]\n"
                       "       calibrate_study sequence CKPTS SEQ TRIALS T_CM R_DEG\n");
  return 2;
}
