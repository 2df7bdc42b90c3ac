#pragma once
/// @file The flags the refinement studies share: the frames' features and selection, the
/// solver's options and the trials' printing, each written straight into the options a study
/// runs. A flag not given leaves the option at the study's default, which is what the
/// `refine` command runs (drive.h, refine_trials.h). Numbers are read as std::strtod and
/// std::strtol read them, so a flag gives the option the very value the decimal text names.
#include <functional>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "study/drive.h"
#include "study/refine_trials.h"

namespace calibformer::study {

/// A flag taking one number; `set` receives it. Text that is not wholly a number is refused
/// with a message naming the flag.
CLI::Option* add_double_flag(CLI::App* app,
                             const std::string& name,
                             std::function<void(double)> set,
                             const std::string& help);
CLI::Option* add_int_flag(CLI::App* app,
                          const std::string& name,
                          std::function<void(int)> set,
                          const std::string& help);
/// A flag taking 0 / 1 (also off / on, false / true; any other integer counts as 1).
CLI::Option* add_switch_flag(CLI::App* app,
                             const std::string& name,
                             std::function<void(bool)> set,
                             const std::string& help);
CLI::Option* add_double_flag(CLI::App* app,
                             const std::string& name,
                             std::optional<double>* out,
                             const std::string& help);

/// Features of the frames (edge fields, LiDAR edges, scan timing), the scans' elevation
/// correction and the weight of the objects' tops: "Features" in --help.
void add_feature_flags(CLI::App* app, DriveOptions* options);
/// --frames and --max-frames: the frames of a sequence a study loads.
void add_selection_flags(CLI::App* app, DriveOptions* options);
/// --assumed-speed-m-s: de-skews a single scan for a forward speed (the default time model).
void add_assumed_speed_flag(CLI::App* app, std::optional<double>* speed_m_s);
/// The solver's options (objective, bounds, hops, rounds, ...): "Solve" in --help.
/// @return the group, for more flags of the same heading.
CLI::App* add_solve_flags(CLI::App* app, refine::SolveOptions* options);
/// The solver's flags and --verbose (print every trial).
void add_trial_flags(CLI::App* app, TrialOptions* options);

/// Parses the command line into `app`'s options and runs the chosen study (its callback).
/// @return 0 on success, CLI11's exit code for a bad command line (after printing it), 1 when
///         the study throws (after printing the error).
int run_study(CLI::App& app, int argc, char** argv);

}  // namespace calibformer::study
