#include "calibformer/refine/determinacy.h"

#include <cmath>
#include <functional>

#include "calibformer/core/error.h"
#include "calibformer/core/keyed_rng.h"
#include "calibformer/core/order_stats.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"

namespace calibformer::refine {
namespace {

constexpr uint64_t kProbeTag = 0x50524F4245ULL;  // "PROBE"

/// The far optimum that scores best (nullptr when none is far).
const Optimum* best_rival(const Vector6d& xi,
                          const std::vector<Optimum>& optima,
                          const DeterminacyOptions& options) {
  const Optimum* rival = nullptr;
  for (const Optimum& o : optima) {
    const Vector6d d = o.xi - xi;
    const bool far =
        d.head<3>().norm() > options.rival_m || d.tail<3>().norm() * kRadToDeg > options.rival_deg;
    if (far && (rival == nullptr || o.score > rival->score)) rival = &o;
  }
  return rival;
}

}  // namespace

void DeterminacyOptions::validate() const {
  auto check = [](bool ok, const char* field, double value, const char* expected) {
    if (!ok)
      throw ConfigError(str("refine.determinacy.", field, " = ", value, ", expected ", expected));
  };
  check(probes >= 8 && probes <= 1000, "probes", probes, "in [8, 1000]");
  check(min_edge_samples >= 0, "min_edge_samples", min_edge_samples, ">= 0");
  check(probe_t_m >= 0.0 && probe_t_m <= 5.0, "probe_t_m", probe_t_m, "in [0, 5]");
  check(probe_deg >= 0.0 && probe_deg <= 45.0, "probe_deg", probe_deg, "in [0, 45]");
  check(std::isfinite(min_relative_height) && min_relative_height >= 0.0, "min_relative_height",
        min_relative_height, ">= 0");
  check(std::isfinite(min_prominence) && min_prominence >= 0.0, "min_prominence", min_prominence,
        ">= 0");
  check(rival_m > 0.0 && std::isfinite(rival_m), "rival_m", rival_m, "> 0");
  check(rival_deg > 0.0 && std::isfinite(rival_deg), "rival_deg", rival_deg, "> 0");
  check(rival_share >= 0.0 && rival_share <= 1.0, "rival_share", rival_share, "in [0, 1]");
  check(std::isfinite(min_correction_sigma) && min_correction_sigma >= 0.0, "min_correction_sigma",
        min_correction_sigma, ">= 0");
}

std::vector<double> probe_scores(const Vector6d& centre,
                                 const Vector6d& bounds,
                                 int probes,
                                 const std::function<double(const Vector6d&)>& score_of) {
  core::KeyedRng rng(0, {kProbeTag});
  std::vector<double> scores;
  for (int k = 0; k < probes; ++k) {
    Vector6d xi = centre;
    for (int i = 0; i < 6; ++i) xi[i] += bounds[i] * (2.0 * rng.uniform() - 1.0);
    scores.push_back(score_of(xi));
  }
  return scores;
}

Determinacy assess_determinacy(const Vector6d& xi,
                               double score,
                               int64_t edge_samples,
                               bool uses_edges,
                               const std::vector<double>& probes,
                               const std::vector<Optimum>& optima,
                               const DeterminacyOptions& options) {
  options.validate();
  Determinacy d;
  d.tested = true;
  d.edge_samples = edge_samples;
  std::vector<double> p = probes;
  d.probe_median = p.empty() ? 0.0 : core::upper_median(p);
  std::vector<double> deviation;
  for (const double s : p) deviation.push_back(std::fabs(s - d.probe_median));
  d.probe_spread = deviation.empty() ? 0.0 : 1.4826 * core::upper_median(deviation);
  const double height = score - d.probe_median;
  d.prominence = d.probe_spread > 0.0 ? height / d.probe_spread : (height > 0.0 ? INFINITY : 0.0);
  d.relative_height =
      d.probe_median > 0.0 ? height / d.probe_median : (height > 0.0 ? INFINITY : 0.0);
  const Optimum* rival = best_rival(xi, optima, options);
  d.rival_score = rival ? rival->score : NAN;
  if (rival) {
    d.rival_distance_m = (rival->xi - xi).head<3>().norm();
    d.rival_distance_deg = (rival->xi - xi).tail<3>().norm() * kRadToDeg;
  }
  if (uses_edges && edge_samples < options.min_edge_samples) {
    d.reason = str("too few LiDAR edge samples in view (", edge_samples, ", expected at least ",
                   options.min_edge_samples, ")");
  } else if (!(d.relative_height >= options.min_relative_height)) {
    d.reason = str("the score's peak is low: ", score, " against ", d.probe_median,
                   " at random poses around it (", d.relative_height * 100.0,
                   " % higher, expected at least ", options.min_relative_height * 100.0,
                   " %): a local maximum, or frames that do not determine the pose");
  } else if (!(d.prominence >= options.min_prominence)) {
    d.reason = str("the score's peak does not stand out: ", score, " against ", d.probe_median,
                   " +- ", d.probe_spread, " at random poses within the bounds (prominence ",
                   d.prominence, ", expected at least ", options.min_prominence, ")");
  } else if (rival && options.rival_share > 0.0 &&
             score - rival->score < options.rival_share * height) {
    d.reason = str("another optimum ", d.rival_distance_m * 100.0, " cm / ", d.rival_distance_deg,
                   " deg away scores ", rival->score, " against ", score,
                   ": the frames do not tell the two apart");
  }
  d.determined = d.reason.empty();
  return d;
}

void assess_significance(const Eigen::Vector3d& correction_rad,
                         const Eigen::Vector3d& sigma_rad,
                         const DeterminacyOptions& options,
                         Determinacy* d) {
  if (!d->determined || !sigma_rad.allFinite() || !(sigma_rad.minCoeff() > 0.0)) return;
  d->correction_sigma = correction_rad.cwiseQuotient(sigma_rad).norm();
  if (d->correction_sigma >= options.min_correction_sigma) return;
  d->determined = false;
  d->reason = str("the rotation's correction from the start, ", correction_rad.norm() * kRadToDeg,
                  " deg, is ", d->correction_sigma, " of its 1-sigma (expected at least ",
                  options.min_correction_sigma,
                  "): with the translation held, the frames cannot tell it from the start");
}

}  // namespace calibformer::refine
