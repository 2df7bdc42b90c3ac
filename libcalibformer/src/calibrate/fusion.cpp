#include "calibformer/calibrate/fusion.h"

#include <algorithm>
#include <cmath>

#include <c10/util/Exception.h>
#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/refine/update.h"

namespace calibformer::calibrate {
namespace {
using refine::Vector6d;

/// The Huber-weighted mean of the flagged-in estimates, from `start`.
struct Solve {
  geometry::Pose T;
  std::vector<double> weight;
  std::vector<double> scaled_norm;
  double scale_m, scale_rad;
  int iterations;
};

Solve huber_mean(const std::vector<geometry::Pose>& T,
                 const std::vector<uint8_t>& use,
                 const geometry::Pose& start,
                 const FusionOptions& o) {
  Solve s{start,
          std::vector<double>(T.size(), 0.0),
          std::vector<double>(T.size(), 0.0),
          o.min_scale_m,
          o.min_scale_rad,
          0};
  std::vector<Vector6d> xi(T.size());
  for (int it = 0; it < o.max_iterations; ++it) {
    std::vector<double> nt, nr;
    for (size_t i = 0; i < T.size(); ++i) {
      xi[i] = refine::update_between(T[i], s.T);
      if (!use[i]) continue;
      nt.push_back(xi[i].head<3>().norm());
      nr.push_back(xi[i].tail<3>().norm());
    }
    // 1.4826 x median: the standard deviation for Gaussian data, robust to outliers.
    s.scale_m = std::max(o.min_scale_m, 1.4826 * core::median(nt));
    s.scale_rad = std::max(o.min_scale_rad, 1.4826 * core::median(nr));
    Vector6d step = Vector6d::Zero();
    double total = 0.0;
    for (size_t i = 0; i < T.size(); ++i) {
      const double r =
          std::hypot(xi[i].head<3>().norm() / s.scale_m, xi[i].tail<3>().norm() / s.scale_rad);
      s.scaled_norm[i] = r;
      s.weight[i] = use[i] ? (r <= o.huber_k ? 1.0 : o.huber_k / r) : 0.0;
      step += s.weight[i] * xi[i];
      total += s.weight[i];
    }
    s.iterations = it + 1;
    if (total <= 0) break;
    step /= total;
    s.T = refine::apply_update(step, s.T);
    if (step.head<3>().norm() < 1e-7 && step.tail<3>().norm() < 1e-9) break;
  }
  return s;
}
}  // namespace

void FusionOptions::validate() const {
  if (!(huber_k > 0)) throw ConfigError(c10::str("fusion.huber_k = ", huber_k, ", expected > 0"));
  if (!(outlier_threshold > huber_k)) {
    throw ConfigError(c10::str("fusion.outlier_threshold = ", outlier_threshold,
                               ", expected > huber_k = ", huber_k));
  }
  if (!(min_scale_m > 0) || !(min_scale_rad > 0)) {
    throw ConfigError("fusion: the spread floors must be > 0");
  }
  if (max_iterations <= 0) {
    throw ConfigError(c10::str("fusion.max_iterations = ", max_iterations, ", expected > 0"));
  }
}

FusionResult fuse_estimates(const std::vector<geometry::Pose>& estimates, const FusionOptions& o) {
  TORCH_CHECK(!estimates.empty(), "fuse_estimates: no estimate");
  o.validate();
  std::vector<uint8_t> use(estimates.size(), 1);
  // Start from the chordal mean, then Huber; flag what lies far out and solve again without it.
  Solve s = huber_mean(estimates, use, geometry::average_poses(estimates), o);
  FusionResult out;
  out.outlier.assign(estimates.size(), 0);
  for (size_t i = 0; i < estimates.size(); ++i) {
    if (s.scaled_norm[i] > o.outlier_threshold) out.outlier[i] = 1;
  }
  const auto inliers = std::count(out.outlier.begin(), out.outlier.end(), 0);
  if (inliers > 0 && inliers < static_cast<std::ptrdiff_t>(estimates.size())) {
    for (size_t i = 0; i < estimates.size(); ++i) use[i] = out.outlier[i] ? 0 : 1;
    const int first = s.iterations;
    s = huber_mean(estimates, use, s.T, o);
    s.iterations += first;
  } else {
    std::fill(out.outlier.begin(), out.outlier.end(), 0);
  }
  out.T = s.T;
  out.weight = s.weight;
  out.scale_m = s.scale_m;
  out.scale_rad = s.scale_rad;
  out.iterations = s.iterations;
  out.inliers = std::count(out.outlier.begin(), out.outlier.end(), 0);
  Vector6d sum2 = Vector6d::Zero();
  for (size_t i = 0; i < estimates.size(); ++i) {
    if (out.outlier[i]) continue;
    const Vector6d xi = refine::update_between(estimates[i], out.T);
    sum2 += xi.cwiseProduct(xi);
  }
  if (out.inliers > 1) {
    const Vector6d sd = (sum2 / static_cast<double>(out.inliers - 1)).cwiseSqrt();
    out.spread_translation_m = sd.head<3>();
    out.spread_rotation_rad = sd.tail<3>();
  }
  return out;
}

}  // namespace calibformer::calibrate
