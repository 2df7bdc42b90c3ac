#pragma once
/// @file The flags of a refinement and one camera's run, shared by `refine` and `check`.
#include <optional>
#include <string>

#include "calibformer/refine/report.h"

#include "commands.h"
#include "frame_input.h"

namespace calibformer::cli {

struct RefineArgs {
  CommonOptions common;
  StartOptions start;
  FrameOptions frames;
  std::string gt, out;
  std::string objective = "both", deskew = "auto", translation = "auto", hops = "on";
  std::string determinacy = "on";
  std::string sigma;  ///< --sigma; empty: UncertaintyOptions' default
  /// --held-translation-sigma-cm; unset: UncertaintyOptions::held_translation_sigma_m
  std::optional<double> held_translation_sigma_cm;
  BoundOptions bounds;
  bool force = false;
  bool fit_pairs = false;  ///< --fit-pairs (with --rig)
  /// A held translation's small rotation corrections are not taken
  /// (DeterminacyOptions::min_correction_sigma); `check` judges the deviation itself.
  bool correction_test = true;
};

/// Adds --sigma and --held-translation-sigma-cm (refine, check).
void add_sigma_options(CLI::App* cmd, RefineArgs* a);

/// Prepares and refines one camera's frames from `start`; with `progress` false no progress
/// bars are drawn (the cameras of a rig run in parallel).
refine::RefineRun refine_request(const FrameRequest& request,
                                 const RefineArgs& a,
                                 const StartOptions& start,
                                 int threads,
                                 bool progress);

}  // namespace calibformer::cli
