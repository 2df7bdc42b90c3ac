#pragma once
/// @file One consistent set of extrinsics for cameras whose relative poses are known
/// (`--rig ... --fit-pairs`, docs/cameras.md "Joint fit").
///
/// Each camera's own refinement gives T_c_lidar with a 1-sigma per camera axis; a `pairs:`
/// entry gives T_to_from exactly (from a camera calibration). Cameras linked by pairs form a
/// group with one unknown: the extrinsic of its first camera, T_ref_lidar, since every other
/// member's is T_c_ref * T_ref_lidar. Every member's estimate observes it as
/// T_c_ref^-1 * T_c_lidar, with its covariance carried into the reference camera's frame by the
/// adjoint. The fit is the information-weighted mean of these observations (Gauss-Newton on
/// the update of refine/update.h): the maximum-likelihood estimate when the cameras' errors
/// are independent and Gaussian with the reported sigmas, which is the joint least-squares fit
/// of all cameras' data under the pair constraint to the solver's quadratic approximation.
///
/// Whether the estimates agree with the pairs is tested, not assumed: chi2 = sum of each
/// observation's squared Mahalanobis distance from the fit, against the chi-square quantile
/// `RigFitOptions::consistency_quantile` of 6 (n - 1) degrees of freedom. A group of three or
/// more that fails the test is fitted again without each camera in turn; where the others then
/// agree, the camera whose removal leaves the least chi2 is the outlier, and the fit of the
/// others stands (the outlier takes the pose they imply). Otherwise the group is reported as
/// inconsistent: a camera, or a pair, is wrong, and the fit is not to be taken.
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "calibformer/geometry/pose.h"

namespace calibformer::refine {

/// One camera's own result.
struct RigFitCamera {
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);  ///< per camera axis
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  /// Whether the estimate enters the fit: refined, determined and with finite, positive sigmas.
  bool usable = false;
};

/// A known relative pose: T_to_from maps camera `from`'s points into camera `to`'s frame.
struct RigFitPair {
  size_t from = 0, to = 0;
  geometry::Pose T_to_from = geometry::Pose::Identity();
};

struct RigFitOptions {
  /// Quantile of the chi-square test of consistency (see the file comment).
  double consistency_quantile = 0.99;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// One camera after the fit.
struct RigFitResult {
  bool fitted = false;      ///< its group has at least 2 usable cameras
  bool consistent = false;  ///< its group's fit passed the chi-square test
  bool outlier = false;     ///< left out of its group's fit: its estimate disagreed
  size_t group = 0;         ///< index of the group's first camera
  int group_usable = 0;     ///< usable cameras in the group
  double chi2 = NAN;        ///< the statistic of the group's fit
  double chi2_limit = NAN;  ///< the quantile it is tested against
  geometry::Pose T_cam_lidar = geometry::Pose::Identity();  ///< the fit (where fitted)
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
};

/// The fit of every group of cameras linked by `pairs` (one result per camera, in order).
/// A group's poses follow the first pair that reaches each camera from the group's first
/// camera; further pairs of the group close loops and are not used. @throws InvalidArgument for a
/// pair naming a camera out of range.
std::vector<RigFitResult> fit_rig(const std::vector<RigFitCamera>& cameras,
                                  const std::vector<RigFitPair>& pairs,
                                  const RigFitOptions& options = {});

/// The chi-square quantile q of k degrees of freedom (Wilson-Hilferty; within 1 % from k = 6).
double chi_square_quantile(double q, int k);

}  // namespace calibformer::refine
