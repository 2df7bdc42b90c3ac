#pragma once
/// @file Multi-frame geometric refinement of T_cam_lidar (docs/refine.md).
///
/// The frames share one extrinsic T = exp(xi) * T_start (update.h) and their objective terms add
/// up. Stages go coarse to fine, one per edge width of ImageFeatureOptions; each stage decides
/// which returns the camera sees at the current estimate (visibility.h), then Ceres'
/// Levenberg-Marquardt minimises
///   edge_weight * sum_f sum_i w_fi (1 - F_f(u_fi))^2 / sum_fi w_fi  +  nid_weight * mean_f NID_f
/// over xi within per-axis bounds. The edge-alignment stages run from several starting points
/// (the start, and the start turned by +-restart_rad about each axis), then again from the best
/// result moved along and about each axis, at one or more distances (SolveTuning::hop_m,
/// hop_distances), and the result with the best
/// alignment score wins; for `both` and `nid` the stages then run once more with the full
/// objective from that result, all of them and the finest alone, the run that scores higher
/// winning (SolveTuning::fine_full_stages). Below kFewFrames frames that whole search runs a
/// second round from its result, with hops twice as far, kept where it scores higher
/// (SolveTuning::rounds).
/// The 1-sigma uncertainty is a delete-one-group jackknife over blocks of frames or strips of
/// the images, with a localisation floor added in quadrature (uncertainty.h); the Gauss-Newton
/// covariance of xi at the solution (ceres::Covariance, scaled by the residual variance
/// sum r^2 / (m - 6)) is reported beside it.
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "calibformer/geometry/pose.h"
#include "calibformer/refine/determinacy.h"
#include "calibformer/refine/image_features.h"
#include "calibformer/refine/lidar_features.h"
#include "calibformer/refine/objectives.h"
#include "calibformer/refine/uncertainty.h"
#include "calibformer/refine/visibility.h"

namespace calibformer::refine {

/// Below this many frames only the rotation is refined (SolveOptions::estimate_translation):
/// the rule of `refine --translation auto` and of `calibrate`.
inline constexpr size_t kMinFramesForTranslation = 3;
/// Below this many frames the full objective runs from several candidates by default.
inline constexpr size_t kFewFrames = 10;

/// The search's constants: the product runs the defaults, which were chosen on the studies
/// linked; studies (benchmarks/) change them, the command line does not.
struct SolveTuning {
  double edge_weight = 1.0;   ///< weight of the mean edge misalignment
  double nid_weight = 1.0;    ///< weight of the mean NID
  int nid_bins = 16;          ///< histogram bins per axis
  int nid_max_points = 6000;  ///< visible returns per frame used for NID (evenly subsampled)
  /// Edge samples per frame in the edge search's solves where the full objective follows
  /// (evenly spaced along the scan; 0: all). The search only finds the basin, and the full
  /// runs and the score use every sample: the same accuracy in 0.75-0.85 of the time, and a
  /// 180-deg fisheye's 2.2x samples no longer slow its search as much
  /// (docs/experiments/refine_search_thinning.md).
  int search_edge_samples = 600;
  /// Trial steps of Ceres' projected line search within the bounds after each trust-region
  /// step (Solver::Options::max_num_line_search_step_size_iterations; 0: none, the step is
  /// clamped to the bounds). Each trial evaluates the Jacobian: without it the refinement
  /// takes 0.60-0.65x the time and ends 0.03 cm further off
  /// (docs/experiments/refine_line_search.md).
  int line_search_steps = 20;
  /// With the translation held, an edge sample at range r counts
  /// min(1, r / held_translation_near_m)^held_translation_near_power (0 m: all count fully):
  /// a held translation error moves near samples most
  /// (docs/experiments/refine_held_translation.md).
  double held_translation_near_m = 20.0;
  double held_translation_near_power = 1.0;
  /// The edge search also starts from the start turned by +-restart_rad about each camera axis
  /// (0: one start).
  double restart_rad = 1.5 * M_PI / 180.0;
  /// Hops: the edge search again from its best result moved by +-k hop_m along and +-k hop_rad
  /// about each camera axis, k = 1..hop_distances, over the hop_stages finest stages
  /// (docs/experiments/refine_hops.md, refine_hop_distances.md).
  double hop_m = 0.06;
  double hop_rad = 0.5 * M_PI / 180.0;
  int hop_distances = 2;
  int hop_stages = 2;
  /// For `both` and `nid`: the full objective runs from this many of the best distinct edge
  /// search results (0: automatic, 3 below kFewFrames frames, else 1).
  int full_candidates = 0;
  /// The whole search runs again from the previous round's result, its hops hop_growth times
  /// as far, while a round raises the score; at most `rounds` rounds (0: automatic, 2 below
  /// kFewFrames frames, else 1; docs/experiments/refine_rounds.md).
  int rounds = 0;
  double hop_growth = 2.0;
  /// The full objective runs over all stages and again over this many of the finest alone; the
  /// run that scores higher wins (0: all stages only; refine_fine_full_stages.md).
  int fine_full_stages = 2;
  /// Two edge search results closer than this in translation and rotation are one candidate.
  double distinct_m = 0.05;
  double distinct_rad = 0.25 * M_PI / 180.0;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// What the refinement does (docs/refine.md, "The command"); its constants are in `tuning`.
struct SolveOptions {
  Objective objective = Objective::kBoth;
  double bound_translation_m = 0.3;                ///< per-axis bound on rho [m]
  double bound_rotation_rad = 3.0 * M_PI / 180.0;  ///< per-axis bound on phi [rad]
  int max_iterations_per_stage = 15;
  /// Threads of the Ceres evaluations, of the frames' terms and scores (frames in parallel) and
  /// of the jackknife (its groups in parallel).
  int threads = 1;
  /// false: the translation stays at the start's and only the rotation is refined (a single
  /// frame determines translation poorly: a few centimetres are a fraction of a pixel at 10 m).
  bool estimate_translation = true;
  /// Hops of the edge search (SolveTuning); off: the seven starts alone.
  bool hops = true;
  DeterminacyOptions determinacy;  ///< when the frames are taken to determine the pose
  UncertaintyOptions uncertainty;  ///< how the 1-sigma is estimated
  SolveTuning tuning;              ///< the search's constants
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// One frame, ready to refine: its camera features and LiDAR features.
struct RefineFrame {
  std::string name;
  camera::Camera camera;  ///< lens, intrinsics and the image's size
  ImageFeatures image;
  LidarFeatures lidar;
};

struct StageReport {
  double edge_width_px = 0.0;
  int iterations = 0;
  double seconds = 0.0;
  double cost_start = 0.0;  ///< Ceres cost (1/2 sum r^2) at the stage's start and end
  double cost_end = 0.0;
  int64_t edge_samples = 0;  ///< visible edge samples over all frames
  int64_t nid_points = 0;
  /// Ceres' termination type ("CONVERGENCE", "NO_CONVERGENCE", "FAILURE", "USER_FAILURE").
  std::string termination;
  /// Summary::IsSolutionUsable(). An unusable solve leaves the update where the stage began
  /// (its result is never taken) and gives no covariance; `message` says why it failed.
  bool usable = true;
  std::string message;
};

struct Score {
  double value = 0.0;           ///< the alignment score, in [0, 1], higher is better
  double edge_alignment = 0.0;  ///< mean over frames of edge_alignment() at the finest level
  double nid = 1.0;             ///< mean over frames of NID at the finest level
};

struct RefineResult {
  geometry::Pose T_start = geometry::Pose::Identity();
  geometry::Pose T_refined = geometry::Pose::Identity();    ///< the optimiser's estimate
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();  ///< the result (start if kept)
  bool kept_start = false;  ///< the refined score was worse than the start's
  /// 1-sigma of the result per camera axis; NaN where not known: a kept start, a held
  /// translation, an undetermined pose.
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  Uncertainty uncertainty;  ///< the estimates behind the 1-sigma
  Score score_before;       ///< of T_start
  Score score_refined;      ///< of T_refined
  Score score_after;        ///< of the result (T_cam_lidar)
  std::vector<StageReport> stages;
  bool at_bound = false;  ///< some component of xi ended on its bound
  /// The edge search ran: always for `edges`; for `both` where some edge sample was in view
  /// at the start (without one the full objective runs from the start alone).
  bool edge_search = false;
  int restarts = 0;             ///< edge searches run (one per starting point)
  int full_runs = 0;            ///< runs of the full objective (two per candidate by default)
  int rounds = 0;               ///< rounds of the search run (SolveTuning::rounds)
  int solves = 0;               ///< Ceres solves run, over every search and candidate
  int failed_solves = 0;        ///< of those, the unusable ones (their updates were not taken)
  std::string solve_failure;    ///< the first failed solve's Ceres message; empty when none
  double search_seconds = 0.0;  ///< time of the edge searches from all starting points
  double full_seconds = 0.0;    ///< time of the full-objective runs (all candidates)
  /// Every optimum the search reached (edge searches and full runs), for the determinacy test.
  std::vector<Optimum> optima;
  /// Whether the frames determine the pose (determinacy.h); when not, the start is the result.
  Determinacy determinacy;
  double determinacy_seconds = 0.0;
};

/// The alignment score of T over the frames (no ground truth): for `both` the mean of the edge
/// alignment and 1 - NID, for `edges` the edge alignment, for `nid` 1 - NID, each a mean over
/// frames at the finest level with visibility decided at T.
Score alignment_score(const std::vector<RefineFrame>& frames,
                      const geometry::Pose& T,
                      const SolveOptions& options,
                      const VisibilityOptions& visibility);

/// Called after every Ceres iteration with (stage, iteration) for progress display.
using RefineProgress = std::function<void(int stage, int iteration)>;

/// Refines T_start over the frames. @throws ConfigError for bad options; InvalidArgument when no
/// frame has a usable term.
RefineResult refine_extrinsic(const std::vector<RefineFrame>& frames,
                              const geometry::Pose& T_start,
                              const SolveOptions& options,
                              const VisibilityOptions& visibility,
                              const RefineProgress& progress = {});

}  // namespace calibformer::refine
