#include "calibformer/refine/rig_fit.h"

#include <cmath>
#include <deque>
#include <optional>

#include <Eigen/Cholesky>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/refine/update.h"

namespace calibformer::refine {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

/// The first-order map of an update xi = (rho, phi) under conjugation by A:
/// A exp(xi) A^-1 = exp(adjoint(A) xi).
Matrix6d adjoint(const geometry::Pose& A) {
  const Eigen::Matrix3d R = A.linear();
  Matrix6d m = Matrix6d::Zero();
  m.topLeftCorner<3, 3>() = R;
  m.topRightCorner<3, 3>() = hat(A.translation()) * R;
  m.bottomRightCorner<3, 3>() = R;
  return m;
}

Matrix6d covariance_of(const RigFitCamera& c) {
  Eigen::Matrix<double, 6, 1> sigma;
  sigma << c.sigma_translation_m, c.sigma_rotation_rad;
  return sigma.array().square().matrix().asDiagonal();
}

bool sigmas_usable(const RigFitCamera& c) {
  return c.usable && (c.sigma_translation_m.array() > 0.0).all() &&
         (c.sigma_rotation_rad.array() > 0.0).all() && c.sigma_translation_m.allFinite() &&
         c.sigma_rotation_rad.allFinite();
}

/// T_c_ref of every camera reached from `ref` through the pairs (breadth first).
std::vector<std::optional<geometry::Pose>> poses_from(size_t ref,
                                                      size_t cameras,
                                                      const std::vector<RigFitPair>& pairs) {
  std::vector<std::optional<geometry::Pose>> T_c_ref(cameras);
  T_c_ref[ref] = geometry::Pose::Identity();
  std::deque<size_t> queue = {ref};
  while (!queue.empty()) {
    const size_t c = queue.front();
    queue.pop_front();
    for (const RigFitPair& p : pairs) {
      if (p.from == c && !T_c_ref[p.to]) {
        T_c_ref[p.to] = p.T_to_from * *T_c_ref[c];
        queue.push_back(p.to);
      } else if (p.to == c && !T_c_ref[p.from]) {
        T_c_ref[p.from] = p.T_to_from.inverse() * *T_c_ref[c];
        queue.push_back(p.from);
      }
    }
  }
  return T_c_ref;
}

/// One observation of the reference camera's extrinsic: the camera, the pose and its
/// information.
struct Observation {
  size_t camera = 0;
  geometry::Pose T_ref_lidar;
  Matrix6d information;
};

/// The information-weighted mean of the observations (Gauss-Newton from the first one), its
/// covariance, chi2 and the test of chi2.
struct GroupFit {
  geometry::Pose T_ref_lidar;
  Matrix6d covariance;
  double chi2 = 0.0;
  double limit = NAN;
  bool consistent = false;
};

GroupFit weighted_mean(const std::vector<Observation>& obs, const RigFitOptions& options) {
  GroupFit fit{obs.front().T_ref_lidar, Matrix6d::Zero()};
  Matrix6d H = Matrix6d::Zero();
  for (const auto& o : obs) H += o.information;
  const Eigen::LDLT<Matrix6d> solver(H);
  for (int iteration = 0; iteration < 10; ++iteration) {
    Vector6d b = Vector6d::Zero();
    for (const auto& o : obs) b += o.information * update_between(o.T_ref_lidar, fit.T_ref_lidar);
    const Vector6d step = solver.solve(b);
    fit.T_ref_lidar = apply_update(step, fit.T_ref_lidar);
    if (step.norm() < 1e-12) break;
  }
  for (const auto& o : obs) {
    const Vector6d d = update_between(o.T_ref_lidar, fit.T_ref_lidar);
    fit.chi2 += d.dot(o.information * d);
  }
  fit.covariance = solver.solve(Matrix6d::Identity());
  fit.limit =
      chi_square_quantile(options.consistency_quantile, 6 * (static_cast<int>(obs.size()) - 1));
  fit.consistent = fit.chi2 <= fit.limit;
  return fit;
}

/// The usable members' observations of the reference camera's extrinsic.
std::vector<Observation> observations(const std::vector<RigFitCamera>& cameras,
                                      const std::vector<std::optional<geometry::Pose>>& T_c_ref) {
  std::vector<Observation> obs;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!T_c_ref[c] || !sigmas_usable(cameras[c])) continue;
    const geometry::Pose T_ref_c = T_c_ref[c]->inverse();
    const Matrix6d A = adjoint(T_ref_c);
    const Matrix6d covariance = A * covariance_of(cameras[c]) * A.transpose();
    obs.push_back({c, T_ref_c * cameras[c].T_cam_lidar, covariance.inverse()});
  }
  return obs;
}

/// The fit of all observations where they agree. Otherwise, with three or more, the fit
/// without the one camera whose removal leaves the others agreeing with the least chi2
/// (`outlier` names it); failing that, the fit of all, inconsistent.
GroupFit robust_fit(const std::vector<Observation>& obs,
                    const RigFitOptions& options,
                    std::optional<size_t>* outlier) {
  const GroupFit all = weighted_mean(obs, options);
  if (all.consistent || obs.size() < 3) return all;
  std::optional<GroupFit> best;
  for (size_t k = 0; k < obs.size(); ++k) {
    std::vector<Observation> rest = obs;
    rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(k));
    GroupFit fit = weighted_mean(rest, options);
    if (fit.consistent && (!best || fit.chi2 < best->chi2)) {
      best = fit;
      *outlier = obs[k].camera;
    }
  }
  return best ? *best : all;
}

/// Fits the group of `ref` into `results` (its members are those `T_c_ref` reaches).
void fit_group(size_t ref,
               const std::vector<RigFitCamera>& cameras,
               const std::vector<std::optional<geometry::Pose>>& T_c_ref,
               const RigFitOptions& options,
               std::vector<RigFitResult>* results) {
  const std::vector<Observation> obs = observations(cameras, T_c_ref);
  std::optional<size_t> outlier;
  const std::optional<GroupFit> fit =
      obs.size() >= 2 ? std::optional<GroupFit>(robust_fit(obs, options, &outlier)) : std::nullopt;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!T_c_ref[c]) continue;
    RigFitResult& r = (*results)[c];
    r.group = ref;
    r.group_usable = static_cast<int>(obs.size());
    if (!fit) continue;
    r.fitted = true;
    r.outlier = outlier == c;
    r.chi2 = fit->chi2;
    r.chi2_limit = fit->limit;
    r.consistent = fit->consistent;
    r.T_cam_lidar = *T_c_ref[c] * fit->T_ref_lidar;
    const Matrix6d A = adjoint(*T_c_ref[c]);
    const Vector6d variance = (A * fit->covariance * A.transpose()).diagonal();
    r.sigma_translation_m = variance.head<3>().cwiseSqrt();
    r.sigma_rotation_rad = variance.tail<3>().cwiseSqrt();
  }
}

}  // namespace

void RigFitOptions::validate() const {
  if (!(consistency_quantile > 0.5 && consistency_quantile < 1.0)) {
    throw ConfigError(str("refine.rig_fit.consistency_quantile = ", consistency_quantile,
                          ", expected in (0.5, 1)"));
  }
}

double chi_square_quantile(double q, int k) {
  // The standard normal quantile of q by bisection on erfc, then Wilson-Hilferty.
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < q ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi), a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}

std::vector<RigFitResult> fit_rig(const std::vector<RigFitCamera>& cameras,
                                  const std::vector<RigFitPair>& pairs,
                                  const RigFitOptions& options) {
  options.validate();
  for (const RigFitPair& p : pairs) {
    CALIBFORMER_CHECK(
        p.from < cameras.size() && p.to < cameras.size() && p.from != p.to,
        str("fit_rig: pair ", p.from, " -> ", p.to, " of ", cameras.size(), " cameras"));
  }
  std::vector<RigFitResult> results(cameras.size());
  std::vector<bool> grouped(cameras.size(), false);
  for (size_t ref = 0; ref < cameras.size(); ++ref) {
    if (grouped[ref]) continue;
    const auto T_c_ref = poses_from(ref, cameras.size(), pairs);
    for (size_t c = 0; c < cameras.size(); ++c) grouped[c] = grouped[c] || T_c_ref[c].has_value();
    fit_group(ref, cameras, T_c_ref, options, &results);
  }
  return results;
}

}  // namespace calibformer::refine
