#include "study/refine_trials.h"

#include <chrono>
#include <cstdio>

#include "calibformer/core/file_util.h"
#include "calibformer/core/keyed_rng.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/core/str.h"
#include "calibformer/geometry/perturbation.h"
#include "calibformer/refine/update.h"
#include "calibformer/refine/visibility.h"

namespace calibformer::study {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// Signed residual E = T_est * T_gt^-1 (translation [cm], Euler angles [deg]), then the trial's
/// errors and scores.
void print_trial(size_t frames,
                 const Trial& t,
                 const refine::RefineResult& r,
                 const geometry::Pose& T_gt) {
  const geometry::Pose E = r.T_cam_lidar * T_gt.inverse();
  const Eigen::Vector3d e = geometry::euler_from_rotation(E.linear()) * (180.0 / M_PI);
  std::printf("    signed: t %+.2f %+.2f %+.2f cm, r %+.3f %+.3f %+.3f deg\n",
              100 * E.translation().x(), 100 * E.translation().y(), 100 * E.translation().z(),
              e.x(), e.y(), e.z());
  std::printf(
      "    trial: %zu frames, start %.2f cm %.3f deg -> %.2f cm %.3f deg (x %.2f y %.2f "
      "z %.2f, %.3f %.3f %.3f deg) score %.4f -> %.4f\n",
      frames, t.start.translation_l2_cm, t.start.geodesic_deg, t.result.translation_l2_cm,
      t.result.geodesic_deg, t.result.translation_cm.x(), t.result.translation_cm.y(),
      t.result.translation_cm.z(), t.result.rotation_deg.x(), t.result.rotation_deg.y(),
      t.result.rotation_deg.z(), r.score_before.value, r.score_refined.value);
}

double stddev(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  double m = 0, s = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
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

/// The naive edge score (validity's floor) of `frames` at T.
double naive_score(const std::vector<refine::RefineFrame>& frames,
                   const std::vector<cv::Mat>& blurred,
                   const geometry::Pose& T) {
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
      sum +=
          blurred[f].at<float>(static_cast<int>(std::lround(v)), static_cast<int>(std::lround(u)));
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace

const std::vector<Range> kBasin = {{5, 0.5}, {10, 1.0}, {25, 2.5}, {50, 5.0}};

refine::SolveOptions study_solve_options() {
  refine::SolveOptions o;
  o.threads = 2;
  return o;
}

Trial run_trial(const std::vector<refine::RefineFrame>& frames,
                const geometry::Pose& T_gt,
                const geometry::Pose& dT,
                const TrialOptions& options) {
  Trial t;
  refine::SolveOptions solve = options.solve;
  solve.estimate_translation = frames.size() >= refine::kMinFramesForTranslation;
  const geometry::Pose T_start = dT * T_gt;
  const auto start = Clock::now();
  const auto r = refine::refine_extrinsic(frames, T_start, solve, refine::VisibilityOptions{});
  t.seconds = since(start);
  t.start = geometry::pose_error(T_start, T_gt);
  t.result = geometry::pose_error(r.T_cam_lidar, T_gt);
  t.kept = r.kept_start;
  if (options.verbose) print_trial(frames.size(), t, r, T_gt);
  return t;
}

geometry::Pose deviation(const Range& range, uint64_t seed, uint64_t drive, uint64_t trial) {
  geometry::PerturbationRange p;
  p.max_translation_m = range.t_cm / 100.0;
  p.max_rotation_rad = range.r_deg * kDegToRad;
  return geometry::sample_perturbation(p, seed, drive, trial);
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
  s.median_cm = core::median(l2);
  s.median_deg = core::median(geo);
  s.spread_cm = stddev(l2);
  s.spread_deg = stddev(geo);
  return s;
}

void print_header(const char* what) {
  std::printf(
      "\n| %s | trials | start Mean cm / deg | Mean cm / deg | ratio t / r | success | "
      "median L2 cm / geodesic deg | spread (std) cm / deg | kept start | s per trial |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n",
      what);
}

void print_row(const std::string& label, const Summary& s) {
  std::printf(
      "| %s | %zu | %.2f / %.3f | %.3f / %.4f | %.3f / %.3f | %.0f %% | %.2f / %.3f | "
      "%.2f / %.3f | %d | %.1f |\n",
      label.c_str(), s.trials, s.start_mean_cm, s.start_mean_deg, s.mean_cm, s.mean_deg,
      s.mean_cm / s.start_mean_cm, s.mean_deg / s.start_mean_deg, 100.0 * s.success, s.median_cm,
      s.median_deg, s.spread_cm, s.spread_deg, s.kept, s.seconds);
  std::fflush(stdout);
}

std::pair<double, double> validity(const std::vector<refine::RefineFrame>& frames,
                                   const std::vector<cv::Mat>& maps,
                                   const geometry::Pose& T_gt,
                                   double t_m,
                                   double r_rad,
                                   int trials,
                                   const refine::SolveOptions& options,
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

void print_validity_header() {
  std::printf("| case | trials | ours | naive edge score |\n|---|---|---|---|\n");
}

void print_validity(const std::string& label, std::pair<double, double> v, int trials) {
  std::printf("| %s | %d | %.0f %% | %.0f %% |\n", label.c_str(), trials, 100.0 * v.first,
              100.0 * v.second);
  std::fflush(stdout);
}

void write_basin_csv(const std::string& prefix, const std::vector<double>& success) {
  std::string csv = "t_cm,r_deg,success\n";
  for (size_t i = 0; i < success.size(); ++i) {
    csv += str(kBasin[i].t_cm, ",", kBasin[i].r_deg, ",", success[i], "\n");
  }
  core::write_file_atomic(prefix + "_basin.csv", csv);
}

}  // namespace calibformer::study
