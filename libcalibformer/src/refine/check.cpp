#include "calibformer/refine/check.h"

#include <algorithm>
#include <cmath>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/geometry/pose.h"

namespace calibformer::refine {
namespace {
constexpr double kRadToDeg = 180.0 / M_PI;

/// Why the sigma is too coarse for the thresholds; empty when it is fine.
std::string coarse_sigma(const CheckResult& c, const CheckOptions& o) {
  const double r_limit = o.max_sigma_share * o.drift_r_deg;
  const double r = c.sigma_r_rad.maxCoeff() * kRadToDeg;
  if (!(r <= r_limit)) {
    return str("the rotation's 1-sigma reaches ", r, " deg, more than ", r_limit,
               " deg: the frames cannot tell a drift of ", o.drift_r_deg, " deg from none");
  }
  if (!c.translation_checked) return {};
  const double t_limit = o.max_sigma_share * o.drift_t_cm;
  const double t = c.sigma_t_m.maxCoeff() * 100.0;
  if (!(t <= t_limit)) {
    return str("the translation's 1-sigma reaches ", t, " cm, more than ", t_limit,
               " cm: the frames cannot tell a drift of ", o.drift_t_cm, " cm from none");
  }
  return {};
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
  c.reason = coarse_sigma(c, o);
  if (!c.reason.empty()) {
    c.verdict = Verdict::kUndetermined;
    return c;
  }
  const double r_deg = c.deviation_r_geodesic_rad * kRadToDeg;
  const double t_cm = c.deviation_t_norm_m * 100.0;
  if (r_deg > o.drift_r_deg || (translation_refined && t_cm > o.drift_t_cm)) {
    c.verdict = Verdict::kDrifted;
    c.reason = str("the best alignment lies ", t_cm, " cm / ", r_deg,
                   " deg from the calibration (thresholds ", o.drift_t_cm, " cm / ", o.drift_r_deg,
                   " deg)");
    return c;
  }
  c.verdict = Verdict::kOk;
  c.reason =
      str("the best alignment lies ", t_cm, " cm / ", r_deg, " deg from the calibration, within ",
          o.drift_t_cm, " cm / ", o.drift_r_deg, " deg");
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
