#include "calibformer/refine/refiner.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <thread>

#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/parallel.h"
#include "calibformer/core/str.h"
#include "calibformer/refine/covariance.h"
#include "calibformer/refine/update.h"

namespace calibformer::refine {
namespace {

bool uses_edges(Objective o) { return o != Objective::kNid; }
bool uses_nid(Objective o) { return o != Objective::kEdges; }

/// Ceres' thread count: the requested one, at most the hardware's (Ceres bounds it so itself,
/// with a warning on every solve).
int ceres_threads(int requested) {
  const int hardware = static_cast<int>(std::thread::hardware_concurrency());
  return hardware > 0 ? std::min(requested, hardware) : requested;
}

/// Keeps at most `max` of the terms' edge samples (0: all), evenly spaced along their order.
void thin_edge_samples(size_t max, FrameTerms* terms) {
  const size_t n = terms->edge_points.size();
  if (max == 0 || n <= max) return;
  const size_t stride = (n + max - 1) / max;
  size_t kept = 0;
  for (size_t i = 0; i < n; i += stride, ++kept) {
    terms->edge_points[kept] = terms->edge_points[i];
    terms->edge_weights[kept] = terms->edge_weights[i];
    terms->edge_orientation[kept] = terms->edge_orientation[i];
  }
  terms->edge_points.resize(kept);
  terms->edge_weights.resize(kept);
  terms->edge_orientation.resize(kept);
}

/// What build_terms and frame_terms take: the returns visible at T_current, in the camera frame
/// of T_start (the optimiser's points), with edge samples and / or NID returns, at most
/// max_edge_samples edge samples a frame (0: all).
struct TermsQuery {
  const geometry::Pose& T_start;
  const geometry::Pose& T_current;
  const SolveOptions& options;
  const VisibilityOptions& visibility;
  bool with_edges = true;
  bool with_nid = true;
  size_t max_edge_samples = 0;
};

/// One frame's terms at one level (TermsQuery).
FrameTerms build_terms(const RefineFrame& frame, const ImageLevel& level, const TermsQuery& q) {
  const auto& [T_start, T_current, options, visibility, with_edges, with_nid, max_edge_samples] = q;
  const DepthBuffer depth(
      frame.lidar.points, T_current, frame.camera, frame.image.width, frame.image.height,
      visibility.for_ring_spacing(frame.lidar.gaps.ring_spacing_rad * frame.camera.fx()));
  FrameTerms terms;
  terms.level = &level;
  terms.camera = frame.camera;
  // With the translation held, near samples count less (SolveTuning::held_translation_near_m).
  const double near_m = options.estimate_translation ? 0.0 : options.tuning.held_translation_near_m;
  if (with_edges) {
    for (const EdgeSample& e : frame.lidar.edges) {
      const Eigen::Vector3d p = e.point.cast<double>();
      const Eigen::Vector3d seen_at = T_current * p;
      if (!depth.visible(seen_at)) continue;
      terms.edge_points.push_back(T_start * p);
      terms.edge_weights.push_back(
          near_m > 0.0 ? e.weight * std::pow(std::min(1.0, seen_at.norm() / near_m),
                                             options.tuning.held_translation_near_power)
                       : e.weight);
      terms.edge_orientation.push_back(static_cast<uint8_t>(e.orientation));
    }
    thin_edge_samples(max_edge_samples, &terms);
  }
  if (with_nid) {
    std::vector<size_t> seen;
    const auto& points = frame.lidar.points;
    for (size_t i = 0; i < points.size(); ++i) {
      if (depth.visible_point(i)) seen.push_back(i);
    }
    const size_t stride = seen.size() / static_cast<size_t>(options.tuning.nid_max_points) + 1;
    for (size_t k = 0; k < seen.size(); k += stride) {
      terms.nid_points.push_back(T_start * points[seen[k]].cast<double>());
      terms.nid_intensity.push_back(frame.lidar.intensity[seen[k]]);
    }
  }
  return terms;
}

/// Whether some frame has an edge sample that the camera sees at T (visibility does not depend
/// on the level, so the first one stands for all).
bool edge_samples_in_view(const std::vector<RefineFrame>& frames,
                          const geometry::Pose& T,
                          const SolveOptions& options,
                          const VisibilityOptions& visibility) {
  return std::any_of(frames.begin(), frames.end(), [&](const RefineFrame& frame) {
    return !frame.lidar.edges.empty() &&
           !build_terms(frame, frame.image.levels.front(), {T, T, options, visibility, true, false})
                .edge_points.empty();
  });
}

/// build_terms of every frame at `level` (each frame's last level where it has fewer), the
/// frames in parallel on options.threads threads.
std::vector<FrameTerms> frame_terms(const std::vector<RefineFrame>& frames,
                                    size_t level,
                                    const TermsQuery& q) {
  std::vector<FrameTerms> terms(frames.size());
  core::parallel_for(static_cast<int64_t>(frames.size()), q.options.threads, 1, [&](int64_t i) {
    const RefineFrame& f = frames[static_cast<size_t>(i)];
    const auto& levels = f.image.levels;
    terms[static_cast<size_t>(i)] = build_terms(f, levels[std::min(level, levels.size() - 1)], q);
  });
  return terms;
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  ProgressCallback(const RefineProgress& progress, int stage)
      : progress_(progress), stage_(stage) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (progress_) progress_(stage_, summary.iteration);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const RefineProgress& progress_;
  int stage_;
};

struct StageOutcome {
  StageReport report;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Constant(NAN);
};

/// Adds the stage's residuals to `problem` (xi its parameter block): each frame's edge
/// residuals, weighted by the total edge weight, and its NID residual; counts the samples into
/// `report`. Returns the number of residuals.
int64_t add_stage_residuals(const std::vector<FrameTerms>& terms,
                            double* xi,
                            const SolveOptions& options,
                            ceres::Problem* problem,
                            StageReport* report) {
  problem->AddParameterBlock(xi, 6);
  double total_weight = 0.0;
  int nid_frames = 0;
  for (const auto& t : terms) {
    for (const double w : t.edge_weights) total_weight += w;
    if (t.nid_points.size() >= 2) ++nid_frames;
  }
  int64_t residuals = 0;
  for (const auto& t : terms) {
    if (!t.edge_points.empty() && total_weight > 0.0) {
      problem->AddResidualBlock(
          make_edge_cost(t, options.tuning.edge_weight / total_weight).release(), nullptr, xi);
      residuals += static_cast<int64_t>(t.edge_points.size());
      report->edge_samples += static_cast<int64_t>(t.edge_points.size());
    }
    if (t.nid_points.size() >= 2) {
      problem->AddResidualBlock(
          make_nid_cost(t, options.tuning.nid_bins, options.tuning.nid_weight / nid_frames)
              .release(),
          nullptr, xi);
      residuals += 1;
      report->nid_points += static_cast<int64_t>(t.nid_points.size());
    }
  }
  return residuals;
}

/// Minimises the stage's objective over xi (in place) within the bounds.
StageOutcome solve_stage(const std::vector<FrameTerms>& terms,
                         double* xi,
                         const SolveOptions& options,
                         int stage,
                         bool with_covariance,
                         const RefineProgress& progress) {
  StageOutcome out;
  ceres::Problem problem;
  const int64_t residuals = add_stage_residuals(terms, xi, options, &problem, &out.report);
  CALIBFORMER_CHECK(residuals > 0, "refine: no frame has a visible edge sample or return to align");
  for (int i = 0; i < 6; ++i) {
    const double bound = i < 3 ? options.bound_translation_m : options.bound_rotation_rad;
    problem.SetParameterLowerBound(xi, i, -bound);
    problem.SetParameterUpperBound(xi, i, bound);
  }
  if (!options.estimate_translation) {
    problem.SetManifold(xi, new ceres::SubsetManifold(6, {0, 1, 2}));
  }
  ceres::Solver::Options solver;
  solver.minimizer_type = ceres::TRUST_REGION;
  solver.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;  // J is tall (m x 6)
  solver.max_num_line_search_step_size_iterations = options.tuning.line_search_steps;
  solver.max_num_iterations = options.max_iterations_per_stage;
  solver.num_threads = ceres_threads(options.threads);
  solver.logging_type = ceres::SILENT;
  solver.function_tolerance = 1e-8;
  solver.parameter_tolerance = 1e-9;
  ProgressCallback callback(progress, stage);
  solver.callbacks.push_back(&callback);
  ceres::Solver::Summary summary;
  const auto start = std::chrono::steady_clock::now();
  Vector6d before;
  std::copy(xi, xi + 6, before.data());
  ceres::Solve(solver, &problem, &summary);
  out.report.termination = ceres::TerminationTypeToString(summary.termination_type);
  out.report.usable = summary.IsSolutionUsable();
  if (!out.report.usable) {
    // Never take an unusable solve's parameters: the stage ends where it began.
    std::copy(before.data(), before.data() + 6, xi);
    out.report.message = summary.message;
    with_covariance = false;
  }
  out.report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.report.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.report.cost_start = summary.initial_cost;
  out.report.cost_end = summary.final_cost;
  if (with_covariance) {
    out.covariance =
        scaled_covariance(problem, xi, 6, summary.final_cost, ceres_threads(options.threads));
  }
  return out;
}

/// The normal equations H = J^T J, b = J^T r of the stage's problem at xi (every component,
/// held or not). Zero when the terms give no residual.
NormalEquations normal_equations(const std::vector<FrameTerms>& terms,
                                 const Vector6d& xi,
                                 const SolveOptions& options) {
  NormalEquations out;
  Vector6d x = xi;
  ceres::Problem problem;
  StageReport unused;
  if (add_stage_residuals(terms, x.data(), options, &problem, &unused) == 0) return out;
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.num_threads = ceres_threads(options.threads);
  double cost = 0.0;
  std::vector<double> gradient;
  ceres::CRSMatrix J;
  if (!problem.Evaluate(evaluate, &cost, nullptr, &gradient, &J)) return out;
  for (int r = 0; r < J.num_rows; ++r) {
    Vector6d row = Vector6d::Zero();
    for (int k = J.rows[static_cast<size_t>(r)]; k < J.rows[static_cast<size_t>(r) + 1]; ++k) {
      row[J.cols[static_cast<size_t>(k)]] = J.values[static_cast<size_t>(k)];
    }
    out.H += row * row.transpose();
  }
  out.b = Eigen::Map<const Vector6d>(gradient.data());
  return out;
}

}  // namespace

void SolveTuning::validate() const {
  auto check = [](bool ok, const std::string& field, double value, const char* expected) {
    if (!ok) throw ConfigError(str("refine.tuning.", field, " = ", value, ", expected ", expected));
  };
  check(edge_weight >= 0.0 && std::isfinite(edge_weight), "edge_weight", edge_weight, ">= 0");
  check(nid_weight >= 0.0 && std::isfinite(nid_weight), "nid_weight", nid_weight, ">= 0");
  check(nid_bins >= 4 && nid_bins <= 256, "nid_bins", nid_bins, "in [4, 256]");
  check(nid_max_points >= 100, "nid_max_points", nid_max_points, ">= 100");
  check(search_edge_samples == 0 || search_edge_samples >= 50, "search_edge_samples",
        search_edge_samples, "0 (all) or at least 50");
  check(line_search_steps >= 0 && line_search_steps <= 100, "line_search_steps", line_search_steps,
        "in [0, 100] (0: none)");
  check(restart_rad >= 0.0 && restart_rad <= M_PI / 4, "restart_rad", restart_rad, "in [0, pi/4]");
  check(hop_m >= 0.0 && hop_m <= 1.0, "hop_m", hop_m, "in [0, 1]");
  check(hop_rad >= 0.0 && hop_rad <= M_PI / 4, "hop_rad", hop_rad, "in [0, pi/4]");
  check(hop_distances >= 1 && hop_distances <= 4, "hop_distances", hop_distances, "in [1, 4]");
  check(hop_stages >= 1, "hop_stages", hop_stages, "at least 1");
  check(full_candidates >= 0 && full_candidates <= 13, "full_candidates", full_candidates,
        "in [0, 13] (0: automatic)");
  check(rounds >= 0 && rounds <= 10, "rounds", rounds, "in [0, 10] (0: automatic)");
  check(fine_full_stages >= 0 && fine_full_stages <= 16, "fine_full_stages", fine_full_stages,
        "in [0, 16] (0: none)");
  check(held_translation_near_m >= 0.0 && held_translation_near_m <= 1000.0,
        "held_translation_near_m", held_translation_near_m, "in [0, 1000] m (0: off)");
  check(held_translation_near_power > 0.0 && held_translation_near_power <= 4.0,
        "held_translation_near_power", held_translation_near_power, "in (0, 4]");
  check(hop_growth >= 1.0 && hop_growth <= 10.0, "hop_growth", hop_growth, "in [1, 10]");
  check(distinct_m >= 0.0 && std::isfinite(distinct_m), "distinct_m", distinct_m, ">= 0");
  check(distinct_rad >= 0.0 && std::isfinite(distinct_rad), "distinct_rad", distinct_rad, ">= 0");
}

void SolveOptions::validate() const {
  auto check = [](bool ok, const std::string& field, double value, const char* expected) {
    if (!ok) throw ConfigError(str("refine.", field, " = ", value, ", expected ", expected));
  };
  check(bound_translation_m > 0.0 && bound_translation_m <= 5.0, "bound_translation_m",
        bound_translation_m, "in (0, 5] m");
  check(bound_rotation_rad > 0.0 && bound_rotation_rad <= M_PI / 4, "bound_rotation_rad",
        bound_rotation_rad, "in (0, pi/4]");
  check(max_iterations_per_stage >= 1 && max_iterations_per_stage <= 1000,
        "max_iterations_per_stage", max_iterations_per_stage, "in [1, 1000]");
  check(threads >= 1, "threads", threads, ">= 1");
  tuning.validate();
  uncertainty.validate();
}

Score alignment_score(const std::vector<RefineFrame>& frames,
                      const geometry::Pose& T,
                      const SolveOptions& options,
                      const VisibilityOptions& visibility) {
  Score score;
  if (frames.empty()) return score;
  // Each frame's terms in parallel, scored where they are built (holding every frame's terms
  // at once, as frame_terms does, made the probes 1.7x slower); the sums in frame order.
  std::vector<double> frame_edges(frames.size()), frame_nids(frames.size());
  core::parallel_for(static_cast<int64_t>(frames.size()), options.threads, 1, [&](int64_t i) {
    const RefineFrame& f = frames[static_cast<size_t>(i)];
    const FrameTerms terms =
        build_terms(f, f.image.levels.back(), {T, T, options, visibility, true, true});
    frame_edges[static_cast<size_t>(i)] = edge_alignment(terms);
    frame_nids[static_cast<size_t>(i)] = nid(terms, options.tuning.nid_bins);
  });
  double edges = 0.0, nids = 0.0;
  for (size_t i = 0; i < frames.size(); ++i) {
    edges += frame_edges[i];
    nids += frame_nids[i];
  }
  score.edge_alignment = edges / static_cast<double>(frames.size());
  score.nid = nids / static_cast<double>(frames.size());
  switch (options.objective) {
    case Objective::kEdges:
      score.value = score.edge_alignment;
      break;
    case Objective::kNid:
      score.value = 1.0 - score.nid;
      break;
    case Objective::kBoth:
      score.value = 0.5 * (score.edge_alignment + 1.0 - score.nid);
      break;
  }
  return score;
}

namespace {

/// The coarse-to-fine stages from xi (in place) with one objective; the last stage's
/// covariance when asked for.
std::vector<StageReport> run_stages(const std::vector<RefineFrame>& frames,
                                    const geometry::Pose& T_start,
                                    SolveOptions options,
                                    Objective objective,
                                    const VisibilityOptions& visibility,
                                    double* xi,
                                    bool with_covariance,
                                    const RefineProgress& progress,
                                    Eigen::Matrix<double, 6, 6>* covariance,
                                    size_t first_stage = 0,
                                    size_t max_edge_samples = 0) {
  options.objective = objective;
  std::vector<StageReport> reports;
  const size_t levels = frames.front().image.levels.size();
  for (size_t s = std::min(first_stage, levels - 1); s < levels; ++s) {
    const geometry::Pose T_current = apply_update(Eigen::Map<const Vector6d>(xi), T_start);
    const std::vector<FrameTerms> terms =
        frame_terms(frames, s,
                    {T_start, T_current, options, visibility, uses_edges(objective),
                     uses_nid(objective), max_edge_samples});
    const bool last = s + 1 == levels;
    StageOutcome stage =
        solve_stage(terms, xi, options, static_cast<int>(s), with_covariance && last, progress);
    stage.report.edge_width_px = frames.front().image.levels[s].edge_width_px;
    reports.push_back(stage.report);
    if (with_covariance && last) *covariance = stage.covariance;
  }
  return reports;
}

/// `centre` moved by +-step_m along and +-step_rad about each camera axis, each point kept
/// within the bounds (a move that the bound leaves at the centre is left out); an axis whose
/// step is 0 is left out, and so are the translation axes when the translation is held.
std::vector<Vector6d> moved_along_axes(const Vector6d& centre,
                                       double step_m,
                                       double step_rad,
                                       const SolveOptions& options) {
  std::vector<Vector6d> points;
  for (int axis = options.estimate_translation ? 0 : 3; axis < 6; ++axis) {
    const double step = axis < 3 ? step_m : step_rad;
    const double bound = axis < 3 ? options.bound_translation_m : options.bound_rotation_rad;
    if (step <= 0.0) continue;
    for (const double sign : {-1.0, 1.0}) {
      Vector6d xi = centre;
      xi[axis] = std::clamp(centre[axis] + sign * step, -bound, bound);
      if (xi[axis] != centre[axis]) points.push_back(xi);
    }
  }
  return points;
}

/// The index of the first of the `count` finest of `levels` stages (0 when count covers them
/// all).
size_t first_of_finest(size_t levels, int count) {
  return levels - std::min<size_t>(levels, static_cast<size_t>(count));
}

/// The starting points of the edge search: the centre, and the centre turned by +-restart_rad
/// about each camera axis.
std::vector<Vector6d> restart_points(const Vector6d& centre, const SolveOptions& options) {
  std::vector<Vector6d> starts(1, centre);
  const auto turned = moved_along_axes(centre, 0.0, options.tuning.restart_rad, options);
  starts.insert(starts.end(), turned.begin(), turned.end());
  return starts;
}

/// The points the edge search hops to from its best result `centre` (SolveOptions::hops), at
/// each of the hop distances, nearest first.
std::vector<Vector6d> hop_points(const Vector6d& centre,
                                 const SolveOptions& options,
                                 double scale) {
  std::vector<Vector6d> points;
  if (!options.hops) return points;
  for (int k = 1; k <= options.tuning.hop_distances; ++k) {
    const auto moved = moved_along_axes(centre, k * scale * options.tuning.hop_m,
                                        k * scale * options.tuning.hop_rad, options);
    points.insert(points.end(), moved.begin(), moved.end());
  }
  return points;
}

/// Counts the solves of `stages` and their failures into `result`.
void tally_solves(const std::vector<StageReport>& stages, RefineResult* result) {
  for (const auto& s : stages) {
    ++result->solves;
    if (s.usable) continue;
    ++result->failed_solves;
    if (result->solve_failure.empty()) result->solve_failure = s.termination + ": " + s.message;
  }
}

/// The jackknife covariance of the update over the finest stage's terms at the result
/// (uncertainty.h); records its grouping into `u`.
Matrix6d jackknife_of(const std::vector<FrameTerms>& terms,
                      const Vector6d& update,
                      const SolveOptions& options,
                      int stage,
                      Uncertainty* u) {
  const GroupedTerms grouped = terms_without_each_group(terms, options.uncertainty);
  std::array<bool, 6> free{};
  for (size_t i = 0; i < 6; ++i) free[i] = i >= 3 || options.estimate_translation;
  // The groups in parallel, the threads shared among them; their steps in group order.
  const auto groups = static_cast<int64_t>(grouped.without_group.size());
  const int outer = static_cast<int>(std::clamp<int64_t>(groups, 1, options.threads));
  SolveOptions group_options = options;
  group_options.threads = std::max(1, options.threads / outer);
  std::vector<std::optional<Vector6d>> step_of(grouped.without_group.size());
  core::parallel_for(groups, outer, 1, [&](int64_t g) {
    const auto& kept = grouped.without_group[static_cast<size_t>(g)];
    const bool any = std::any_of(kept.begin(), kept.end(), [](const FrameTerms& t) {
      return !t.edge_points.empty() || t.nid_points.size() >= 2;
    });
    if (!any) return;  // the group held every residual
    if (!options.uncertainty.resolve) {
      step_of[static_cast<size_t>(g)] =
          gauss_newton_step(normal_equations(kept, update, group_options), free);
      return;
    }
    Vector6d xi = update;
    if (solve_stage(kept, xi.data(), group_options, stage, false, {}).report.usable) {
      step_of[static_cast<size_t>(g)] = xi - update;
    }
  });
  std::vector<Vector6d> steps;
  for (const auto& step : step_of) {
    if (step) steps.push_back(*step);
  }
  u->jackknife = true;
  u->grouping = grouped.grouping;
  u->groups = static_cast<int>(steps.size());
  return jackknife_covariance(steps);
}

/// With the translation held: the rotation's part from the start's translation uncertainty
/// (uncertainty.h), recorded and added in quadrature to the rotation's sigma.
void add_held_translation(const std::vector<FrameTerms>& terms,
                          const Vector6d& update,
                          const SolveOptions& options,
                          RefineResult* result) {
  const double sigma_t = options.uncertainty.held_translation_sigma_m;
  if (!(sigma_t > 0.0)) return;
  const Eigen::Vector3d held =
      held_translation_sigma(normal_equations(terms, update, options), sigma_t);
  result->uncertainty.held_translation_rotation_rad = held;
  result->uncertainty.held_translation_sigma_m = sigma_t;
  for (int i = 0; i < 3; ++i) {
    double& sigma = result->sigma_rotation_rad[i];
    sigma = std::isfinite(held[i]) ? std::hypot(sigma, held[i]) : NAN;
  }
}

/// The 1-sigma of the result (uncertainty.h): the jackknife's with the localisation floor;
/// not known for a kept start. With the translation held the translation's is not known, and the
/// rotation's includes the part of the start's translation uncertainty (add_held_translation).
void estimate_uncertainty(const std::vector<RefineFrame>& frames,
                          const geometry::Pose& T_start,
                          const Vector6d& update,
                          const Matrix6d& covariance,
                          const SolveOptions& options,
                          const VisibilityOptions& visibility,
                          RefineResult* result) {
  if (result->kept_start) return;
  const auto t0 = std::chrono::steady_clock::now();
  Uncertainty& u = result->uncertainty;
  u.covariance_translation_m = covariance.diagonal().head<3>().cwiseSqrt();
  u.covariance_rotation_rad = covariance.diagonal().tail<3>().cwiseSqrt();
  // The finest stage's terms at the result.
  const geometry::Pose T = apply_update(update, T_start);
  const std::vector<FrameTerms> terms =
      frame_terms(frames, frames.front().image.levels.size() - 1,
                  {T_start, T, options, visibility, uses_edges(options.objective),
                   uses_nid(options.objective)});
  if (options.uncertainty.jackknife) {
    const int stage = static_cast<int>(frames.front().image.levels.size()) - 1;
    const Matrix6d jack = jackknife_of(terms, update, options, stage, &u);
    u.jackknife_translation_m = jack.diagonal().head<3>().cwiseSqrt();
    u.jackknife_rotation_rad = jack.diagonal().tail<3>().cwiseSqrt();
  }
  const LocalisationFloor floor = localisation_floor(terms, options.uncertainty.rotation_floor_px,
                                                     options.uncertainty.translation_floor_px);
  u.floor_translation_m = floor.translation_m;
  u.floor_rotation_rad = floor.rotation_rad;
  u.edge_range_m = floor.range_m;
  u.translation_range_m = floor.translation_range_m;
  if (!options.estimate_translation) {
    u.covariance_translation_m = u.jackknife_translation_m = Eigen::Vector3d::Constant(NAN);
    u.held_translation_rad_per_m = floor.range_m > 0.0 ? 1.0 / floor.range_m : 0.0;
  }
  result->sigma_translation_m =
      combined_sigma(u.covariance_translation_m, u.jackknife_translation_m, floor.translation_m);
  result->sigma_rotation_rad =
      combined_sigma(u.covariance_rotation_rad, u.jackknife_rotation_rad, floor.rotation_rad);
  if (!options.estimate_translation) add_held_translation(terms, update, options, result);
  u.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// An undetermined pose: the start is the result, with its score and no sigma.
void keep_the_start(const geometry::Pose& T_start, RefineResult* result) {
  result->T_cam_lidar = T_start;
  result->score_after = result->score_before;
  result->sigma_translation_m = result->sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
}

/// Tests whether the frames determine the refined pose (determinacy.h); where they do not, the
/// start is the result.
void check_determinacy(const std::vector<RefineFrame>& frames,
                       const geometry::Pose& T_start,
                       const Vector6d& update,
                       const SolveOptions& options,
                       const VisibilityOptions& visibility,
                       RefineResult* result) {
  const DeterminacyOptions& o = options.determinacy;
  if (!o.enabled || result->kept_start) return;
  const auto t0 = std::chrono::steady_clock::now();
  Vector6d bounds;
  const double probe_t = std::max(options.bound_translation_m, o.probe_t_m);
  const double probe_r = std::max(options.bound_rotation_rad, o.probe_deg * M_PI / 180.0);
  bounds << Eigen::Vector3d::Constant(options.estimate_translation ? probe_t : 0.0),
      Eigen::Vector3d::Constant(probe_r);
  const auto score_of = [&](const Vector6d& xi) {
    return alignment_score(frames, apply_update(xi, T_start), options, visibility).value;
  };
  const std::vector<double> probes = probe_scores(update, bounds, o.probes, score_of);
  const int64_t edges = result->stages.empty() ? 0 : result->stages.back().edge_samples;
  result->determinacy =
      assess_determinacy(update, result->score_refined.value, edges, uses_edges(options.objective),
                         probes, result->optima, o);
  result->determinacy_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!result->determinacy.determined) keep_the_start(T_start, result);
}

/// With the translation held, a rotation correction within its 1-sigma's
/// DeterminacyOptions::min_correction_sigma is not taken (determinacy.h, test 4): the start is
/// the result, and the pose undetermined.
void check_significance(const geometry::Pose& T_start,
                        const Vector6d& update,
                        const SolveOptions& options,
                        RefineResult* result) {
  if (options.estimate_translation || !options.determinacy.enabled || result->kept_start) return;
  assess_significance(update.tail<3>(), result->sigma_rotation_rad, options.determinacy,
                      &result->determinacy);
  if (!result->determinacy.determined) keep_the_start(T_start, result);
}

/// A search's outcome (one edge search, one full-objective run, or a round's best): the update,
/// its score, the stages that reached it and the covariance of its last stage.
struct Candidate {
  Vector6d xi = Vector6d::Zero();
  Score score;
  std::vector<StageReport> stages;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Constant(NAN);
};

bool by_score(const Candidate& a, const Candidate& b) { return a.score.value > b.score.value; }

/// The search of refine_extrinsic (refiner.h): rounds of edge searches from several starts and
/// hops, then the chosen objective from their best distinct results. Every update is one of
/// T_start, so that the bounds stay those of the start; solves, optima and times are tallied
/// into the result.
class Search {
 public:
  Search(const std::vector<RefineFrame>& frames,
         const geometry::Pose& T_start,
         const SolveOptions& options,
         const VisibilityOptions& visibility,
         const RefineProgress& progress,
         RefineResult* result)
      : frames_(frames),
        T_start_(T_start),
        options_(options),
        visibility_(visibility),
        progress_(progress),
        result_(*result) {}

  /// One round centred on `centre`, its hops `hop_scale` times hop_m / hop_rad.
  Candidate round(const Vector6d& centre, double hop_scale) {
    std::vector<Candidate> candidates;  // the edge search's results, best first
    if (result_.edge_search) candidates = edge_search(centre, hop_scale);
    if (options_.objective == Objective::kEdges) return candidates.front();
    return full_runs(candidates, centre);
  }

 private:
  Score score_of(const Vector6d& xi) const {
    return alignment_score(frames_, apply_update(xi, T_start_), options_, visibility_);
  }

  /// One edge search from xi over the stages from `first` on, after the `earlier` stages.
  Candidate search_from(const Vector6d& xi, size_t first, const std::vector<StageReport>& earlier) {
    Candidate c{xi, Score{}, earlier};
    const bool last_pass = options_.objective == Objective::kEdges;
    // Thinned where the full objective follows (SolveTuning::search_edge_samples).
    const size_t thin = last_pass ? 0 : static_cast<size_t>(options_.tuning.search_edge_samples);
    const auto stages = run_stages(frames_, T_start_, options_, Objective::kEdges, visibility_,
                                   c.xi.data(), last_pass, progress_, &c.covariance, first, thin);
    tally_solves(stages, &result_);
    c.stages.insert(c.stages.end(), stages.begin(), stages.end());
    c.score = score_of(c.xi);
    result_.optima.push_back({c.xi, c.score.value});
    ++result_.restarts;
    return c;
  }

  /// The edge alignment is cheap: it is searched from the centre and the centre turned about
  /// each axis, then from hops around the best result over the finest stages (a hop's stage
  /// list starts with the coarse stages of the result it hopped from). Best first.
  std::vector<Candidate> edge_search(const Vector6d& centre, double hop_scale) {
    const auto start = std::chrono::steady_clock::now();
    std::vector<Candidate> candidates;
    for (const Vector6d& xi : restart_points(centre, options_)) {
      candidates.push_back(search_from(xi, 0, {}));
    }
    std::stable_sort(candidates.begin(), candidates.end(), by_score);
    const size_t first =
        first_of_finest(frames_.front().image.levels.size(), options_.tuning.hop_stages);
    const Candidate best = candidates.front();
    const std::vector<StageReport> coarse(best.stages.begin(),
                                          best.stages.begin() + static_cast<std::ptrdiff_t>(first));
    for (const Vector6d& point : hop_points(best.xi, options_, hop_scale)) {
      candidates.push_back(search_from(point, first, coarse));
    }
    std::stable_sort(candidates.begin(), candidates.end(), by_score);
    result_.search_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return candidates;
  }

  /// The starts of the full objective: the best distinct edge results (or the centre).
  std::vector<Vector6d> full_starts(const std::vector<Candidate>& candidates,
                                    const Vector6d& centre) const {
    const int wanted = options_.tuning.full_candidates > 0 ? options_.tuning.full_candidates
                       : frames_.size() < kFewFrames       ? 3
                                                           : 1;
    std::vector<Vector6d> from;
    for (const auto& c : candidates) {
      if (static_cast<int>(from.size()) >= wanted) break;
      const bool distinct = std::none_of(from.begin(), from.end(), [&](const Vector6d& f) {
        const Vector6d d = c.xi - f;
        return d.head<3>().norm() <= options_.tuning.distinct_m &&
               d.tail<3>().norm() <= options_.tuning.distinct_rad;
      });
      if (distinct) from.push_back(c.xi);
    }
    if (from.empty()) from.push_back(centre);
    return from;
  }

  /// The chosen objective from each start over all stages, and over the finest ones alone
  /// (SolveTuning::fine_full_stages); the run that scores best, with its last covariance.
  Candidate full_runs(const std::vector<Candidate>& candidates, const Vector6d& centre) {
    std::vector<size_t> first_stages = {0};
    const size_t fine_first =
        first_of_finest(frames_.front().image.levels.size(), options_.tuning.fine_full_stages);
    if (options_.tuning.fine_full_stages > 0 && fine_first > 0 && !candidates.empty()) {
      first_stages.push_back(fine_first);
    }
    const auto start = std::chrono::steady_clock::now();
    Candidate best;
    best.score.value = -1.0;
    for (const Vector6d& xi : full_starts(candidates, centre)) {
      for (const size_t first : first_stages) {
        Candidate c{xi, Score{}, {}};
        c.stages = run_stages(frames_, T_start_, options_, options_.objective, visibility_,
                              c.xi.data(), true, progress_, &c.covariance, first);
        tally_solves(c.stages, &result_);
        c.score = score_of(c.xi);
        result_.optima.push_back({c.xi, c.score.value});
        ++result_.full_runs;
        if (c.score.value > best.score.value) best = std::move(c);
      }
    }
    result_.full_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return best;
  }

  const std::vector<RefineFrame>& frames_;
  const geometry::Pose& T_start_;
  const SolveOptions& options_;
  const VisibilityOptions& visibility_;
  const RefineProgress& progress_;
  RefineResult& result_;
};

/// Takes the search's chosen candidate into `result`: the estimate, whether it is kept, whether
/// the frames determine it and, where they do, its uncertainty.
void take_candidate(const std::vector<RefineFrame>& frames,
                    const geometry::Pose& T_start,
                    const Candidate& chosen,
                    const SolveOptions& options,
                    const VisibilityOptions& visibility,
                    RefineResult* result) {
  const Vector6d& update = chosen.xi;
  result->stages = chosen.stages;
  result->score_refined = chosen.score;
  result->T_refined = apply_update(update, T_start);
  for (int i = 0; i < 6; ++i) {
    const double bound = i < 3 ? options.bound_translation_m : options.bound_rotation_rad;
    if (std::fabs(update[i]) >= bound * (1.0 - 1e-6)) result->at_bound = true;
  }
  result->kept_start = result->score_refined.value < result->score_before.value;
  result->T_cam_lidar = result->kept_start ? T_start : result->T_refined;
  result->score_after = result->kept_start ? result->score_before : result->score_refined;
  check_determinacy(frames, T_start, update, options, visibility, result);
  // A kept start or an undetermined pose has no uncertainty: its jackknife is not run.
  if (result->determinacy.determined) {
    estimate_uncertainty(frames, T_start, update, chosen.covariance, options, visibility, result);
    check_significance(T_start, update, options, result);
  }
}

}  // namespace

RefineResult refine_extrinsic(const std::vector<RefineFrame>& frames,
                              const geometry::Pose& T_start,
                              const SolveOptions& options,
                              const VisibilityOptions& visibility,
                              const RefineProgress& progress) {
  options.validate();
  visibility.validate();
  CALIBFORMER_CHECK(!frames.empty(), "refine_extrinsic: no frames");
  RefineResult result;
  result.T_start = T_start;
  result.score_before = alignment_score(frames, T_start, options, visibility);
  // `both` without an edge sample in view (a scan without depth steps, say) is NID alone;
  // `edges` goes on to fail naming the missing terms.
  result.edge_search =
      options.objective == Objective::kEdges ||
      (uses_edges(options.objective) && edge_samples_in_view(frames, T_start, options, visibility));
  Search search(frames, T_start, options, visibility, progress, &result);
  // Each round is centred on the previous one's result, its hops hop_growth times as far,
  // while a round raises the score (SolveTuning::rounds).
  const int rounds = options.tuning.rounds > 0    ? options.tuning.rounds
                     : frames.size() < kFewFrames ? 2
                                                  : 1;
  Candidate chosen = search.round(Vector6d::Zero(), 1.0);
  result.rounds = 1;
  while (result.rounds < rounds) {
    Candidate next = search.round(chosen.xi, std::pow(options.tuning.hop_growth, result.rounds));
    ++result.rounds;
    if (next.score.value <= chosen.score.value) break;
    chosen = std::move(next);
  }
  take_candidate(frames, T_start, chosen, options, visibility, &result);
  return result;
}

}  // namespace calibformer::refine
