#include "calibformer/refine/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/QR>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

namespace calibformer::refine {
namespace {

/// A point's key for the sectors of the view: its azimuth in the camera frame (x / z grows left to
/// right across the image for points in front of the camera).
double strip_key(const Eigen::Vector3d& p) { return std::atan2(p.x(), p.z()); }

/// The `strips` - 1 inner boundaries that cut `keys` into equal shares.
std::vector<double> strip_bounds(std::vector<double> keys, int strips) {
  std::vector<double> bounds;
  if (keys.empty()) return bounds;
  std::sort(keys.begin(), keys.end());
  for (int s = 1; s < strips; ++s) {
    bounds.push_back(keys[keys.size() * static_cast<size_t>(s) / static_cast<size_t>(strips)]);
  }
  return bounds;
}

int strip_of(double key, const std::vector<double>& bounds) {
  return static_cast<int>(std::upper_bound(bounds.begin(), bounds.end(), key) - bounds.begin());
}

/// `terms` without the points of strip `strip` (of `bounds`).
FrameTerms without_strip(const FrameTerms& terms, const std::vector<double>& bounds, int strip) {
  FrameTerms out;
  out.level = terms.level;
  out.camera = terms.camera;
  for (size_t i = 0; i < terms.edge_points.size(); ++i) {
    if (strip_of(strip_key(terms.edge_points[i]), bounds) == strip) continue;
    out.edge_points.push_back(terms.edge_points[i]);
    out.edge_weights.push_back(terms.edge_weights[i]);
    out.edge_orientation.push_back(terms.edge_orientation[i]);
  }
  for (size_t i = 0; i < terms.nid_points.size(); ++i) {
    if (strip_of(strip_key(terms.nid_points[i]), bounds) == strip) continue;
    out.nid_points.push_back(terms.nid_points[i]);
    out.nid_intensity.push_back(terms.nid_intensity[i]);
  }
  return out;
}

/// The ranges of the samples that the floor stands on, with their weights: the edge samples,
/// or the NID returns (weight 1) where there is no edge sample.
std::vector<std::pair<double, double>> floor_samples(const std::vector<FrameTerms>& terms) {
  std::vector<std::pair<double, double>> out;
  for (const auto& t : terms) {
    for (size_t i = 0; i < t.edge_points.size(); ++i) {
      out.emplace_back(t.edge_points[i].norm(), t.edge_weights[i]);
    }
  }
  if (!out.empty()) return out;
  for (const auto& t : terms) {
    for (const auto& p : t.nid_points) out.emplace_back(p.norm(), 1.0);
  }
  return out;
}

/// Groups of contiguous frames: frame f is in group f * G / N.
GroupedTerms frame_groups(const std::vector<FrameTerms>& terms, int groups) {
  GroupedTerms out;
  out.grouping = Grouping::kFrames;
  const size_t n = terms.size();
  const size_t g_count = std::min(n, static_cast<size_t>(groups));
  for (size_t g = 0; g < g_count; ++g) {
    std::vector<FrameTerms> kept;
    for (size_t f = 0; f < n; ++f) {
      if (f * g_count / n != g) kept.push_back(terms[f]);
    }
    out.without_group.push_back(std::move(kept));
  }
  return out;
}

/// Groups of sectors of the view: the `groups` - 1 azimuth bounds cut every frame's edge
/// samples (its NID returns where no frame has any) into sectors of equal shares of them all,
/// and group s leaves out sector s of every frame.
GroupedTerms sector_groups(const std::vector<FrameTerms>& terms, int groups) {
  GroupedTerms out;
  out.grouping = Grouping::kSectors;
  const bool any_edges = std::any_of(terms.begin(), terms.end(),
                                     [](const FrameTerms& t) { return !t.edge_points.empty(); });
  std::vector<double> keys;
  for (const auto& t : terms) {
    for (const auto& p : any_edges ? t.edge_points : t.nid_points) keys.push_back(strip_key(p));
  }
  const std::vector<double> bounds = strip_bounds(std::move(keys), groups);
  if (bounds.empty()) return out;  // nothing to cut
  for (int s = 0; s < groups; ++s) {
    std::vector<FrameTerms> kept;
    kept.reserve(terms.size());
    for (const auto& t : terms) kept.push_back(without_strip(t, bounds, s));
    out.without_group.push_back(std::move(kept));
  }
  return out;
}

/// H^+ rhs through a pseudo-inverse of the normal matrix H: a direction the data leaves free
/// (a singular value below 1e-9 of the largest) moves nothing.
template <typename Matrix, typename Rhs>
Rhs pseudo_solve(const Matrix& H, const Rhs& rhs) {
  Eigen::CompleteOrthogonalDecomposition<Matrix> cod(H);
  cod.setThreshold(1e-9);
  return cod.solve(rhs);
}

}  // namespace

void UncertaintyOptions::validate() const {
  if (groups < 3 || groups > 100) {
    throw ConfigError(str("refine.uncertainty.groups = ", groups, ", expected in [3, 100]"));
  }
  for (const auto& [name, px] : {std::pair{"rotation_floor_px", rotation_floor_px},
                                 std::pair{"translation_floor_px", translation_floor_px}}) {
    if (!(px >= 0.0 && px <= 10.0)) {
      throw ConfigError(str("refine.uncertainty.", name, " = ", px, ", expected in [0, 10]"));
    }
  }
  if (!(held_translation_sigma_m >= 0.0 && held_translation_sigma_m <= 1.0)) {
    throw ConfigError(str("refine.uncertainty.held_translation_sigma_m = ",
                          held_translation_sigma_m, ", expected in [0, 1] m"));
  }
  if (min_frames_for_frame_groups < 3) {
    throw ConfigError(str("refine.uncertainty.min_frames_for_frame_groups = ",
                          min_frames_for_frame_groups, ", expected at least 3"));
  }
}

std::string grouping_name(Grouping grouping) {
  return grouping == Grouping::kFrames ? "frames" : "sectors";
}

GroupedTerms terms_without_each_group(const std::vector<FrameTerms>& terms,
                                      const UncertaintyOptions& options) {
  options.validate();
  if (options.grouping == Grouping::kFrames &&
      terms.size() >= static_cast<size_t>(options.min_frames_for_frame_groups)) {
    return frame_groups(terms, options.groups);
  }
  return sector_groups(terms, options.groups);
}

Vector6d gauss_newton_step(const NormalEquations& e, const std::array<bool, 6>& free) {
  std::vector<int> index;
  for (int i = 0; i < 6; ++i) {
    if (free[static_cast<size_t>(i)]) index.push_back(i);
  }
  Vector6d step = Vector6d::Zero();
  const auto k = static_cast<Eigen::Index>(index.size());
  if (k == 0) return step;
  Eigen::MatrixXd H(k, k);
  Eigen::VectorXd b(k);
  for (Eigen::Index r = 0; r < k; ++r) {
    b[r] = e.b[index[static_cast<size_t>(r)]];
    for (Eigen::Index c = 0; c < k; ++c) {
      H(r, c) = e.H(index[static_cast<size_t>(r)], index[static_cast<size_t>(c)]);
    }
  }
  const Eigen::VectorXd d = pseudo_solve(H, Eigen::VectorXd(-b));
  for (Eigen::Index r = 0; r < k; ++r) step[index[static_cast<size_t>(r)]] = d[r];
  return step;
}

Eigen::Vector3d held_translation_sigma(const NormalEquations& e, double translation_sigma_m) {
  const Eigen::Matrix3d H_rr = e.H.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d H_rt = e.H.bottomLeftCorner<3, 3>();
  const Eigen::Matrix3d A = -pseudo_solve(H_rr, H_rt);
  return translation_sigma_m * (A * A.transpose()).diagonal().cwiseSqrt();
}

Matrix6d jackknife_covariance(const std::vector<Vector6d>& steps) {
  const auto g = static_cast<double>(steps.size());
  if (steps.size() < 3) return Matrix6d::Constant(NAN);
  Vector6d mean = Vector6d::Zero();
  for (const auto& s : steps) mean += s / g;
  Matrix6d cov = Matrix6d::Zero();
  for (const auto& s : steps) cov += (s - mean) * (s - mean).transpose();
  return cov * ((g - 1.0) / g);
}

LocalisationFloor localisation_floor(const std::vector<FrameTerms>& terms,
                                     double rotation_floor_px,
                                     double translation_floor_px) {
  LocalisationFloor out;
  if (terms.empty()) return out;
  double fx = 0.0;
  for (const auto& t : terms) fx += t.camera.fx() / static_cast<double>(terms.size());
  std::vector<std::pair<double, double>> samples = floor_samples(terms);
  double weight = 0.0, inverse_square = 0.0;
  for (const auto& [range, w] : samples) {
    if (range <= 0.0) continue;
    weight += w;
    inverse_square += w / (range * range);
  }
  if (weight > 0.0) out.translation_range_m = 1.0 / std::sqrt(inverse_square / weight);
  if (!samples.empty()) {
    auto mid = samples.begin() + static_cast<std::ptrdiff_t>(samples.size() / 2);
    std::nth_element(samples.begin(), mid, samples.end());
    out.range_m = mid->first;
  }
  out.rotation_rad = rotation_floor_px / fx;
  out.translation_m = translation_floor_px * out.translation_range_m / fx;
  return out;
}

Eigen::Vector3d combined_sigma(const Eigen::Vector3d& covariance,
                               const Eigen::Vector3d& jackknife,
                               double floor) {
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    const double base = std::isnan(jackknife[i]) ? covariance[i] : jackknife[i];
    out[i] = std::isnan(covariance[i]) ? NAN : std::hypot(base, floor);
  }
  return out;
}

}  // namespace calibformer::refine
