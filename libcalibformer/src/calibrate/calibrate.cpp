#include "calibformer/calibrate/calibrate.h"


#include <c10/util/StringUtil.h>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "calibformer/dataset/scan_tensor.h"
#include "calibformer/core/error.h"
#include "calibformer/dataset/network_input.h"
#include "calibformer/dataset/sample.h"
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
  return a.pad_width == b.pad_width && a.pad_height == b.pad_height &&
         a.net_width == b.net_width && a.net_height == b.net_height &&
         a.max_depth_m == b.max_depth_m;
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
      frames.push_back(inference::load_network_frame(image, scan, static_cast<uint64_t>(i), device));
    } catch (const Error& e) {
      throw FormatError(c10::str("frame ", s.name, ": ", e.what()));
    }
  }
  return frames;
}

/// Margin on the training range: a start at the range's corner needs a correction of the whole
/// range on every axis, and a network overshoots; a diverged one is far beyond (metres).
constexpr double kTrainingRangeMargin = 1.5;

/// The per-axis update from T_before to the stage's estimate lies beyond 1.5 times the range the
/// checkpoint was trained for: no network can have measured it, whatever the score says (far
/// from the truth the score is not monotonic). Returns the reason, or "" when it lies within.
std::string beyond_training_range(const StageOutcome& stage, const geometry::Pose& T_before,
                                  const config::DataConfig& trained) {
  const refine::Vector6d xi = refine::update_between(stage.T_estimate, T_before);
  const double max_t = kTrainingRangeMargin * trained.max_translation_m,
               max_r = kTrainingRangeMargin * trained.max_rotation_deg * M_PI / 180.0;
  if (xi.head<3>().cwiseAbs().maxCoeff() <= max_t && xi.tail<3>().cwiseAbs().maxCoeff() <= max_r) {
    return "";
  }
  return c10::str(stage.name, " moves the estimate by up to ",
                  xi.head<3>().cwiseAbs().maxCoeff() * 100, " cm / ",
                  xi.tail<3>().cwiseAbs().maxCoeff() * 180 / M_PI,
                  " deg per axis, beyond 1.5 times the +-", trained.max_translation_m * 100,
                  " cm / +-", trained.max_rotation_deg,
                  " deg its checkpoint was trained for: its estimate is not taken");
}

/// Keeps `stage` when it scores at least as well as the estimate it started from.
void decide(StageOutcome& stage, const geometry::Pose& T_before, const refine::Score& before,
            CalibrateResult& result) {
  stage.kept_previous = stage.score.value < before.value;
  stage.T_after = stage.kept_previous ? T_before : stage.T_estimate;
  if (stage.kept_previous) {
    result.warnings.push_back(c10::str(stage.name, " scores ", stage.score.value, ", worse than ",
                                       before.value, " before it: its estimate is not taken"));
  }
}
}  // namespace

geometry::InputGeometry cascade_input(const std::vector<model::TrainedModel>& stages) {
  TORCH_CHECK(!stages.empty(), "cascade_input: no network stage");
  const auto first = dataset::input_geometry(stages.front().config.input);
  for (size_t i = 1; i < stages.size(); ++i) {
    const auto g = dataset::input_geometry(stages[i].config.input);
    if (!same_input(g, first)) {
      throw ConfigError(c10::str(
          "--checkpoint: stage ", i + 1, " (", stages[i].path.string(), ") takes input ",
          input_text(g), ", stage 1 (", stages.front().path.string(), ") takes ",
          input_text(first), "; the stages of a cascade must share one input geometry"));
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
    StageOutcome run;
    run.name = origin.name;
    // An undetermined refinement (refine/determinacy.h) stands for its origin, unmoved.
    const refine::RefineResult& r = out.results.back();
    const bool determined = r.determinacy.determined;
    run.T_estimate = run.T_after = determined ? r.T_refined : origin.T;
    run.score = determined ? r.score_refined : r.score_before;
    run.seconds = seconds_since(t0);
    out.runs.push_back(std::move(run));
    if (out.runs.back().score.value > out.runs[out.best].score.value) {
      out.best = out.runs.size() - 1;
    }
  }
  return out;
}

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
  const auto score_of = [&](const geometry::Pose& T) {
    return refine::alignment_score(frames, T, options.solve, options.visibility);
  };
  const auto report = [&](const std::string& stage, int64_t done, int64_t total) {
    if (progress) progress(stage, done, total);
  };
  CalibrateResult result;
  StageOutcome start;
  start.name = "start";
  start.T_estimate = start.T_after = T_start;
  start.score = score_of(T_start);
  result.stages.push_back(start);
  geometry::Pose T = T_start;
  refine::Score score = start.score;

  const auto input = stages.empty() ? geometry::InputGeometry{} : cascade_input(stages);
  const auto network_frames =
      stages.empty() ? std::vector<inference::NetworkFrame>{}
                     : load_frames(sources, camera, input, options.network.device);
  const auto n = static_cast<int64_t>(network_frames.size());
  FusionResult last_fusion;
  bool network_taken = false;
  for (size_t k = 0; k < stages.size(); ++k) {
    const auto t0 = Clock::now();
    const std::string label = c10::str("network ", k + 1);
    inference::NetworkStage stage(stages[k].net, options.network);
    StageOutcome net;
    net.name = label;
    net.checkpoint = stages[k].path.string();
    for (int64_t begin = 0; begin < n; begin += options.batch_size) {
      const int64_t end = std::min(n, begin + options.batch_size);
      const std::vector<inference::NetworkFrame> batch(network_frames.begin() + begin,
                                            network_frames.begin() + end);
      const auto estimates =
          stage.run(batch, std::vector<geometry::Pose>(batch.size(), T), nullptr);
      for (const auto& e : estimates) {
        net.frame_estimates.push_back(e.T_est);
        net.frame_passes.push_back(e.passes);
      }
      report(label, end, n);
    }
    net.T_estimate = geometry::average_poses(net.frame_estimates);
    net.T_after = T;  // the fused estimate below is what goes on
    net.score = score_of(net.T_estimate);
    net.seconds = seconds_since(t0);

    const auto t1 = Clock::now();
    StageOutcome fused;
    fused.name = c10::str("fusion ", k + 1);
    last_fusion = fuse_estimates(net.frame_estimates, options.fusion);
    fused.T_estimate = last_fusion.T;
    fused.spread_translation_m = net.spread_translation_m = last_fusion.spread_translation_m;
    fused.spread_rotation_rad = net.spread_rotation_rad = last_fusion.spread_rotation_rad;
    for (size_t i = 0; i < sources.size(); ++i) {
      if (last_fusion.outlier[i]) fused.outlier_frames.push_back(sources[i].name);
    }
    fused.score = score_of(fused.T_estimate);
    decide(fused, T, score, result);
    if (const auto why = beyond_training_range(fused, T, stages[k].config.data); !why.empty()) {
      result.warnings.push_back(why);
      fused.kept_previous = true;
      fused.T_after = T;
    }
    fused.seconds = seconds_since(t1);
    result.stages.push_back(net);
    result.stages.push_back(fused);
    if (!fused.kept_previous) {
      T = fused.T_after;
      score = fused.score;
      network_taken = true;
      // The standard error of the fused mean; unknown from a single inlier.
      const auto standard_error = [&](const Eigen::Vector3d& spread) -> Eigen::Vector3d {
        if (last_fusion.inliers <= 1) return Eigen::Vector3d::Constant(NAN);
        return spread / std::sqrt(static_cast<double>(last_fusion.inliers));
      };
      result.sigma_translation_m = standard_error(last_fusion.spread_translation_m);
      result.sigma_rotation_rad = standard_error(last_fusion.spread_rotation_rad);
    }
  }
  if (options.refine) {
    // From the network's estimate and, when the network moved it, from the start as well: far
    // out the network can lead the refinement into another optimum that still scores better
    // than the start, so each origin is refined and the better refined score is taken.
    std::vector<Origin> origins = {{"refine", T}};
    if (network_taken) origins.push_back({"refine from start", T_start});
    RefinedOrigins refined = refine_from_origins(frames, origins, options, progress);
    for (size_t i = 0; i < refined.runs.size(); ++i) {
      StageOutcome& run = refined.runs[i];
      if (i == refined.best) {
        decide(run, T, score, result);
        continue;
      }
      run.kept_previous = true;
      run.T_after = T;
      const StageOutcome& best = refined.runs[refined.best];
      result.warnings.push_back(c10::str(run.name, " scores ", run.score.value, ", below ",
                                         best.name, "'s ", best.score.value,
                                         ": its estimate is not taken"));
    }
    T = refined.runs[refined.best].T_after;
    for (auto& run : refined.runs) result.stages.push_back(std::move(run));
    refine::RefineResult& r = refined.results[refined.best];
    if (!refined.runs[refined.best].kept_previous) {
      // A held translation is the previous stage's, and so is its uncertainty.
      if (r.sigma_translation_m.allFinite()) result.sigma_translation_m = r.sigma_translation_m;
      result.sigma_rotation_rad = r.sigma_rotation_rad;
    }
    result.refinement = std::move(r);
  }
  result.T_cam_lidar = T;
  return result;
}

}  // namespace calibformer::calibrate
