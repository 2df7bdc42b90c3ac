#pragma once
/// @file Trials of the geometric refinement and their tables.
///
/// A trial gives one drive one fixed deviation (per-axis uniform, LCCNet's sampling) and refines
/// the frames it is given together. Mean is the paper-format Mean (mean of the per-axis absolute
/// errors) over trials; success is an L2 translation error under 2 cm and a geodesic angle under
/// 0.1 deg. Every table also gives the start's figures, measured in the same run, as reference.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/core/units.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/geometry/pose_error.h"
#include "calibformer/refine/refiner.h"

namespace calibformer::study {

/// A deviation range: per-axis bounds of the translation [cm] and the rotation [deg].
struct Range {
  double t_cm, r_deg;
};

/// The deviation ranges of the basin (success against the start's deviation).
extern const std::vector<Range> kBasin;

/// The solver's options of the `refine` command on two threads.
refine::SolveOptions study_solve_options();

struct TrialOptions {
  refine::SolveOptions solve = study_solve_options();
  /// Print each trial's signed residual and its errors and scores.
  bool verbose = false;
};

struct Trial {
  geometry::PoseError start, result;
  bool kept = false;
  double seconds = 0.0;
};

/// Refines `frames` from dT * T_gt (translation refined from three frames on, as the command's
/// --translation auto).
Trial run_trial(const std::vector<refine::RefineFrame>& frames,
                const geometry::Pose& T_gt,
                const geometry::Pose& dT,
                const TrialOptions& options);

/// The deviation of trial `trial` of drive `drive` drawn from `range` (keyed by `seed`).
geometry::Pose deviation(const Range& range, uint64_t seed, uint64_t drive, uint64_t trial);

struct Summary {
  double mean_cm = 0, mean_deg = 0, success = 0, median_cm = 0, median_deg = 0, spread_cm = 0,
         spread_deg = 0, start_mean_cm = 0, start_mean_deg = 0, seconds = 0;
  int kept = 0;
  size_t trials = 0;
};

Summary summarize(const std::vector<Trial>& trials);

/// The header of a trials table whose first column is `what`.
void print_header(const char* what);
void print_row(const std::string& label, const Summary& s);

/// Fraction of `trials` random moves of the truth by exactly t_m and r_rad that score lower
/// than the truth: ours (alignment_score) and the naive edge score with the frames' naive maps
/// (image gradient magnitude, blurred, at returns whose range jumps by over 1 m to their ring
/// neighbour), measured on the same moves.
std::pair<double, double> validity(const std::vector<refine::RefineFrame>& frames,
                                   const std::vector<cv::Mat>& maps,
                                   const geometry::Pose& T_gt,
                                   double t_m,
                                   double r_rad,
                                   int trials,
                                   const refine::SolveOptions& options,
                                   uint64_t seed);

/// The header of a validity table and one of its rows.
void print_validity_header();
void print_validity(const std::string& label, std::pair<double, double> v, int trials);

/// Writes PREFIX_basin.csv: t_cm,r_deg,success for the first success.size() ranges of kBasin.
void write_basin_csv(const std::string& prefix, const std::vector<double>& success);

}  // namespace calibformer::study
