#pragma once
/// @file The 1-sigma of a refinement that covers what the data supports: a delete-one-group
/// jackknife, combined with the solver's covariance (docs/refine.md, "Uncertainty").
///
/// The Gauss-Newton covariance assumes independent residuals. Edge samples are not: the
/// samples of one wall, one pole or one frame err together, so the covariance of tens of
/// thousands of samples is far too small where a few structures decide the pose. The jackknife
/// measures instead how far the estimate moves when one group of the data is left out:
/// - groups are contiguous blocks of frames (`groups` of them) when there are at least
///   `min_frames_for_frame_groups` frames, so that neighbouring frames, which see the same
///   structures, fall into one group;
/// - with fewer frames, each frame is cut into vertical strips of its image (equal shares of
///   its edge samples, by azimuth in the camera frame), ceil(groups / frames) strips a frame.
/// Each group's estimate is one Gauss-Newton step from the full solution on the problem
/// without the group: d_g = -H_g^+ b_g, with H_g = J_g^T J_g and b_g = J_g^T r_g (J_g, r_g the
/// Jacobian and residuals without the group, at the solution), over the free components. The
/// jackknife covariance is (G - 1) / G * sum_g (d_g - mean d)(d_g - mean d)^T.
/// A bias common to all frames is invisible to any resampling of them: the edge samples are
/// the returns next to a depth step, not the step, and the image's edges are found to a
/// fraction of a pixel. The 1-sigma therefore adds, in quadrature, a localisation floor of
/// `floor_px` pixels: floor_px / fx about each axis, and floor_px * r / fx along each, r the
/// median range of the edge samples. The reported 1-sigma of each axis is
///   sqrt(jackknife^2 + floor^2)
/// (the covariance's in place of the jackknife's where the jackknife could not run), and not
/// known where the covariance is not (no more residuals than unknowns). With the translation
/// held (below three frames) the rotation's sigma is conditional on it: an error dt of the held
/// translation turns the rotation by up to about dt / r, which no resampling of the frames can
/// see; `held_translation_rad_per_m` reports that rate. The covariance alone
/// is no honest sigma: on synthetic drives it is 5-8 times the error for 16- and 32-beam
/// scans and half of it for 64-beam ones (docs/experiments/refine_sigma.md).
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibformer/refine/objectives.h"
#include "calibformer/refine/update.h"

namespace calibformer::refine {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct UncertaintyOptions {
  bool jackknife = true;  ///< false: the covariance alone
  /// Each group's estimate: a re-solve of the finest stage without the group (true), or one
  /// Gauss-Newton step from the full solution (false).
  bool resolve = true;
  int groups = 8;  ///< groups of the jackknife
  /// From this many frames the groups are blocks of frames, below it strips of the images.
  int min_frames_for_frame_groups = 4;
  /// The localisation floor in pixels of the finest stage (see the file comment): measured on
  /// 20 synthetic drives of four LiDARs, it brings the share of true errors within 2 sigma to
  /// 90 % with the median sigma 1.2-1.6 times the median error.
  double floor_px = 0.25;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// How the data was grouped: blocks of frames or strips of the images.
enum class Grouping { kFrames, kImageStrips };
std::string grouping_name(Grouping grouping);

/// The terms of a stage less one group each (UncertaintyOptions), and how they were grouped.
struct GroupedTerms {
  Grouping grouping = Grouping::kFrames;
  std::vector<std::vector<FrameTerms>> without_group;  ///< one entry per group
};

/// The estimates behind a refinement's 1-sigma, per camera axis (NaN where not known).
struct Uncertainty {
  bool jackknife = false;  ///< the jackknife ran
  Grouping grouping = Grouping::kFrames;
  int groups = 0;
  Eigen::Vector3d covariance_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d covariance_rotation_rad = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d jackknife_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d jackknife_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double floor_translation_m = 0.0;  ///< the localisation floor (UncertaintyOptions::floor_px)
  double floor_rotation_rad = 0.0;
  double edge_range_m = 0.0;  ///< the median range of the edge samples behind it
  /// With the translation held: how far an error of the held translation turns the rotation,
  /// about 1 / edge_range_m [rad per m]. The sigma does not include it (the held translation's
  /// error is not known to the refinement); 0 when the translation was refined.
  double held_translation_rad_per_m = 0.0;
  double seconds = 0.0;
};

/// The localisation floor of a stage's terms: floor_px / fx and floor_px * r / fx, fx the
/// frames' mean focal length and r the median range of their edge samples (of their NID
/// returns where they have none).
struct LocalisationFloor {
  double rotation_rad = 0.0;
  double translation_m = 0.0;
  double range_m = 0.0;
};
LocalisationFloor localisation_floor(const std::vector<FrameTerms>& terms, double floor_px);

/// The reported 1-sigma of one axis group (see the file comment): per axis
/// sqrt(base^2 + floor^2), base the jackknife's sigma or, where it is NaN, the covariance's;
/// NaN where the covariance's is.
Eigen::Vector3d combined_sigma(const Eigen::Vector3d& covariance,
                               const Eigen::Vector3d& jackknife,
                               double floor);

/// Splits one stage's terms into groups and returns, for each group, the terms without it.
GroupedTerms terms_without_each_group(const std::vector<FrameTerms>& terms,
                                      const UncertaintyOptions& options);

/// The normal equations of a least-squares problem at a point: H = J^T J, b = J^T r.
struct NormalEquations {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
};

/// One Gauss-Newton step from a solution, -H^+ b over the free components (0 for the held
/// ones): the estimate of the problem without one group, relative to the full solution.
Vector6d gauss_newton_step(const NormalEquations& equations, const std::array<bool, 6>& free);

/// The jackknife covariance of the estimates without each group, (G - 1) / G *
/// sum_g (d_g - mean d)(d_g - mean d)^T; NaN when fewer than 3 are given.
Matrix6d jackknife_covariance(const std::vector<Vector6d>& without_group);

}  // namespace calibformer::refine
