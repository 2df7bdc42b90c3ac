#include "calibformer/io/kitti_calib.h"

#include <cmath>
#include <initializer_list>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

#include "kitti_text_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;
using detail::KeyValueText;

namespace {
/// Tolerance on the zeros and the one of a pinhole K = [fx s cx; 0 fy cy; 0 0 1].
constexpr double kPinholeTolerance = 1e-9;

Matrix34d matrix34(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(v.data());
}

Eigen::Matrix3d matrix3(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.data());
}

/// @throws FormatError when P[:, :3] is not K = [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0.
void check_pinhole(const Matrix34d& p, const std::string& where) {
  const bool ok =
      p.allFinite() && p(0, 0) > 0 && p(1, 1) > 0 && std::abs(p(1, 0)) <= kPinholeTolerance &&
      std::abs(p(2, 0)) <= kPinholeTolerance && std::abs(p(2, 1)) <= kPinholeTolerance &&
      std::abs(p(2, 2) - 1.0) <= kPinholeTolerance;
  if (!ok) {
    throw FormatError(str(where, ": not a pinhole projection: K = P[:, :3] has fx = ", p(0, 0),
                          ", fy = ", p(1, 1), " and last row (", p(2, 0), ", ", p(2, 1), ", ",
                          p(2, 2), "); expected fx, fy > 0 and (0, 0, 1)"));
  }
}

/// The first of `keys` present in the file, else the first one (so the error names it).
std::string pick_key(const KeyValueText& text, std::initializer_list<const char*> keys) {
  for (const char* key : keys) {
    if (text.has(key)) return key;
  }
  return *keys.begin();
}

/// P0..P3 under the given key names; P2 must be a pinhole projection.
std::array<Matrix34d, 4> read_projections(const KeyValueText& text,
                                          const std::array<const char*, 4>& keys) {
  std::array<Matrix34d, 4> p;
  for (std::size_t i = 0; i < 4; ++i) {
    const auto kv = text.numbers(keys[i], 12);
    p[i] = matrix34(kv.values);
    if (i == 2) check_pinhole(p[i], kv.where);
  }
  return p;
}

Eigen::Matrix3d read_rotation(const KeyValueText& text, const std::string& key) {
  const auto kv = text.numbers(key, 9);
  return detail::checked_rotation(matrix3(kv.values), kv.where);
}

/// A 3x4 [R | t] key; R is checked and orthonormalised.
geometry::Pose read_rigid34(const KeyValueText& text, const std::string& key) {
  const auto kv = text.numbers(key, 12);
  const Matrix34d m = matrix34(kv.values);
  return geometry::pose_from_rt(detail::checked_rotation(m.leftCols<3>(), kv.where), m.col(3));
}

/// make_kitti_calib for the values read from `source` (a file, or the raw calibration folder).
/// @throws FormatError naming `source` when T_cam_lidar overflows (a tiny fx with a huge
///         P2[0, 3], say): an accepted calibration has finite numbers only.
KittiCalib calib_from_source(const fs::path& source,
                             const std::array<Matrix34d, 4>& p,
                             const Eigen::Matrix3d& r0,
                             const geometry::Pose& tr,
                             CalibFormat format) {
  KittiCalib calib = make_kitti_calib(p, r0, tr, format);
  if (!calib.T_cam_lidar.matrix().allFinite()) {
    const Eigen::Vector3d t = calib.T_cam_lidar.translation();
    throw FormatError(str(source.string(), ": T_cam_lidar = [I | K^-1 P2[:, 3]] * R0_rect * ",
                          "Tr has translation (", t.x(), ", ", t.y(), ", ", t.z(), ") with ",
                          "P2's fx = ", p[2](0, 0), ", fy = ", p[2](1, 1),
                          ", expected finite numbers"));
  }
  return calib;
}

KittiCalib odometry_calib(const KeyValueText& text) {
  const auto p = read_projections(text, {"P0", "P1", "P2", "P3"});
  // Tr already maps the LiDAR to rectified camera 0, so R0_rect is the identity.
  return calib_from_source(text.path(), p, Eigen::Matrix3d::Identity(), read_rigid34(text, "Tr"),
                           CalibFormat::kOdometry);
}

KittiCalib object_calib(const KeyValueText& text) {
  // KITTI tracking calibs name the same matrices R_rect and Tr_velo_cam.
  const auto p = read_projections(text, {"P0", "P1", "P2", "P3"});
  const auto r0 = read_rotation(text, pick_key(text, {"R0_rect", "R_rect"}));
  const auto tr = read_rigid34(text, pick_key(text, {"Tr_velo_to_cam", "Tr_velo_cam"}));
  return calib_from_source(text.path(), p, r0, tr, CalibFormat::kObject);
}
}  // namespace

KittiCalib make_kitti_calib(const std::array<Matrix34d, 4>& P,
                            const Eigen::Matrix3d& R0_rect,
                            const geometry::Pose& Tr_velo_to_cam,
                            CalibFormat format) {
  check_pinhole(P[2], "KITTI calibration P2");
  KittiCalib calib;
  calib.P = P;
  calib.R0_rect = R0_rect;
  calib.Tr_velo_to_cam = Tr_velo_to_cam;
  calib.format = format;
  calib.K = P[2].leftCols<3>();
  // P2 = K [I | b] with the exact baseline b = K^-1 P2[:, 3] (K is upper triangular).
  const Eigen::Vector3d baseline = calib.K.triangularView<Eigen::Upper>().solve(P[2].col(3));
  geometry::Pose rect = geometry::Pose::Identity();
  rect.linear() = R0_rect;
  calib.T_cam_lidar = Eigen::Translation3d(baseline) * rect * Tr_velo_to_cam;
  return calib;
}

KittiCalib with_extrinsic(const KittiCalib& calib, const geometry::Pose& T_cam_lidar) {
  const Eigen::Vector3d baseline = calib.K.triangularView<Eigen::Upper>().solve(calib.P[2].col(3));
  geometry::Pose rect_inverse = geometry::Pose::Identity();
  rect_inverse.linear() = calib.R0_rect.transpose();
  KittiCalib out = calib;
  out.Tr_velo_to_cam = rect_inverse * Eigen::Translation3d(-baseline) * T_cam_lidar;
  out.T_cam_lidar = T_cam_lidar;
  return out;
}

KittiCalib read_kitti_odometry_calib(const fs::path& path) {
  return odometry_calib(KeyValueText::read(path));
}

KittiCalib read_kitti_object_calib(const fs::path& path) {
  return object_calib(KeyValueText::read(path));
}

KittiCalib read_kitti_raw_calib(const fs::path& folder) {
  if (!fs::is_directory(folder)) {
    throw IoError(str("cannot read KITTI raw calibration: '", folder.string(),
                      "' is not a folder (expected calib_cam_to_cam.txt and "
                      "calib_velo_to_cam.txt inside)"));
  }
  const auto cam = KeyValueText::read(folder / "calib_cam_to_cam.txt");
  const auto velo = KeyValueText::read(folder / "calib_velo_to_cam.txt");
  const auto p = read_projections(cam, {"P_rect_00", "P_rect_01", "P_rect_02", "P_rect_03"});
  const auto r0 = read_rotation(cam, "R_rect_00");
  const auto r = read_rotation(velo, "R");
  const auto t = velo.numbers("T", 3).values;
  return calib_from_source(folder, p, r0,
                           geometry::pose_from_rt(r, Eigen::Vector3d(t[0], t[1], t[2])),
                           CalibFormat::kRaw);
}

KittiCalib read_kitti_calib(const fs::path& path) {
  if (fs::is_directory(path)) return read_kitti_raw_calib(path);
  const auto text = KeyValueText::read(path);
  if (text.has("Tr")) return odometry_calib(text);
  if (text.has("Tr_velo_to_cam") || text.has("Tr_velo_cam")) return object_calib(text);
  if (text.has("P_rect_02")) return read_kitti_raw_calib(fs::absolute(path).parent_path());
  throw FormatError(str(path.string(),
                        ": not a KITTI calibration: expected a key 'Tr' "
                        "(odometry calib.txt), 'Tr_velo_to_cam' (object) or 'P_rect_02' "
                        "(raw calib_cam_to_cam.txt)"));
}

}  // namespace calibformer::io
