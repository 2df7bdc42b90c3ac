#pragma once
/// @file The calibration pipeline (docs/calibrate.md): from a starting extrinsic and a drive, the
/// network cascade per frame (each checkpoint a stage, iterated to convergence), a robust fusion
/// of the frames' estimates, the geometric refinement from the fused estimate (and, when the
/// network moved the estimate, from the start too: the refined result that scores better is
/// taken), and the alignment score (no ground truth) after every stage. A stage whose score is
/// worse than the estimate it started from is not taken: the better estimate goes on, with a
/// warning; nor is a network stage's fused estimate that moves the estimate further, on some
/// axis, than 1.5 times the range its checkpoint was trained for. Nothing here reads the truth;
/// callers score against it.
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calibformer/calibrate/fusion.h"
#include "calibformer/inference/network_stage.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/model/weights.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/refiner.h"

namespace calibformer::calibrate {

/// The network stages share one input geometry; a checkpoint that differs is refused.
/// @throws ConfigError naming both checkpoints and their input sizes.
geometry::InputGeometry cascade_input(const std::vector<model::TrainedModel>& stages);

struct CalibrateOptions {
  /// Per network stage: passes until the update is below 0.5 cm and 0.05 deg, at most 5.
  inference::NetworkStageOptions network = [] {
    inference::NetworkStageOptions o;
    o.iterations = 5;
    o.min_update_m = 0.005;
    o.min_update_rad = 0.05 * M_PI / 180.0;
    return o;
  }();
  int64_t batch_size = 8;  ///< frames per forward pass
  FusionOptions fusion;
  bool refine = true;          ///< run the geometric refinement after the network
  refine::SolveOptions solve;  ///< the refinement's and the score's objective
  refine::VisibilityOptions visibility;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// One stage's outcome.
struct StageOutcome {
  std::string name;  ///< "start", "network 1", "fusion 1", ..., "refine", "refine from start"
  geometry::Pose T_estimate = geometry::Pose::Identity();  ///< what the stage produced
  geometry::Pose T_after = geometry::Pose::Identity();     ///< what goes on (kept if worse)
  refine::Score score;                                     ///< of T_estimate
  /// Not taken (worse score, or beyond the checkpoint's range): the previous estimate went on.
  /// Network stages are never taken themselves: their fusion is.
  bool kept_previous = false;
  double seconds = 0.0;
  /// Network stages: the per-frame estimates; fusion: the spread of the inliers about the mean.
  std::vector<geometry::Pose> frame_estimates;
  std::vector<int64_t> frame_passes;
  Eigen::Vector3d spread_translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d spread_rotation_rad = Eigen::Vector3d::Zero();
  std::vector<std::string> outlier_frames;  ///< fusion: the frames flagged as outliers
  std::string checkpoint;                   ///< network stages
  /// Refinement stages: the stage whose estimate it started from ("start", "fusion 1", ...).
  std::string origin;
};

struct CalibrateResult {
  std::vector<StageOutcome> stages;
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();  ///< the result
  std::optional<refine::RefineResult> refinement;           ///< when refine is on
  /// 1-sigma per axis of the result, from the last stage that was taken: the refinement's
  /// covariance (a translation it held keeps the earlier stage's), or the standard error of the
  /// fused mean (spread / sqrt(inliers)). NaN where not known: the start's, a single inlier's.
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  std::vector<std::string> warnings;
};

/// Called with (stage name, done, total) as the pipeline advances.
using CalibrateProgress =
    std::function<void(const std::string& stage, int64_t done, int64_t total)>;

/// Whether a stage name (StageOutcome::name, or the stage a CalibrateProgress reports) is a
/// refinement run: "refine" or "refine from start".
bool is_refine_stage(const std::string& name);

/// A starting point of the refinement, the stage name its run is reported under, and the stage
/// whose estimate it is (StageOutcome::origin).
struct Origin {
  std::string name;
  geometry::Pose T = geometry::Pose::Identity();
  std::string from;
};

/// Whether a stage's estimate goes on (`taken`), and why not: the report's warnings.
struct Acceptance {
  bool taken = true;
  std::vector<std::string> reasons;
};

/// The acceptance rule of every judged stage (a network stage is judged by its fusion): the
/// estimate is taken when its score is at least `current`, the score of the estimate it would
/// replace, and `beyond_range` (beyond_training_range()) is empty.
Acceptance accept_stage(const std::string& name,
                        double score,
                        double current,
                        const std::string& beyond_range = "");

/// Why a fused network estimate cannot be trusted: its per-axis update from `T_before` lies
/// beyond 1.5 times the range the checkpoint was trained for (`trained`), which no network can
/// have measured, whatever the score says (far from the truth the score is not monotonic).
/// "" when it lies within.
std::string beyond_training_range(const StageOutcome& stage,
                                  const geometry::Pose& T_before,
                                  const config::DataConfig& trained);

/// The refinement with the highest score (the first of equals).
size_t best_refinement(const std::vector<StageOutcome>& runs);

/// Refinements of one drive from several origins: the best (best_refinement) is judged by
/// accept_stage against `current`; each other is not taken, as it scores below the best.
std::vector<Acceptance> accept_refinements(const std::vector<StageOutcome>& runs, double current);

/// What a refinement from `origin` reports: its refined pose and score when the pose was
/// determined, else its origin's pose and the score there, unmoved (refine/determinacy.h).
StageOutcome refinement_outcome(const Origin& origin, const refine::RefineResult& r);

/// One refinement per origin, in order: `runs[i]` (T_estimate = T_after = the refined estimate,
/// its score) and `results[i]`; `best` is the run with the highest refined score (the first of
/// equals).
struct RefinedOrigins {
  std::vector<StageOutcome> runs;
  std::vector<refine::RefineResult> results;
  size_t best = 0;
};

/// Refines from each origin with options.solve and options.visibility. @throws as
/// refine::refine_extrinsic.
RefinedOrigins refine_from_origins(const std::vector<refine::RefineFrame>& frames,
                                   const std::vector<Origin>& origins,
                                   const CalibrateOptions& options,
                                   const CalibrateProgress& progress = {});

/// Runs the pipeline on prepared frames. `sources` and `frames` hold the same frames in the same
/// order (refine::prepare_frames' used frames); `camera` is the calibration's camera (for
/// the network a lens model is seen through its virtual pinhole, io/pinhole_view.h).
/// @throws ConfigError for bad options; IoError / FormatError for an unreadable frame.
CalibrateResult calibrate_extrinsic(std::vector<model::TrainedModel>& stages,
                                    const std::vector<refine::FrameSource>& sources,
                                    const std::vector<refine::RefineFrame>& frames,
                                    const camera::Camera& camera,
                                    const geometry::Pose& T_start,
                                    const CalibrateOptions& options,
                                    const CalibrateProgress& progress = {});

}  // namespace calibformer::calibrate
