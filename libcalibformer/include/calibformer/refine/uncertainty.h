#pragma once
/// @file The 1-sigma of a refinement that covers what the data supports: a delete-one-group
/// jackknife, combined with the solver's covariance (docs/refine.md, "Uncertainty").
///
/// The Gauss-Newton covariance assumes independent residuals. Edge samples are not: the
/// samples of one wall, one pole or one frame err together, so the covariance of tens of
/// thousands of samples is far too small where a few structures decide the pose. The jackknife
/// measures instead how far the estimate moves when one group of the data is left out. The
/// groups (UncertaintyOptions::grouping):
/// - sectors (the default): the camera's view is cut into `groups` vertical sectors of equal
///   shares of the edge samples (by azimuth in the camera frame), and each group is one sector
///   of every frame. The frames of a drive see the same walls, poles and cars from a few metres
///   apart, so leaving out frames leaves every structure in; leaving out a sector leaves out
///   the structures in it, and measures how far the estimate depends on which structures
///   decide it. On a real drive this is 2-5 times the spread over frames, on synthetic streets
///   about the same (docs/experiments/refine_sigma.md);
/// - frames: contiguous blocks of frames when there are at least `min_frames_for_frame_groups`
///   frames (sectors below it).
/// Each group's estimate is the finest stage re-solved without the group (or, with `resolve`
/// off, one Gauss-Newton step from the full solution: d_g = -H_g^+ b_g, with H_g = J_g^T J_g and
/// b_g = J_g^T r_g at the solution, over the free components). The jackknife covariance is
/// (G - 1) / G * sum_g (d_g - mean d)(d_g - mean d)^T.
/// A bias common to all the data is invisible to any resampling of it: the edge samples are
/// the returns next to a depth step, not the step, and the image's edges are found to a
/// fraction of a pixel. The 1-sigma therefore adds, in quadrature, a localisation floor:
/// rotation_floor_px / fx about each axis, and translation_floor_px * r_t / fx along each. A
/// translation dt moves a sample at range r by fx * dt / r pixels, so the samples weigh in on
/// the translation as 1 / r^2, and r_t is the range of that weighting, the RMS-inverse range
/// 1 / sqrt(mean(1 / r^2)) of the edge samples (weighted as in the objective). The reported
/// 1-sigma of each axis is
///   sqrt(jackknife^2 + floor^2)
/// (the covariance's in place of the jackknife's where the jackknife could not run), and not
/// known where the covariance is not (no more residuals than unknowns). With the translation
/// held (below three frames) an error dt of the held translation turns the rotation's optimum
/// by A dt, which no resampling of the frames can see: A = -H_rr^+ H_rt from the normal
/// equations at the solution (H_rr the rotation's block of H = J^T J, H_rt its coupling to the
/// translation), about 1 / r in size, r the samples' range. The rotation's 1-sigma then adds, in
/// quadrature, the part sqrt(diag(A A^T)) * held_translation_sigma_m that a start translation
/// of that 1-sigma per axis gives it (UncertaintyOptions; 0: the sigma conditional on the held
/// translation).
/// The covariance alone is no honest sigma: on synthetic drives it is 5-8 times the error for
/// 16- and 32-beam scans and half of it for 64-beam ones (docs/experiments/refine_sigma.md).
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibformer/refine/objectives.h"
#include "calibformer/refine/update.h"

namespace calibformer::refine {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// How the jackknife groups the data (see the file comment).
enum class Grouping { kSectors, kFrames };
std::string grouping_name(Grouping grouping);

struct UncertaintyOptions {
  bool jackknife = true;  ///< false: the covariance alone
  /// Each group's estimate: a re-solve of the finest stage without the group (true), or one
  /// Gauss-Newton step from the full solution (false).
  bool resolve = true;
  int groups = 8;  ///< groups of the jackknife
  /// Sectors of the view across every frame, or blocks of frames: measured on four LiDARs'
  /// synthetic drives and on the KITTI-360 halves, the sectors cover the real drive too.
  Grouping grouping = Grouping::kSectors;
  /// With Grouping::kFrames, from this many frames the groups are blocks of frames, below it
  /// sectors.
  int min_frames_for_frame_groups = 4;
  /// The localisation floors in pixels (see the file comment), measured with the sector
  /// jackknife on 80 synthetic drives of four LiDARs and checked on 80 held-out ones
  /// (docs/experiments/refine_sigma.md, refine_finest_stage.md). The rotation's quarter pixel
  /// covers 95-96 % of its true errors, the median sigma 1.6-1.8 times the median error. The
  /// translation's is smaller, since a bias common to every edge sample is taken up by the
  /// rotation and hardly by the translation: 0.15 px is the largest of the floors tried at which
  /// each LiDAR's median sigma is at most twice its median error (97 % covered, 1.7 times the
  /// error; held out 97 %, 1.4-1.8 times per LiDAR; 0.18 px gave up to 2.2 times).
  double rotation_floor_px = 0.25;
  double translation_floor_px = 0.15;
  /// With the translation held: the 1-sigma per axis of the start's translation that the
  /// rotation's sigma allows for [m] (see the file comment). 3 cm is a start measured by hand or
  /// from drawings, within about +-5 cm per axis (a uniform +-5 cm has a 1-sigma of 2.9 cm).
  /// Without it a single frame's rotation sigma covers the truth in only 36-66 % of axis-trials
  /// (docs/experiments/refine_held_sigma.md).
  double held_translation_sigma_m = 0.03;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// The terms of a stage less one group each (UncertaintyOptions), and how they were grouped.
struct GroupedTerms {
  Grouping grouping = Grouping::kSectors;
  std::vector<std::vector<FrameTerms>> without_group;  ///< one entry per group
};

/// The estimates behind a refinement's 1-sigma, per camera axis (NaN where not known).
struct Uncertainty {
  bool jackknife = false;  ///< the jackknife ran
  Grouping grouping = Grouping::kSectors;
  int groups = 0;
  Eigen::Vector3d covariance_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d covariance_rotation_rad = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d jackknife_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d jackknife_rotation_rad = Eigen::Vector3d::Constant(NAN);
  /// The localisation floors (UncertaintyOptions::rotation_floor_px, translation_floor_px).
  double floor_translation_m = 0.0;
  double floor_rotation_rad = 0.0;
  double edge_range_m = 0.0;         ///< the median range of the edge samples behind it
  double translation_range_m = 0.0;  ///< their RMS-inverse range, the translation floor's
  /// With the translation held: how far an error of the held translation turns the rotation,
  /// about 1 / edge_range_m [rad per m]; 0 when the translation was refined.
  double held_translation_rad_per_m = 0.0;
  /// With the translation held: the rotation's 1-sigma per camera axis from the start's
  /// translation uncertainty (UncertaintyOptions::held_translation_sigma_m), included in the
  /// reported sigma; NaN when the translation was refined or the part is not known.
  Eigen::Vector3d held_translation_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double held_translation_sigma_m = 0.0;  ///< the start translation's 1-sigma it stands for
  double seconds = 0.0;
};

/// The localisation floor of a stage's terms: rotation_floor_px / fx and
/// translation_floor_px * r_t / fx, fx the frames' mean focal length and r_t the RMS-inverse
/// range of their edge samples, weighted as in the objective (of their NID returns,
/// unweighted, where they have none).
struct LocalisationFloor {
  double rotation_rad = 0.0;
  double translation_m = 0.0;
  double range_m = 0.0;              ///< the median range of the samples
  double translation_range_m = 0.0;  ///< r_t
};
LocalisationFloor localisation_floor(const std::vector<FrameTerms>& terms,
                                     double rotation_floor_px,
                                     double translation_floor_px);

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

/// The rotation's 1-sigma per axis that a held translation of `translation_sigma_m` per axis
/// gives it, translation_sigma_m * sqrt(diag(A A^T)) with A = -H_rr^+ H_rt (see the file
/// comment; a pseudo-inverse, so that a rotation axis the data leaves free moves nothing).
Eigen::Vector3d held_translation_sigma(const NormalEquations& equations,
                                       double translation_sigma_m);

/// The jackknife covariance of the estimates without each group, (G - 1) / G *
/// sum_g (d_g - mean d)(d_g - mean d)^T; NaN when fewer than 3 are given.
Matrix6d jackknife_covariance(const std::vector<Vector6d>& without_group);

}  // namespace calibformer::refine
