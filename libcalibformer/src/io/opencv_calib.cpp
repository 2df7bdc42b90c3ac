/// OpenCV cv::FileStorage calibrations, as OpenCV's calibration samples write them.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/camera_calib.h"

#include "camera_calib_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
using camera::LensModel;

/// The first of `names` present in `root` (the sample of OpenCV's tutorial capitalises keys).
std::string spelling(const YAML::Node& root, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    if (root[name].IsDefined()) return name;
  }
  return *names.begin();
}

/// A number given as a scalar or as a 1x1 matrix (cv::omnidir writes xi as a matrix).
double scalar_or_1x1(const detail::YamlDoc& doc, const YAML::Node& node, const std::string& key) {
  if (node.IsScalar()) return doc.number(node, key);
  const auto values = doc.vector(node, key);
  if (values.size() != 1) doc.fail(node, key, str("found ", values.size(), " numbers, expected 1"));
  return values[0];
}

/// The distortion model name: distortion_model, else fisheye_model (0 or 1), else radtan.
std::string model_name(const detail::YamlDoc& doc) {
  const YAML::Node& root = doc.root();
  const YAML::Node fisheye = root["fisheye_model"];
  const int fisheye_model = fisheye.IsDefined() ? doc.integer(fisheye, "fisheye_model") : 0;
  if (fisheye_model != 0 && fisheye_model != 1) {
    doc.fail(fisheye, "fisheye_model", str("expected 0 or 1, found ", fisheye_model));
  }
  const YAML::Node model = root["distortion_model"];
  if (!model.IsDefined()) return fisheye_model == 1 ? "fisheye" : "radtan";
  const std::string name = doc.text(model, "distortion_model");
  if (fisheye_model == 1 && name != "fisheye" && name != "equidistant") {
    doc.fail(model, "distortion_model",
             "'" + name + "' contradicts fisheye_model: 1 (expected fisheye or equidistant)");
  }
  return name;
}

/// Lens model and its coefficients (omni: xi first) from the distortion model and coefficients.
LensModel lens_model(const detail::YamlDoc& doc,
                     const std::string& name,
                     const YAML::Node& d_node,
                     const std::string& d_key,
                     std::vector<double>* coeffs) {
  const std::size_t n = coeffs->size();
  if (name == "plumb_bob" || name == "rational_polynomial" || name == "radtan") {
    if (n != 4 && n != 5 && n != 8) {
      doc.fail(d_node, d_key,
               str("found ", n, " coefficients, expected 4, 5 or 8 (k1 k2 p1 p2 ",
                   "[k3 [k4 k5 k6]]; the thin-prism and tilt terms are not read)"));
    }
    return LensModel::kRadtan;
  }
  if (name == "fisheye" || name == "equidistant" || name == "omni") {
    if (n != 4) {
      doc.fail(d_node, d_key,
               str("found ", n, " coefficients, expected 4 for ", name, " (",
                   name == "omni" ? "k1 k2 p1 p2" : "k1 k2 k3 k4", ")"));
    }
    if (name != "omni") return LensModel::kEquidistant;
    const double xi = scalar_or_1x1(doc, doc.need(doc.root(), "", "xi"), "xi");
    coeffs->insert(coeffs->begin(), xi);
    return LensModel::kOmni;
  }
  doc.fail(doc.root()["distortion_model"], "distortion_model",
           "unknown distortion model '" + name +
               "' (expected plumb_bob, rational_polynomial, radtan, fisheye, equidistant or omni)");
}

cv::Mat to_mat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

/// The distortion coefficients as written: pinhole gets 5 zeros, omni drops xi.
std::vector<double> written_coefficients(const camera::Camera& cam) {
  if (cam.model() == LensModel::kPinhole) return std::vector<double>(5, 0.0);
  if (cam.model() == LensModel::kOmni) return {cam.coeffs().begin() + 1, cam.coeffs().end()};
  return cam.coeffs();
}

std::string opencv_text(const CameraCalib& calib) {
  const auto& cam = calib.camera;
  cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  out << "image_width" << cam.width() << "image_height" << cam.height();
  if (!calib.name.empty()) out << "camera_name" << calib.name;
  if (cam.model() == LensModel::kEquidistant) out << "fisheye_model" << 1;
  if (cam.model() == LensModel::kOmni)
    out << "distortion_model"
        << "omni"
        << "xi" << cam.coeffs()[0];
  out << "camera_matrix" << to_mat(cam.K());
  const auto coeffs = written_coefficients(cam);
  out << "distortion_coefficients"
      << to_mat(Eigen::RowVectorXd::Map(coeffs.data(), static_cast<Eigen::Index>(coeffs.size())));
  if (calib.T_cam_lidar) out << "T_cam_lidar" << to_mat(calib.T_cam_lidar->matrix());
  return out.releaseAndGetString();
}
}  // namespace

namespace detail {

CameraCalib opencv_from_doc(const YamlDoc& doc) {
  const YAML::Node& root = doc.root();
  CameraCalib calib;
  calib.format = CameraCalibFormat::kOpenCv;
  if (const YAML::Node name = root["camera_name"]; name.IsDefined()) {
    calib.name = doc.text(name, "camera_name");
  }
  const std::string w_key = spelling(root, {"image_width", "image_Width"});
  const std::string h_key = spelling(root, {"image_height", "image_Height"});
  const int width = doc.integer(doc.need(root, "", w_key), w_key);
  const int height = doc.integer(doc.need(root, "", h_key), h_key);
  const std::string k_key = spelling(root, {"camera_matrix", "Camera_Matrix"});
  const YAML::Node k_node = doc.need(root, "", k_key);
  const Eigen::Matrix3d K = doc.matrix(k_node, k_key, 3, 3);
  check_camera_matrix(K, doc.where(k_node, k_key));
  const std::string d_key = spelling(root, {"distortion_coefficients", "Distortion_Coefficients"});
  const YAML::Node d_node = doc.need(root, "", d_key);
  std::vector<double> coeffs = doc.vector(d_node, d_key);
  const LensModel model = lens_model(doc, model_name(doc), d_node, d_key, &coeffs);
  calib.camera = make_camera(doc.where(root, "camera"), model, width, height, K, coeffs);
  calib.T_cam_lidar = read_T_cam_lidar(doc, root, "");
  return calib;
}

}  // namespace detail

CameraCalib read_opencv_calib(const fs::path& path) {
  return detail::opencv_from_doc(detail::YamlDoc::read(path));
}

void write_opencv_calib(const fs::path& path, const CameraCalib& calib) {
  if (calib.camera.model() == LensModel::kDoubleSphere) {
    detail::refuse_model("an OpenCV calibration file", calib,
                         "OpenCV has no double sphere model; write it as a Kalibr camchain (ds)");
  }
  std::string text;
  try {
    text = opencv_text(calib);
  } catch (const cv::Exception& e) {
    throw IoError(str("cannot write '", path.string(), "': OpenCV FileStorage: ", e.err));
  }
  core::write_file_atomic(path, text);
}

}  // namespace calibformer::io
