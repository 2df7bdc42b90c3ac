#pragma once
/// @file `--rig`: every camera of a rig.yaml calibrated against the LiDAR in one run
/// (docs/camera_files.md "Rigs"). The cameras run in parallel, each in its own thread with its
/// share of the threads and of the memory budget; a camera that fails is reported and the
/// others finish. Outputs: one folder per camera (the command's usual outputs), and at the top
/// report.md (one summary table), result.json (`cameras`, `pairs`) and rig.yaml.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibformer/io/rig.h"
#include "calibformer/refine/report.h"
#include "calibformer/refine/rig_fit.h"

#include "frame_input.h"

namespace calibformer::cli {

/// What a camera's run left: its refinement run (the result, for the summary), its
/// result.json, and the writer of its own outputs.
struct CameraRun {
  refine::RefineRun run;
  nlohmann::ordered_json result;
  std::function<void(const std::filesystem::path& dir)> write;
};

/// One camera's outcome.
struct CameraOutcome {
  std::string name;
  bool ok = false;
  std::string error;  ///< why it failed
  CameraRun camera;
};

/// How far the implied relative pose of two cameras lies from a known one (a `pairs:` entry):
/// implied T_to_from = T_to_lidar * T_from_lidar^-1, E = implied * known^-1.
struct PairCheck {
  std::string from, to;
  double rotation_deg = 0.0;    ///< geodesic angle of E
  double translation_cm = 0.0;  ///< |translation of E|
};
PairCheck check_pair(const io::RigPair& pair,
                     const geometry::Pose& T_to_lidar,
                     const geometry::Pose& T_from_lidar);

class RigRunner {
 public:
  /// The cameras' frame requests (resolve_rig_frames); `threads` in all.
  RigRunner(io::Rig rig, const FrameOptions& frames, int threads);

  /// Runs one camera: its request, its index in the rig, the threads it may use.
  using CameraJob = std::function<CameraRun(const FrameRequest&, size_t index, int threads)>;
  /// Runs every camera, `parallel()` at a time, the widest view first; an exception fails that
  /// camera alone.
  void run(const CameraJob& job);

  /// Cameras run at once: min(cameras, threads).
  size_t parallel() const;

  /// The joint fit of the cameras under the rig's pairs (refine/rig_fit.h), one entry per
  /// camera; a camera takes part where it succeeded, was refined and determined, and has
  /// finite sigmas.
  std::vector<refine::RigFitResult> fit_pairs() const;

  /// Writes each camera's outputs into dir/<name>/ and the summary (report.md, result.json,
  /// rig.yaml) into dir; with `fit`, the joint fit too, and rig.yaml takes the fit of every
  /// consistent group. Returns whether every camera succeeded.
  bool write_outputs(const std::filesystem::path& dir,
                     const std::string& command,
                     const std::vector<refine::RigFitResult>& fit = {}) const;

  /// One line per camera on stderr.
  void print_summary(const std::string& out) const;
  /// Every camera's outcome, in the rig's order (after run()).
  const std::vector<CameraOutcome>& outcomes() const { return outcomes_; }
  double seconds() const { return seconds_; }
  /// "camera X failed: ...; ..." for the exit's error.
  std::string failure_message() const;

 private:
  nlohmann::ordered_json summary_json(const std::vector<PairCheck>& pairs,
                                      const std::vector<refine::RigFitResult>& fit) const;
  std::string summary_markdown(const std::vector<PairCheck>& pairs,
                               const std::vector<refine::RigFitResult>& fit,
                               const std::string& command) const;
  std::vector<PairCheck> pair_checks() const;
  /// The index of the rig's camera `name` (the rig's pairs name only its cameras).
  size_t camera_index(const std::string& name) const;
  io::Rig result_rig(const std::vector<refine::RigFitResult>& fit) const;

  io::Rig rig_;
  int threads_;
  std::vector<FrameRequest> requests_;
  std::vector<CameraOutcome> outcomes_;
  double seconds_ = 0.0;
};

/// Runs one camera of a rig: its request, its start (--perturb-*'s seed plus the camera's
/// index, so each camera gets its own deviation), the threads it may use.
using RigCameraJob =
    std::function<CameraRun(const FrameRequest&, const StartOptions& start, int threads)>;

/// --fit-pairs (refine and calibrate with --rig).
void add_fit_pairs_option(CLI::App* cmd, bool* fit_pairs);

/// A command's whole --rig run: reads the rig, runs `job` for every camera (RigRunner), fits
/// the cameras jointly under the pairs with `fit_pairs`, writes the outputs into `out` as one
/// folder (--force as for one camera), prints the summary, and then throws Error naming the
/// failed cameras, if any. @throws ConfigError for --gt, which --rig excludes, and for
/// --fit-pairs without pairs; IoError / FormatError naming the rig file.
void run_rig_command(const FrameOptions& frames,
                     const StartOptions& start,
                     const std::string& gt,
                     const std::string& out,
                     bool force,
                     int threads,
                     const std::string& command,
                     bool fit_pairs,
                     const RigCameraJob& job);

}  // namespace calibformer::cli
