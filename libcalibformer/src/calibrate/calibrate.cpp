#include "calibformer/calibrate/calibrate.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/sample.h"
#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/refine/update.h"

namespace calibformer::calibrate {
namespace {
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string input_text(const geometry::InputGeometry& g) {
  return c10::str(g.net_width, "x", g.net_height, " from ", g.pad_width, "x", g.pad_height,
                  ", max depth ", g.max_depth_m, " m");
}

bool same_input(const geometry::InputGeometry& a, const geometry::InputGeometry& b) {
  return a.pad_width == b.pad_width && a.pad_height == b.pad_height && a.net_width == b.net_width &&
         a.net_height == b.net_height && a.max_depth_m == b.max_depth_m;
}

/// The network inputs of every frame (read once, shared by the stages).
std::vector<inference::NetworkFrame> load_frames(const std::vector<refine::FrameSource>& sources,
                                                 const camera::Camera& camera,
                                                 const geometry::InputGeometry& input,
                                                 const torch::Device& device) {
  std::vector<inference::NetworkFrame> frames;
  frames.reserve(sources.size());
  for (size_t i = 0; i < sources.size(); ++i) {
    const auto& s = sources[i];
    try {
      const auto image = dataset::read_network_image(s.image, camera, input);
      const auto scan = dataset::points_tensor(refine::read_source_scan(s, s.cloud));
      frames.push_back(
          inference::load_network_frame(image, scan, static_cast<uint64_t>(i), device));
    } catch (const Error& e) {
      throw FormatError(c10::str("frame ", s.name, ": ", e.what()));
    }
  }
  return frames;
}

/// Margin on the training range: a start at the range's corner needs a correction of the whole
/// range on every axis, and a network overshoots; a diverged one is far beyond (metres).
constexpr double kTrainingRangeMargin = 1.5;

/// The estimate that goes on, and its score.
struct Current {
  geometry::Pose T;
  refine::Score score;
};

using ScoreOf = std::function<refine::Score(const geometry::Pose&)>;

/// Records `acceptance` on `stage`: what goes on after it, and the warnings of a refusal.
void apply(const Acceptance& acceptance,
           StageOutcome& stage,
           const geometry::Pose& T_before,
           CalibrateResult& result) {
  stage.kept_previous = !acceptance.taken;
  stage.T_after = acceptance.taken ? stage.T_estimate : T_before;
  for (const auto& reason : acceptance.reasons) result.warnings.push_back(reason);
}

/// The network stage: the per-frame estimates from `T`, in batches, and their plain mean.
StageOutcome run_network(model::TrainedModel& trained,
                         size_t k,
                         const std::vector<inference::NetworkFrame>& frames,
                         const geometry::Pose& T,
                         const CalibrateOptions& options,
                         const CalibrateProgress& progress) {
  const auto t0 = Clock::now();
  inference::NetworkStage stage(trained.net, options.network);
  StageOutcome net;
  net.name = c10::str("network ", k + 1);
  net.checkpoint = trained.path.string();
  const auto n = static_cast<int64_t>(frames.size());
  for (int64_t begin = 0; begin < n; begin += options.batch_size) {
    const int64_t end = std::min(n, begin + options.batch_size);
    const std::vector<inference::NetworkFrame> batch(frames.begin() + begin, frames.begin() + end);
    const auto estimates = stage.run(batch, std::vector<geometry::Pose>(batch.size(), T), nullptr);
    for (const auto& e : estimates) {
      net.frame_estimates.push_back(e.T_est);
      net.frame_passes.push_back(e.passes);
    }
    if (progress) progress(net.name, end, n);
  }
  net.T_estimate = geometry::average_poses(net.frame_estimates);
  net.T_after = T;  // the fused estimate is what goes on
  net.seconds = seconds_since(t0);
  return net;
}

/// The fusion of a network stage's frame estimates, judged against `current`.
StageOutcome fuse_stage(StageOutcome& net,
                        size_t k,
                        const std::vector<refine::FrameSource>& sources,
                        const Current& current,
                        const config::DataConfig& trained,
                        const ScoreOf& score_of,
                        const CalibrateOptions& options,
                        FusionResult& fusion,
                        CalibrateResult& result) {
  const auto t0 = Clock::now();
  StageOutcome fused;
  fused.name = c10::str("fusion ", k + 1);
  fusion = fuse_estimates(net.frame_estimates, options.fusion);
  fused.T_estimate = fusion.T;
  fused.spread_translation_m = net.spread_translation_m = fusion.spread_translation_m;
  fused.spread_rotation_rad = net.spread_rotation_rad = fusion.spread_rotation_rad;
  for (size_t i = 0; i < sources.size(); ++i) {
    if (fusion.outlier[i]) fused.outlier_frames.push_back(sources[i].name);
  }
  fused.score = score_of(fused.T_estimate);
  apply(accept_stage(fused.name, fused.score.value, current.score.value,
                     beyond_training_range(fused, current.T, trained)),
        fused, current.T, result);
  fused.seconds = seconds_since(t0);
  return fused;
}
}  // namespace

geometry::InputGeometry cascade_input(const std::vector<model::TrainedModel>& stages) {
  TORCH_CHECK(!stages.empty(), "cascade_input: no network stage");
  const auto first = dataset::input_geometry(stages.front().config.input);
  for (size_t i = 1; i < stages.size(); ++i) {
    const auto g = dataset::input_geometry(stages[i].config.input);
    if (!same_input(g, first)) {
      throw ConfigError(c10::str("--checkpoint: stage ", i + 1, " (", stages[i].path.string(),
                                 ") takes input ", input_text(g), ", stage 1 (",
                                 stages.front().path.string(), ") takes ", input_text(first),
                                 "; the stages of a cascade must share one input geometry"));
    }
  }
  return first;
}

void CalibrateOptions::validate() const {
  network.validate();
  if (batch_size <= 0) {
    throw ConfigError(c10::str("calibrate batch size ", batch_size, ", expected > 0"));
  }
  fusion.validate();
  solve.validate();
}

bool is_refine_stage(const std::string& name) { return name.rfind("refine", 0) == 0; }

std::string beyond_training_range(const StageOutcome& stage,
                                  const geometry::Pose& T_before,
                                  const config::DataConfig& trained) {
  const refine::Vector6d xi = refine::update_between(stage.T_estimate, T_before);
  const double max_t = kTrainingRangeMargin * trained.max_translation_m,
               max_r = kTrainingRangeMargin * trained.max_rotation_deg * M_PI / 180.0;
  if (xi.head<3>().cwiseAbs().maxCoeff() <= max_t && xi.tail<3>().cwiseAbs().maxCoeff() <= max_r) {
    return "";
  }
  return c10::str(
      stage.name, " moves the estimate by up to ", xi.head<3>().cwiseAbs().maxCoeff() * 100,
      " cm / ", xi.tail<3>().cwiseAbs().maxCoeff() * 180 / M_PI,
      " deg per axis, beyond 1.5 times the +-", trained.max_translation_m * 100, " cm / +-",
      trained.max_rotation_deg, " deg its checkpoint was trained for: its estimate is not taken");
}

Acceptance accept_stage(const std::string& name,
                        double score,
                        double current,
                        const std::string& beyond_range) {
  Acceptance a;
  if (score < current) {
    a.reasons.push_back(c10::str(name, " scores ", score, ", worse than ", current,
                                 " before it: its estimate is not taken"));
  }
  if (!beyond_range.empty()) a.reasons.push_back(beyond_range);
  a.taken = a.reasons.empty();
  return a;
}

size_t best_refinement(const std::vector<StageOutcome>& runs) {
  TORCH_CHECK(!runs.empty(), "best_refinement: no refinement");
  size_t best = 0;
  for (size_t i = 1; i < runs.size(); ++i) {
    if (runs[i].score.value > runs[best].score.value) best = i;
  }
  return best;
}

std::vector<Acceptance> accept_refinements(const std::vector<StageOutcome>& runs, double current) {
  const size_t best = best_refinement(runs);
  std::vector<Acceptance> out;
  for (size_t i = 0; i < runs.size(); ++i) {
    if (i == best) {
      out.push_back(accept_stage(runs[i].name, runs[i].score.value, current));
      continue;
    }
    Acceptance below;
    below.taken = false;
    below.reasons.push_back(c10::str(runs[i].name, " scores ", runs[i].score.value, ", below ",
                                     runs[best].name, "'s ", runs[best].score.value,
                                     ": its estimate is not taken"));
    out.push_back(below);
  }
  return out;
}

StageOutcome refinement_outcome(const Origin& origin, const refine::RefineResult& r) {
  StageOutcome run;
  run.name = origin.name;
  run.origin = origin.from;
  // An undetermined refinement (refine/determinacy.h) stands for its origin, unmoved.
  const bool determined = r.determinacy.determined;
  run.T_estimate = run.T_after = determined ? r.T_refined : origin.T;
  run.score = determined ? r.score_refined : r.score_before;
  return run;
}

RefinedOrigins refine_from_origins(const std::vector<refine::RefineFrame>& frames,
                                   const std::vector<Origin>& origins,
                                   const CalibrateOptions& options,
                                   const CalibrateProgress& progress) {
  TORCH_CHECK(!origins.empty(), "refine_from_origins: no origin");
  const int64_t per_stage = options.solve.max_iterations_per_stage;
  RefinedOrigins out;
  for (const auto& origin : origins) {
    const auto t0 = Clock::now();
    out.results.push_back(refine::refine_extrinsic(
        frames, origin.T, options.solve, options.visibility, [&](int stage, int iteration) {
          if (progress) {
            progress(origin.name, std::min<int64_t>(per_stage * 4, stage * per_stage + iteration),
                     per_stage * 4);
          }
        }));
    out.runs.push_back(refinement_outcome(origin, out.results.back()));
    out.runs.back().seconds = seconds_since(t0);
  }
  out.best = best_refinement(out.runs);
  return out;
}

namespace {
/// The network cascade: each stage's per-frame estimates from the current estimate, fused and
/// judged. Returns the name of the last fused estimate taken, "" when none was.
std::string network_stages(std::vector<model::TrainedModel>& stages,
                           const std::vector<refine::FrameSource>& sources,
                           const camera::Camera& camera,
                           const ScoreOf& score_of,
                           const CalibrateOptions& options,
                           const CalibrateProgress& progress,
                           Current& current,
                           CalibrateResult& result) {
  if (stages.empty()) return "";
  const auto network_frames =
      load_frames(sources, camera, cascade_input(stages), options.network.device);
  std::string taken;
  for (size_t k = 0; k < stages.size(); ++k) {
    StageOutcome net = run_network(stages[k], k, network_frames, current.T, options, progress);
    net.score = score_of(net.T_estimate);
    FusionResult fusion;
    StageOutcome fused = fuse_stage(net, k, sources, current, stages[k].config.data, score_of,
                                    options, fusion, result);
    result.stages.push_back(net);
    result.stages.push_back(fused);
    if (fused.kept_previous) continue;
    current = {fused.T_after, fused.score};
    taken = fused.name;
    // The standard error of the fused mean; unknown from a single inlier.
    const auto standard_error = [&](const Eigen::Vector3d& spread) -> Eigen::Vector3d {
      if (fusion.inliers <= 1) return Eigen::Vector3d::Constant(NAN);
      return spread / std::sqrt(static_cast<double>(fusion.inliers));
    };
    result.sigma_translation_m = standard_error(fusion.spread_translation_m);
    result.sigma_rotation_rad = standard_error(fusion.spread_rotation_rad);
  }
  return taken;
}

/// The refinement from the current estimate and, when the network moved it, from the start as
/// well: far out the network can lead the refinement into another optimum that still scores
/// better than the start, so each origin is refined and the better refined score is taken.
void refinement_stage(const std::vector<refine::RefineFrame>& frames,
                      const StageOutcome& start,
                      const std::string& network_taken,
                      const CalibrateOptions& options,
                      const CalibrateProgress& progress,
                      Current& current,
                      CalibrateResult& result) {
  std::vector<Origin> origins = {
      {"refine", current.T, network_taken.empty() ? "start" : network_taken}};
  if (!network_taken.empty()) origins.push_back({"refine from start", start.T_estimate, "start"});
  RefinedOrigins refined = refine_from_origins(frames, origins, options, progress);
  const auto acceptances = accept_refinements(refined.runs, current.score.value);
  for (size_t i = 0; i < refined.runs.size(); ++i) {
    apply(acceptances[i], refined.runs[i], current.T, result);
  }
  const StageOutcome& best = refined.runs[refined.best];
  current.T = best.T_after;
  refine::RefineResult& r = refined.results[refined.best];
  if (!best.kept_previous) {
    // A held translation is the previous stage's, and so is its uncertainty.
    if (r.sigma_translation_m.allFinite()) result.sigma_translation_m = r.sigma_translation_m;
    result.sigma_rotation_rad = r.sigma_rotation_rad;
  }
  for (auto& run : refined.runs) result.stages.push_back(std::move(run));
  result.refinement = std::move(r);
}
}  // namespace

CalibrateResult calibrate_extrinsic(std::vector<model::TrainedModel>& stages,
                                    const std::vector<refine::FrameSource>& sources,
                                    const std::vector<refine::RefineFrame>& frames,
                                    const camera::Camera& camera,
                                    const geometry::Pose& T_start,
                                    const CalibrateOptions& options,
                                    const CalibrateProgress& progress) {
  options.validate();
  TORCH_CHECK(sources.size() == frames.size() && !frames.empty(),
              "calibrate_extrinsic: expected one source per prepared frame, got ", sources.size(),
              " and ", frames.size());
  const ScoreOf score_of = [&](const geometry::Pose& T) {
    return refine::alignment_score(frames, T, options.solve, options.visibility);
  };
  CalibrateResult result;
  StageOutcome start;
  start.name = "start";
  start.T_estimate = start.T_after = T_start;
  start.score = score_of(T_start);
  result.stages.push_back(start);
  Current current{T_start, start.score};
  const std::string network_taken =
      network_stages(stages, sources, camera, score_of, options, progress, current, result);
  if (options.refine) {
    refinement_stage(frames, start, network_taken, options, progress, current, result);
  }
  result.T_cam_lidar = current.T;
  return result;
}

}  // namespace calibformer::calibrate
