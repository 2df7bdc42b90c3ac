#pragma once
/// @file Whether a refinement's frames determine the pose: the test that keeps a refinement
/// from quietly returning something worse than its start.
///
/// A higher score alone is no evidence of a better pose: far from the truth, or on frames
/// whose score has many peaks (one frame of a sparse LiDAR), the optimiser climbs to a local
/// maximum that scores higher than the start and lies farther from the truth. The refined pose
/// is taken only when all of these hold:
/// 1. Evidence: the final stage saw at least `min_edge_samples` LiDAR edge samples (for the
///    objectives that use edges).
/// 2. Prominence: the score at the result stands out of the scores at `probes` poses drawn
///    uniformly around it within the refinement's bounds or `probe_t_m` / `probe_deg` per axis,
///    whichever is wider (a fixed seed, so a run repeats). Its height above the probes' median
///    is at least `min_relative_height` times that median, and at least `min_prominence` times
///    their spread (1.4826 * median absolute deviation). A flat score, or a low local maximum
///    amid probes that score nearly as well (a far start's), fails it.
/// 3. Uniqueness (off by default): no other optimum the search found (from its other starts
///    and hops) farther than `rival_m` / `rival_deg` from the result scores within
///    `rival_share` of the result's height above the probes' median. Measured, it does not
///    separate good results from bad ones (well-determined drives have rivals within 5 % of
///    the height too), so `rival_share` is 0; the best rival is reported all the same.
/// 4. Significance, where the translation is held (single frames): the rotation's correction
///    from the start lies at least `min_correction_sigma` of its 1-sigma away (the Mahalanobis
///    distance over the three axes, the sigma with the held translation's part, uncertainty.h).
///    One frame's rotation is found to about 0.1-0.3 deg; a correction the sigma cannot tell
///    from none is as likely to end worse than the start as better.
/// The thresholds are measured in docs/experiments/determinacy.md: they keep every multi-frame
/// result measured on real and synthetic drives, and flag the real single-frame failures of a
/// 32-beam scan and the local maxima of far starts; they do not catch every single-frame
/// degradation (see there).
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calibformer/refine/update.h"

namespace calibformer::refine {

struct DeterminacyOptions {
  bool enabled = true;
  int probes = 32;                   ///< random poses scored within the bounds
  int min_edge_samples = 100;        ///< in the final stage, over all frames
  double probe_t_m = 0.3;            ///< probes reach at least this far per axis [m] ...
  double probe_deg = 3.0;            ///< ... and this far [deg]
  double min_relative_height = 0.5;  ///< (score - probe median) / probe median
  double min_prominence = 3.0;       ///< (score - probe median) / probe spread
  double rival_m = 0.05;             ///< an optimum this far from the result is a rival [m] ...
  double rival_deg = 0.5;            ///< ... or this far [deg]
  double rival_share = 0.0;          ///< a rival must score below the result by this share of
                                     ///< the result's height above the probes' median (0: off)
  /// With the translation held: the smallest rotation correction, in its 1-sigma, that is taken
  /// (0: any; docs/experiments/determinacy.md "A correction within its sigma").
  double min_correction_sigma = 2.0;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// One optimum of the search: its update of T_start and its score.
struct Optimum {
  Vector6d xi = Vector6d::Zero();
  double score = 0.0;
};

struct Determinacy {
  bool determined = true;
  std::string reason;  ///< why not; empty when determined
  int64_t edge_samples = 0;
  double prominence = 0.0;
  double relative_height = 0.0;
  double probe_median = 0.0;
  double probe_spread = 0.0;  ///< 1.4826 * MAD
  double rival_score = 0.0;   ///< best far optimum's score (NaN: none)
  double rival_distance_m = 0.0;
  double rival_distance_deg = 0.0;
  /// With the translation held: the rotation's correction in its 1-sigma (NaN: not tested).
  double correction_sigma = NAN;
  bool tested = false;  ///< the test ran (not disabled, not a kept start)
};

/// The scores at the probe poses, for the test below.
/// @param score_of the alignment score of an update of T_start
/// @param centre the result's update; bounds per axis (rho [m], phi [rad])
std::vector<double> probe_scores(const Vector6d& centre,
                                 const Vector6d& bounds,
                                 int probes,
                                 const std::function<double(const Vector6d&)>& score_of);

/// The test of the file comment on a result with score `score` at update `xi`.
Determinacy assess_determinacy(const Vector6d& xi,
                               double score,
                               int64_t edge_samples,
                               bool uses_edges,
                               const std::vector<double>& probes,
                               const std::vector<Optimum>& optima,
                               const DeterminacyOptions& options);

/// Test 4 of the file comment on a determined result `d`: `correction_rad` the rotation's
/// update from the start, `sigma_rad` its 1-sigma per axis. Records the distance; a correction
/// closer than `min_correction_sigma` makes the pose undetermined, with the reason.
void assess_significance(const Eigen::Vector3d& correction_rad,
                         const Eigen::Vector3d& sigma_rad,
                         const DeterminacyOptions& options,
                         Determinacy* d);

}  // namespace calibformer::refine
