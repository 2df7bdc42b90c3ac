#pragma once
/// @file Scan motion: ego-motion between consecutive scans and de-skewing.
///
/// A spinning LiDAR takes one revolution (`period_s`, 0.1 s at 10 Hz) to write a scan, so on a
/// moving vehicle each return is in the sensor frame of its own instant. KITTI-360 and KITTI's
/// raw recordings store scans so; KITTI's odometry benchmark stores them motion-compensated, which
/// seam_step_m tells apart. A return's time follows from its azimuth: the sweep starts and ends at
/// `seam_azimuth_rad` and turns by `rotation` (-1: clockwise seen from above, as Velodyne
/// sensors spin; the storage order of a KITTI scan runs the other way and says nothing about
/// time); the scan's time stamp, when the cameras are triggered, is the instant the sensor faces
/// `reference_azimuth_rad`. The defaults are KITTI's: the sweep starts and ends behind the car
/// and the cameras fire when the sensor faces forward (docs/refine.md "Scan motion"). De-skewing
/// moves every return into the sensor frame of that instant, for a constant velocity:
///   p_ref = [R(dt * w) | dt * v] * p,   dt = t(return) - t(reference),
/// with (v [m/s], w [rad/s]) the sensor's velocity in its own frame. The velocity comes from
/// the motion between consecutive scans, T_a_b (scan b's frame in scan a's), found by
/// point-to-plane ICP: nanoflann k-d trees and a Gauss-Newton solve of the 6x6 normal
/// equations with Huber weights (docs/experiments/refine_solver_design.md says why not Open3D or
/// Ceres here).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "calibformer/geometry/pose.h"
#include "calibformer/refine/scan.h"
#include "calibformer/refine/update.h"

namespace calibformer::refine {

struct ScanTiming {
  double period_s = 0.1;               ///< one revolution [s]
  double seam_azimuth_rad = M_PI;      ///< where a sweep starts and ends [rad]
  double reference_azimuth_rad = 0.0;  ///< azimuth at the scan's time stamp [rad]
  int rotation = -1;                   ///< +1 counter-clockwise, -1 clockwise (seen from above)
};

/// Time of every return relative to the scan's time stamp [s], in scan order. A scan with
/// per-point times (Scan::time_s, from PCD/PLY) uses them, relative to the median time of its
/// returns within 2 deg of the reference azimuth; others take the time from the azimuth and
/// `timing`.
std::vector<double> return_times(const Scan& scan, const ScanTiming& timing);

/// Moves every return to the sensor frame at the time stamp (see the file comment).
/// velocity: (v [m/s], w [rad/s]) in the LiDAR frame.
void deskew_scan(Scan& scan, const Vector6d& velocity, const ScanTiming& timing);

/// The constant velocity that moves the sensor by T_a_b (scan b's frame in scan a's) in dt_s.
Vector6d velocity_from_motion(const geometry::Pose& T_a_b, double dt_s);

struct IcpOptions {
  double voxel_m = 0.5;      ///< both scans are reduced to one centroid per voxel
  double min_range_m = 3.0;  ///< returns used, by range [m]
  double max_range_m = 50.0;
  int normal_neighbours = 10;  ///< target normals from this many neighbours
  std::vector<double> max_distances_m = {1.5, 0.6, 0.3};  ///< correspondence gate per round
  int iterations_per_round = 6;
  double huber_m = 0.1;  ///< Huber threshold of the point-to-plane residual [m]
};

struct IcpResult {
  geometry::Pose T_target_source = geometry::Pose::Identity();
  double rms_m = 0.0;   ///< point-to-plane rms of the last iteration's inliers
  int64_t inliers = 0;  ///< correspondences within the last gate
  int iterations = 0;
};

/// Aligns `source` to `target` (both LiDAR frames) starting from `init`.
/// @throws InvalidArgument when either scan has fewer than 100 usable points.
IcpResult icp_point_to_plane(const std::vector<Eigen::Vector3f>& source,
                             const std::vector<Eigen::Vector3f>& target,
                             const geometry::Pose& init,
                             const IcpOptions& options);

/// The step in horizontal range across the sweep's seam [m]: per ring, the median range of the
/// returns (3 to 40 m) swept in the last degree before the seam minus that of the returns in the
/// first degree after it, then the median over the rings that have at least two returns on each
/// side. The two sides look at nearly the same surface (the road and whatever stands behind the
/// car) 0.1 s apart. A scan as a spinning LiDAR writes it, every return in the sensor frame of its
/// own instant, shows no step; one whose returns were moved into a single frame (motion-
/// compensated, e.g. KITTI's odometry benchmark) shows the sensor's travel in one sweep.
/// NaN when fewer than `min_rings` rings qualify.
double seam_step_m(const Scan& scan, const ScanTiming& timing, int min_rings = 5);

/// The median azimuth at which the scan's rings start (where the stored sweep is cut).
double estimate_seam_azimuth(const Scan& scan);

}  // namespace calibformer::refine
