/// KITTI-360 calibrations: perspective.txt (rectified stereo cameras 00 and 01, with
/// calib_cam_to_velo.txt beside it) and the fisheye cameras' image_02.yaml / image_03.yaml.
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/camera_calib.h"

#include "camera_calib_impl.h"
#include "kitti_text_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
using camera::LensModel;
using Matrix34d = Eigen::Matrix<double, 3, 4>;

/// "00", "01" from the names a user may give ("00", "0", "image_00").
std::string perspective_camera_id(const fs::path& path, const std::string& camera) {
  const std::string id = camera.rfind("image_", 0) == 0 ? camera.substr(6) : camera;
  if (id == "00" || id == "0") return "00";
  if (id == "01" || id == "1") return "01";
  throw ConfigError(str(path.string(), ": no camera '", camera,
                        "' in a KITTI-360 perspective.txt (it has the rectified cameras 00 and 01; "
                        "the fisheye cameras 02 and 03 are in image_02.yaml and image_03.yaml)"));
}

template <int R, int C>
Eigen::Matrix<double, R, C> row_major_matrix(const detail::KeyValues& kv) {
  return Eigen::Map<const Eigen::Matrix<double, R, C, Eigen::RowMajor>>(kv.values.data());
}

/// S_rect_0N: a positive integral image size.
std::pair<int, int> rectified_size(const detail::KeyValueText& text, const std::string& id) {
  const auto kv = text.numbers("S_rect_" + id, 2);
  for (const double v : kv.values) {
    if (v != std::floor(v) || v < 1 || v > 1e6) {
      throw FormatError(str(kv.where, ": image size ", kv.values[0], " x ", kv.values[1],
                            " is not two positive integers"));
    }
  }
  return {static_cast<int>(kv.values[0]), static_cast<int>(kv.values[1])};
}

/// T_velo_cam0 of calib_cam_to_velo.txt: one line of 12 numbers (3x4, row by row).
geometry::Pose read_cam_to_velo(const fs::path& path) {
  const std::string text =
      detail::read_text_file(path, "KITTI-360 calibration", core::kMaxSmallTextBytes);
  const auto lines = detail::split_lines(text);
  int found = 0;
  std::vector<double> values;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (detail::is_blank(lines[i])) continue;
    if (++found > 1) {
      throw FormatError(str(path.string(), ":", i + 1,
                            ": a second line; expected one line of 12 "
                            "numbers (camera 0 to Velodyne, 3x4 row by row)"));
    }
    values = detail::parse_numbers(lines[i], str(path.string(), ":", i + 1), 12);
  }
  if (found == 0) {
    throw FormatError(str(path.string(),
                          ": empty; expected one line of 12 numbers (camera 0 to "
                          "Velodyne, 3x4 row by row)"));
  }
  const Matrix34d m = Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(values.data());
  return geometry::pose_from_rt(
      detail::checked_rotation(m.leftCols<3>(), path.string() + ": rotation"), m.col(3));
}

/// [I | K^-1 P[:, 3]] * R_rect_00 * T_velo_cam0^-1 (read_kitti360_perspective).
geometry::Pose perspective_extrinsic(const detail::KeyValueText& text,
                                     const Matrix34d& P,
                                     const fs::path& velo_file) {
  const auto r_kv = text.numbers("R_rect_00", 9);
  geometry::Pose rect = geometry::Pose::Identity();
  rect.linear() = detail::checked_rotation(row_major_matrix<3, 3>(r_kv), r_kv.where);
  const Eigen::Matrix3d K = P.leftCols<3>();
  const Eigen::Vector3d baseline = K.triangularView<Eigen::Upper>().solve(P.col(3));
  const geometry::Pose T =
      Eigen::Translation3d(baseline) * rect * read_cam_to_velo(velo_file).inverse();
  if (!T.matrix().allFinite()) {
    throw FormatError(str(text.path().string(), ": T_cam_lidar is not finite (P_rect's fx = ",
                          K(0, 0), ", fy = ", K(1, 1), ")"));
  }
  return T;
}

/// Reads the MEI parameter `name` of the map `group` (mirror_parameters, ...).
double mei_parameter(const detail::YamlDoc& doc, const std::string& group, const char* name) {
  const YAML::Node map = doc.need(doc.root(), "", group);
  return doc.number(doc.need(map, group, name), group + "." + name);
}

std::string fisheye_text(const CameraCalib& calib) {
  const auto& cam = calib.camera;
  const auto& c = cam.coeffs();
  cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  out << "model_type"
      << "MEI"
      << "camera_name" << (calib.name.empty() ? "camera" : calib.name);
  out << "image_width" << cam.width() << "image_height" << cam.height();
  out << "mirror_parameters"
      << "{"
      << "xi" << c[0] << "}";
  out << "distortion_parameters"
      << "{"
      << "k1" << c[1] << "k2" << c[2] << "p1" << c[3] << "p2" << c[4] << "}";
  out << "projection_parameters"
      << "{"
      << "gamma1" << cam.fx() << "gamma2" << cam.fy() << "u0" << cam.cx() << "v0" << cam.cy()
      << "}";
  if (calib.T_cam_lidar) {
    const Eigen::Matrix4d& m = calib.T_cam_lidar->matrix();
    cv::Mat t(4, 4, CV_64F);
    for (int r = 0; r < 4; ++r) {
      for (int col = 0; col < 4; ++col) t.at<double>(r, col) = m(r, col);
    }
    out << "T_cam_lidar" << t;
  }
  return out.releaseAndGetString();
}
}  // namespace

namespace detail {

bool is_kitti360_perspective_text(std::string_view text) {
  for (const std::string_view line : split_lines(text)) {
    if (line.rfind("P_rect_00", 0) == 0) return true;
  }
  return false;
}

CameraCalib kitti360_perspective_from_text(const fs::path& path,
                                           std::string_view text,
                                           const std::string& camera) {
  const std::string id = perspective_camera_id(path, camera);
  const KeyValueText kv_text(path, text);
  const auto p_kv = kv_text.numbers("P_rect_" + id, 12);
  const Matrix34d P = row_major_matrix<3, 4>(p_kv);
  check_camera_matrix(P.leftCols<3>(), p_kv.where);
  const auto [width, height] = rectified_size(kv_text, id);
  CameraCalib calib;
  calib.format = CameraCalibFormat::kKitti360Perspective;
  calib.name = "image_" + id;
  calib.camera = make_camera(p_kv.where, LensModel::kPinhole, width, height, P.leftCols<3>(), {});
  const fs::path velo = fs::absolute(path).parent_path() / "calib_cam_to_velo.txt";
  if (fs::exists(velo)) calib.T_cam_lidar = perspective_extrinsic(kv_text, P, velo);
  return calib;
}

CameraCalib kitti360_fisheye_from_doc(const YamlDoc& doc) {
  const YAML::Node& root = doc.root();
  if (const YAML::Node type = root["model_type"]; type.IsDefined()) {
    const std::string name = doc.text(type, "model_type");
    if (name != "MEI")
      doc.fail(type, "model_type", "'" + name + "' is not supported (expected MEI)");
  }
  CameraCalib calib;
  calib.format = CameraCalibFormat::kKitti360Fisheye;
  if (const YAML::Node name = root["camera_name"]; name.IsDefined()) {
    calib.name = doc.text(name, "camera_name");
  }
  const int width = doc.integer(doc.need(root, "", "image_width"), "image_width");
  const int height = doc.integer(doc.need(root, "", "image_height"), "image_height");
  const std::vector<double> coeffs = {mei_parameter(doc, "mirror_parameters", "xi"),
                                      mei_parameter(doc, "distortion_parameters", "k1"),
                                      mei_parameter(doc, "distortion_parameters", "k2"),
                                      mei_parameter(doc, "distortion_parameters", "p1"),
                                      mei_parameter(doc, "distortion_parameters", "p2")};
  const Eigen::Matrix3d K = camera_matrix(mei_parameter(doc, "projection_parameters", "gamma1"),
                                          mei_parameter(doc, "projection_parameters", "gamma2"),
                                          mei_parameter(doc, "projection_parameters", "u0"),
                                          mei_parameter(doc, "projection_parameters", "v0"));
  calib.camera = make_camera(doc.where(root, "camera"), LensModel::kOmni, width, height, K, coeffs);
  calib.T_cam_lidar = read_T_cam_lidar(doc, root, "");
  return calib;
}

}  // namespace detail

CameraCalib read_kitti360_perspective(const fs::path& path, const std::string& camera) {
  const std::string text =
      detail::read_text_file(path, "KITTI-360 calibration", core::kMaxSmallTextBytes);
  return detail::kitti360_perspective_from_text(path, text, camera);
}

CameraCalib read_kitti360_fisheye(const fs::path& path) {
  return detail::kitti360_fisheye_from_doc(detail::YamlDoc::read(path));
}

void write_kitti360_fisheye(const fs::path& path, const CameraCalib& calib) {
  if (calib.camera.model() != LensModel::kOmni || calib.camera.skew() != 0.0) {
    detail::refuse_model("a KITTI-360 fisheye file (MEI)", calib,
                         "it holds omni cameras without skew only; write it as a Kalibr camchain "
                         "or an OpenCV file");
  }
  std::string text;
  try {
    text = fisheye_text(calib);
  } catch (const cv::Exception& e) {
    throw IoError(str("cannot write '", path.string(), "': OpenCV FileStorage: ", e.err));
  }
  core::write_file_atomic(path, text);
}

}  // namespace calibformer::io
