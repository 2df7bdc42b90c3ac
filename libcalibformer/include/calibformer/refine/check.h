#pragma once
/// @file Is a calibration still right? `calibformer check`'s verdict from a refinement that
/// started at the calibration (docs/check.md).
///
/// The deviation is E = T_refined * T_checked^-1: its translation per camera axis and its Euler
/// angles (frames.md), with the refinement's 1-sigma per axis. A part (rotation, translation)
/// can tell a drift when the 1-sigma of each of its axes is at most `max_sigma_share` of its
/// threshold (`drift_r_deg`, `drift_t_cm`); the translation counts only where it was refined.
/// The verdict:
/// - `drifted`: a part that can tell a drift exceeds its threshold (the rotation's geodesic
///   angle, the translation's norm), whatever the other part could tell;
/// - `undetermined`: the frames do not determine the pose (refine/determinacy.h), or, with no
///   drift seen, a part cannot tell one: the data cannot tell a drift of the threshold's size
///   from none;
/// - `ok` otherwise, and where the refinement kept the start (nothing scored higher).
/// The thresholds allow for the systematic distance between the refinement's optimum and a
/// reference calibration: about 0.2 deg (geodesic) and 2-3 cm on real drives (KITTI-360, KITTI
/// raw), so a drift is called from 0.35 deg or 4 cm (docs/experiments/check.md).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibformer/refine/refiner.h"

namespace calibformer::refine {

enum class Verdict { kOk, kDrifted, kUndetermined };
/// "ok" | "drifted" | "undetermined".
const char* to_string(Verdict verdict);
/// The command's exit code: 0 ok, 3 drifted, 4 undetermined.
int exit_code(Verdict verdict);

struct CheckOptions {
  double drift_t_cm = 4.0;       ///< a larger translation deviation (norm) is a drift [cm]
  double drift_r_deg = 0.35;     ///< a larger rotation deviation (geodesic) is a drift [deg]
  double max_sigma_share = 0.5;  ///< per-axis 1-sigma at most this share of the threshold
  /// @throws ConfigError naming the flag.
  void validate() const;
};

struct CheckResult {
  Verdict verdict = Verdict::kUndetermined;
  std::string reason;
  Eigen::Vector3d deviation_t_m = Eigen::Vector3d::Zero();    ///< per camera axis
  Eigen::Vector3d deviation_r_rad = Eigen::Vector3d::Zero();  ///< Euler (rx, ry, rz) of E
  double deviation_t_norm_m = 0.0;
  double deviation_r_geodesic_rad = 0.0;
  Eigen::Vector3d sigma_t_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_r_rad = Eigen::Vector3d::Constant(NAN);
  double score_margin = 0.0;  ///< refined score - the checked calibration's
  bool translation_checked = false;
};

/// A rig's verdict from its cameras': `drifted` where some camera drifted, else `undetermined`
/// where some camera is (or there is none), else `ok`.
Verdict rig_verdict(const std::vector<Verdict>& cameras);

/// The verdict on `result`, a refinement started at the calibration checked.
CheckResult assess_check(const RefineResult& result,
                         bool translation_refined,
                         const CheckOptions& options);

}  // namespace calibformer::refine
