#include "calibformer/geometry/pose_error.h"

#include <algorithm>
#include <cmath>

#include "calibformer/core/units.h"

namespace calibformer::geometry {
namespace {

/// Linear-interpolated percentile (numpy's default), p in [0, 100].
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}
}  // namespace

PoseError pose_error(const Pose& T_est, const Pose& T_gt) {
  const Pose e = T_est * T_gt.inverse();
  PoseError out;
  out.translation_cm = e.translation().cwiseAbs() * 100.0;
  out.rotation_deg = euler_from_rotation(e.linear()).cwiseAbs() * kRadToDeg;
  out.translation_l2_cm = e.translation().norm() * 100.0;
  out.geodesic_deg = rotation_angle(e.linear()) * kRadToDeg;
  return out;
}

ErrorSummary summarize_errors(const std::vector<PoseError>& errors) {
  ErrorSummary s;
  s.frames = errors.size();
  if (errors.empty()) return s;
  std::vector<double> l2, geo;
  for (const auto& e : errors) {
    s.translation_cm += e.translation_cm;
    s.rotation_deg += e.rotation_deg;
    l2.push_back(e.translation_l2_cm);
    geo.push_back(e.geodesic_deg);
  }
  const auto n = static_cast<double>(errors.size());
  s.translation_cm /= n;
  s.rotation_deg /= n;
  s.translation_mean_cm = s.translation_cm.mean();
  s.rotation_mean_deg = s.rotation_deg.mean();
  for (size_t i = 0; i < errors.size(); ++i) {
    s.translation_l2_mean_cm += l2[i] / n;
    s.geodesic_mean_deg += geo[i] / n;
  }
  s.translation_l2_median_cm = percentile(l2, 50);
  s.translation_l2_p95_cm = percentile(l2, 95);
  s.geodesic_median_deg = percentile(geo, 50);
  s.geodesic_p95_deg = percentile(geo, 95);
  return s;
}

double success_rate(const std::vector<PoseError>& errors, double max_cm, double max_deg) {
  if (errors.empty()) return 0.0;
  const auto ok = std::count_if(errors.begin(), errors.end(), [&](const PoseError& e) {
    return e.translation_l2_cm <= max_cm && e.geodesic_deg <= max_deg;
  });
  return static_cast<double>(ok) / static_cast<double>(errors.size());
}

}  // namespace calibformer::geometry
