#include "calibformer/refine/check.h"

#include <algorithm>
#include <cmath>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::refine {
namespace {

/// Why the rotation's sigma is too coarse for its threshold; empty when it is fine.
std::string coarse_rotation(const CheckResult& c, const CheckOptions& o) {
  const double limit = o.max_sigma_share * o.drift_r_deg;
  const double r = c.sigma_r_rad.maxCoeff() * kRadToDeg;
  if (r <= limit) return {};
  return str("the rotation's 1-sigma reaches ", r, " deg, more than ", limit,
             " deg: the frames cannot tell a drift of ", o.drift_r_deg, " deg from none");
}

/// Why the translation's sigma is too coarse for its threshold; empty when it is fine or the
/// translation was not refined.
std::string coarse_translation(const CheckResult& c, const CheckOptions& o) {
  if (!c.translation_checked) return {};
  const double limit = o.max_sigma_share * o.drift_t_cm;
  const double t = c.sigma_t_m.maxCoeff() * 100.0;
  if (t <= limit) return {};
  return str("the translation's 1-sigma reaches ", t, " cm, more than ", limit,
             " cm: the frames cannot tell a drift of ", o.drift_t_cm, " cm from none");
}

/// The verdict of a determined refinement that moved: a drift is called on each part whose
/// sigma can tell it (a drift the rotation shows is one, however coarse the translation);
/// without a drift, a part too coarse to rule one out leaves it undetermined.
void judge_deviation(const CheckOptions& o, CheckResult* c) {
  const std::string rotation_coarse = coarse_rotation(*c, o);
  const std::string translation_coarse = coarse_translation(*c, o);
  const double r_deg = c->deviation_r_geodesic_rad * kRadToDeg;
  const double t_cm = c->deviation_t_norm_m * 100.0;
  const bool rotation_drift = rotation_coarse.empty() && r_deg > o.drift_r_deg;
  const bool translation_drift =
      c->translation_checked && translation_coarse.empty() && t_cm > o.drift_t_cm;
  if (rotation_drift || translation_drift) {
    c->verdict = Verdict::kDrifted;
    c->reason = str("the best alignment lies ", t_cm, " cm / ", r_deg,
                    " deg from the calibration (thresholds ", o.drift_t_cm, " cm / ", o.drift_r_deg,
                    " deg)");
    return;
  }
  if (!rotation_coarse.empty() || !translation_coarse.empty()) {
    c->verdict = Verdict::kUndetermined;
    c->reason = rotation_coarse.empty() ? translation_coarse : rotation_coarse;
    return;
  }
  c->verdict = Verdict::kOk;
  c->reason =
      str("the best alignment lies ", t_cm, " cm / ", r_deg, " deg from the calibration, within ",
          o.drift_t_cm, " cm / ", o.drift_r_deg, " deg");
}
}  // namespace

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::kOk:
      return "ok";
    case Verdict::kDrifted:
      return "drifted";
    case Verdict::kUndetermined:
      break;
  }
  return "undetermined";
}

int exit_code(Verdict v) {
  switch (v) {
    case Verdict::kOk:
      return 0;
    case Verdict::kDrifted:
      return 3;
    case Verdict::kUndetermined:
      break;
  }
  return 4;
}

void CheckOptions::validate() const {
  if (!(drift_t_cm > 0.0 && drift_t_cm <= 100.0)) {
    throw ConfigError(str("--drift-t-cm ", drift_t_cm, ": expected (0, 100]"));
  }
  if (!(drift_r_deg > 0.0 && drift_r_deg <= 10.0)) {
    throw ConfigError(str("--drift-r-deg ", drift_r_deg, ": expected (0, 10]"));
  }
  if (!(max_sigma_share > 0.0 && max_sigma_share <= 10.0)) {
    throw ConfigError(str("check.max_sigma_share ", max_sigma_share, ": expected (0, 10]"));
  }
}

CheckResult assess_check(const RefineResult& r, bool translation_refined, const CheckOptions& o) {
  o.validate();
  CheckResult c;
  c.translation_checked = translation_refined;
  const geometry::Pose E = r.T_refined * r.T_start.inverse();
  if (!r.kept_start) {
    c.deviation_t_m = E.translation();
    c.deviation_r_rad = geometry::euler_from_rotation(E.linear());
    c.deviation_t_norm_m = E.translation().norm();
    c.deviation_r_geodesic_rad = Eigen::AngleAxisd(E.linear()).angle();
    c.score_margin = r.score_refined.value - r.score_before.value;
  }
  c.sigma_t_m = r.sigma_translation_m;
  c.sigma_r_rad = r.sigma_rotation_rad;
  if (!r.determinacy.determined) {
    c.verdict = Verdict::kUndetermined;
    c.reason = "the frames do not determine the pose: " + r.determinacy.reason;
    return c;
  }
  if (r.kept_start) {
    c.verdict = Verdict::kOk;
    c.reason = "nothing near the calibration scores higher than it";
    return c;
  }
  judge_deviation(o, &c);
  return c;
}

Verdict rig_verdict(const std::vector<Verdict>& cameras) {
  const auto any = [&](Verdict v) {
    return std::find(cameras.begin(), cameras.end(), v) != cameras.end();
  };
  if (any(Verdict::kDrifted)) return Verdict::kDrifted;
  if (cameras.empty() || any(Verdict::kUndetermined)) return Verdict::kUndetermined;
  return Verdict::kOk;
}

}  // namespace calibformer::refine
