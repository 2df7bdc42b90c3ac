#include "calibformer/geometry/pose.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace calibformer::geometry {

Pose pose_from_matrix(const Eigen::Matrix4d& m) {
  Pose p = Pose::Identity();
  p.matrix() = m;
  return p;
}

Pose pose_from_rt(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  Pose p = Pose::Identity();
  p.linear() = r;
  p.translation() = t;
  return p;
}

Pose pose_from_tq(const Eigen::Vector3d& t, const Eigen::Vector4d& q_wxyz) {
  return pose_from_rt(rotation_from_quaternion(q_wxyz), t);
}

Eigen::Matrix3d rotation_from_euler(const Eigen::Vector3d& e) {
  const Eigen::Matrix3d rx = Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return rz * ry * rx;
}

Eigen::Vector3d euler_from_rotation(const Eigen::Matrix3d& r) {
  // R = Rz Ry Rx: R(2,0) = -sin(ry), R(2,1) = cos(ry) sin(rx), R(2,2) = cos(ry) cos(rx),
  // R(1,0) = sin(rz) cos(ry), R(0,0) = cos(rz) cos(ry).
  const double sy = std::clamp(-r(2, 0), -1.0, 1.0);
  const double cy = std::hypot(r(0, 0), r(1, 0));
  if (cy < 1e-9) {  // gimbal lock: only rx - rz (or rx + rz) is defined; put it all into rx
    const double ry = sy > 0 ? M_PI / 2 : -M_PI / 2;
    const double rx = std::atan2(sy > 0 ? r(0, 1) : -r(0, 1), r(1, 1));
    return {rx, ry, 0.0};
  }
  return {std::atan2(r(2, 1), r(2, 2)), std::atan2(sy, cy), std::atan2(r(1, 0), r(0, 0))};
}

Eigen::Vector4d quaternion_wxyz(const Eigen::Quaterniond& q) {
  return {q.w(), q.x(), q.y(), q.z()};
}

Eigen::Vector4d canonical_quaternion(const Eigen::Vector4d& q_wxyz) {
  Eigen::Vector4d q = q_wxyz.normalized();
  if (q[0] < 0) q = -q;
  return q;
}

Eigen::Vector4d quaternion_from_rotation(const Eigen::Matrix3d& r) {
  return canonical_quaternion(quaternion_wxyz(Eigen::Quaterniond(r)));
}

Eigen::Matrix3d rotation_from_quaternion(const Eigen::Vector4d& q_wxyz) {
  const Eigen::Vector4d q = q_wxyz.normalized();
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
}

Eigen::Vector3d axis_angle_from_rotation(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);  // angle in [0, pi]
  return aa.axis() * aa.angle();
}

Eigen::Matrix3d rotation_from_axis_angle(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, v / angle).toRotationMatrix();
}

double rotation_angle(const Eigen::Matrix3d& r) {
  // atan2 of (|axis * sin|, cos) is accurate for small and large angles alike.
  const Eigen::Vector3d s(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  return std::atan2(0.5 * s.norm(), 0.5 * (r.trace() - 1.0));
}

double geodesic_distance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return rotation_angle(a * b.transpose());
}

double orthonormality_error(const Eigen::Matrix3d& r) {
  return (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& r) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Pose average_poses(const std::vector<Pose>& poses) {
  if (poses.empty()) return Pose::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (const Pose& p : poses) {
    t += p.translation();
    const Eigen::Vector4d q = quaternion_from_rotation(p.linear());
    m += q * q.transpose();
  }
  // Eigenvalues in increasing order: the last column belongs to the largest.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(m);
  return pose_from_tq(t / static_cast<double>(poses.size()),
                      canonical_quaternion(eig.eigenvectors().col(3)));
}

}  // namespace calibformer::geometry
