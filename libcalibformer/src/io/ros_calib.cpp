/// ROS camera_info YAML (camera_calibration_parsers' format, camera_calibration's ost.yaml).
#include <string>
#include <vector>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/camera_calib.h"

#include "camera_calib_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
using camera::LensModel;

/// A ROS distortion model: its lens model and coefficient count (REP 104, sensor_msgs).
struct RosModel {
  const char* name;
  LensModel model;
  std::size_t count;
  const char* coeffs;
};
constexpr RosModel kRosModels[] = {
    {"plumb_bob", LensModel::kRadtan, 5, "k1 k2 p1 p2 k3"},
    {"rational_polynomial", LensModel::kRadtan, 8, "k1 k2 p1 p2 k3 k4 k5 k6"},
    {"equidistant", LensModel::kEquidistant, 4, "k1 k2 k3 k4"},
};

const RosModel& ros_model(const detail::YamlDoc& doc,
                          const YAML::Node& node,
                          const std::string& name) {
  for (const RosModel& m : kRosModels) {
    if (name == m.name) return m;
  }
  doc.fail(node, "distortion_model",
           "unknown distortion model '" + name +
               "' (expected plumb_bob with 5 coefficients, rational_polynomial with 8 or "
               "equidistant with 4)");
}

/// The distortion coefficients, checked against the model's count.
std::vector<double> ros_coefficients(const detail::YamlDoc& doc, const RosModel& model) {
  const YAML::Node node = doc.need(doc.root(), "", "distortion_coefficients");
  const auto coeffs = doc.vector(node, "distortion_coefficients");
  if (coeffs.size() != model.count) {
    const bool fisheye_hint = model.model == LensModel::kRadtan && coeffs.size() == 4;
    doc.fail(node, "distortion_coefficients",
             str("distortion_model ", model.name, " takes ", model.count, " coefficients (",
                 model.coeffs, "), found ", coeffs.size(),
                 fisheye_hint ? "; if these are cv::fisheye coefficients (camera_calibration's "
                                "fisheye calibrator writes 4), set distortion_model: equidistant"
                              : ""));
  }
  return coeffs;
}

/// The coefficients as ROS writes them: plumb_bob always has 5 (k3 = 0 when absent).
std::vector<double> ros_distortion(LensModel model, const std::vector<double>& coeffs) {
  if (model == LensModel::kPinhole) return std::vector<double>(5, 0.0);
  if (model == LensModel::kRadtan && coeffs.size() == 4) {
    return {coeffs[0], coeffs[1], coeffs[2], coeffs[3], 0.0};
  }
  return coeffs;
}

const char* ros_model_name(const CameraCalib& calib) {
  switch (calib.camera.model()) {
    case LensModel::kPinhole:
      return "plumb_bob";
    case LensModel::kRadtan:
      return calib.camera.coeffs().size() == 8 ? "rational_polynomial" : "plumb_bob";
    case LensModel::kEquidistant:
      return "equidistant";
    default:
      break;
  }
  detail::refuse_model("ROS camera_info", calib,
                       "ROS has plumb_bob, rational_polynomial and equidistant only; write it as a "
                       "Kalibr camchain or an OpenCV file");
}
}  // namespace

namespace detail {

CameraCalib ros_from_doc(const YamlDoc& doc) {
  const YAML::Node& root = doc.root();
  CameraCalib calib;
  calib.format = CameraCalibFormat::kRos;
  const YAML::Node name = doc.get(root, "", "camera_name");
  if (name.IsDefined()) calib.name = doc.text(name, "camera_name");
  const int width = doc.integer(doc.need(root, "", "image_width"), "image_width");
  const int height = doc.integer(doc.need(root, "", "image_height"), "image_height");
  const YAML::Node k_node = doc.need(root, "", "camera_matrix");
  const Eigen::Matrix3d K = doc.matrix(k_node, "camera_matrix", 3, 3);
  check_camera_matrix(K, doc.where(k_node, "camera_matrix"));
  const YAML::Node model_node = doc.get(root, "", "distortion_model");
  const RosModel& model =
      ros_model(doc, model_node,
                model_node.IsDefined() ? doc.text(model_node, "distortion_model") : "plumb_bob");
  const auto coeffs = ros_coefficients(doc, model);
  // Checked so that a broken file is named; the camera describes the raw images.
  if (const YAML::Node r = doc.get(root, "", "rectification_matrix"); r.IsDefined()) {
    doc.matrix(r, "rectification_matrix", 3, 3);
  }
  if (const YAML::Node p = doc.get(root, "", "projection_matrix"); p.IsDefined()) {
    doc.matrix(p, "projection_matrix", 3, 4);
  }
  calib.camera = make_camera(doc.where(root, "camera"), model.model, width, height, K, coeffs);
  calib.T_cam_lidar = read_T_cam_lidar(doc, root, "");
  return calib;
}

}  // namespace detail

CameraCalib read_ros_camera_info(const fs::path& path) {
  return detail::ros_from_doc(detail::YamlDoc::read(path));
}

void write_ros_camera_info(const fs::path& path, const CameraCalib& calib) {
  const auto& cam = calib.camera;
  const char* model = ros_model_name(calib);
  Eigen::Matrix<double, 3, 4> P = Eigen::Matrix<double, 3, 4>::Zero();
  P.leftCols<3>() = cam.K();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "image_width" << YAML::Value << cam.width();
  out << YAML::Key << "image_height" << YAML::Value << cam.height();
  out << YAML::Key << "camera_name" << YAML::Value << (calib.name.empty() ? "camera" : calib.name);
  out << YAML::Key << "camera_matrix" << YAML::Value;
  detail::emit_rows_cols_data(out, cam.K());
  out << YAML::Key << "distortion_model" << YAML::Value << model;
  const auto coeffs = ros_distortion(cam.model(), cam.coeffs());
  out << YAML::Key << "distortion_coefficients" << YAML::Value;
  detail::emit_rows_cols_data(
      out, Eigen::RowVectorXd::Map(coeffs.data(), static_cast<Eigen::Index>(coeffs.size())));
  out << YAML::Key << "rectification_matrix" << YAML::Value;
  detail::emit_rows_cols_data(out, Eigen::Matrix3d::Identity());
  out << YAML::Key << "projection_matrix" << YAML::Value;
  detail::emit_rows_cols_data(out, P);
  if (calib.T_cam_lidar) {
    out << YAML::Key << "T_cam_lidar" << YAML::Value;
    detail::emit_rows_cols_data(out, calib.T_cam_lidar->matrix());
  }
  out << YAML::EndMap;
  core::write_file_atomic(path, detail::emitted_text(out, path));
}

}  // namespace calibformer::io
