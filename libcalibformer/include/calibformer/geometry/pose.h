#pragma once
/// @file Single-pose SE(3) and rotation conversions in Eigen (float64).
/// Conventions (docs/frames.md): T_a_b maps points from frame b to frame a; quaternions are
/// (w, x, y, z); Euler angles (rx, ry, rz) mean R = Rz(rz) * Ry(ry) * Rx(rx); radians, metres.
#include <vector>

#include <Eigen/Geometry>

namespace calibformer::geometry {

using Pose = Eigen::Isometry3d;  ///< rigid transform T_a_b, float64

/// 4x4 homogeneous matrix -> Pose. The last row must be (0, 0, 0, 1) (not checked).
Pose pose_from_matrix(const Eigen::Matrix4d& m);
/// Pose from translation [m] and rotation matrix.
Pose pose_from_rt(const Eigen::Matrix3d& r, const Eigen::Vector3d& t);
/// Pose from translation [m] and unit quaternion (w, x, y, z); q is normalised first.
Pose pose_from_tq(const Eigen::Vector3d& t, const Eigen::Vector4d& q_wxyz);

/// R = Rz(rz) * Ry(ry) * Rx(rx), euler = (rx, ry, rz) [rad].
Eigen::Matrix3d rotation_from_euler(const Eigen::Vector3d& euler);
/// Exact inverse of rotation_from_euler; ry in [-pi/2, pi/2]. At the singularity ry = +-pi/2 it
/// sets rz = 0 and puts the whole remaining rotation into rx.
Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& r);

/// Unit quaternion (w, x, y, z) with w >= 0 of a rotation matrix.
Eigen::Vector4d quaternion_from_rotation(const Eigen::Matrix3d& r);
/// Rotation matrix of a quaternion (w, x, y, z); q is normalised first.
Eigen::Matrix3d rotation_from_quaternion(const Eigen::Vector4d& q_wxyz);
/// The one place that converts Eigen's (x, y, z, w) storage to our (w, x, y, z).
Eigen::Vector4d quaternion_wxyz(const Eigen::Quaterniond& q);
/// Normalises q and flips its sign so that w >= 0 (q and -q are the same rotation).
Eigen::Vector4d canonical_quaternion(const Eigen::Vector4d& q_wxyz);

/// Axis-angle vector (unit axis * angle [rad], angle in [0, pi]) of a rotation matrix.
Eigen::Vector3d axis_angle_from_rotation(const Eigen::Matrix3d& r);
/// Rotation matrix of an axis-angle vector (axis * angle [rad]).
Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& v);

/// Geodesic angle [rad, in [0, pi]] of a rotation: the angle of its axis-angle form.
double rotation_angle(const Eigen::Matrix3d& r);
/// Geodesic angle [rad] between two rotations: rotation_angle(a * b^T).
double geodesic_distance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

/// max |R R^T - I| (elementwise), to judge whether a parsed rotation is orthonormal.
double orthonormality_error(const Eigen::Matrix3d& r);
/// Closest rotation matrix (SVD, det = +1).
Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& r);

/// Mean of rigid transforms: the arithmetic mean of the translations and the chordal L2 mean of
/// the rotations, i.e. the unit quaternion q maximising sum_i (q_i . q)^2, the principal
/// eigenvector of sum_i q_i q_i^T (Markley et al. 2007; q and -q count alike). For rotations a
/// few degrees apart it equals the geodesic mean to second order. An empty list gives the
/// identity.
Pose average_poses(const std::vector<Pose>& poses);

}  // namespace calibformer::geometry
