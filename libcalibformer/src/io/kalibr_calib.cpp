/// Kalibr camchain YAML (github.com/ethz-asl/kalibr/wiki/yaml-formats).
#include <algorithm>
#include <cctype>
#include <map>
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

/// The index of a key "cam<N>", or -1 for any other key.
int camera_index(const std::string& key) {
  if (key.size() < 4 || key.compare(0, 3, "cam") != 0 || key.size() > 12) return -1;
  const bool digits = std::all_of(key.begin() + 3, key.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c));
  });
  return digits ? std::stoi(key.substr(3)) : -1;
}

/// A camera's distortion coefficients: 4 for radtan and equidistant, none (or []) for none.
std::vector<double> kalibr_coefficients(const detail::YamlDoc& doc,
                                        const YAML::Node& cam,
                                        const std::string& key,
                                        const std::string& distortion) {
  const YAML::Node node = doc.get(cam, key, "distortion_coeffs");
  const std::string k = key + ".distortion_coeffs";
  if (distortion == "none") {
    if (node.IsDefined() && !doc.numbers(node, k).empty()) {
      doc.fail(node, k,
               str("found ", node.size(),
                   " coefficients, expected none for "
                   "distortion_model none"));
    }
    return {};
  }
  if (distortion != "radtan" && distortion != "equidistant") {
    doc.fail(cam, key + ".distortion_model",
             "distortion model '" + distortion +
                 "' is not supported (expected radtan, equidistant or none)");
  }
  return doc.numbers(doc.need(cam, key, "distortion_coeffs"), k, 4,
                     distortion == "radtan" ? "k1 k2 r1 r2" : "k1 k2 k3 k4");
}

/// Lens model, K and coefficients of one camera from its camera_model and distortion_model.
LensModel kalibr_model(const detail::YamlDoc& doc,
                       const YAML::Node& cam,
                       const std::string& key,
                       Eigen::Matrix3d* K,
                       std::vector<double>* coeffs) {
  const std::string model = doc.text(doc.need(cam, key, "camera_model"), key + ".camera_model");
  const std::string distortion =
      doc.text(doc.need(cam, key, "distortion_model"), key + ".distortion_model");
  const YAML::Node intr = doc.need(cam, key, "intrinsics");
  const std::string ik = key + ".intrinsics";
  const std::vector<double> d = kalibr_coefficients(doc, cam, key, distortion);
  const bool none = distortion == "none";
  if (model == "pinhole") {
    const auto v = doc.numbers(intr, ik, 4, "fu fv pu pv");
    *K = detail::camera_matrix(v[0], v[1], v[2], v[3]);
    *coeffs = d;
    return none                     ? LensModel::kPinhole
           : distortion == "radtan" ? LensModel::kRadtan
                                    : LensModel::kEquidistant;
  }
  if (model == "omni" && distortion != "equidistant") {
    const auto v = doc.numbers(intr, ik, 5, "xi fu fv pu pv");
    *K = detail::camera_matrix(v[1], v[2], v[3], v[4]);
    *coeffs = none ? std::vector<double>{v[0], 0, 0, 0, 0}
                   : std::vector<double>{v[0], d[0], d[1], d[2], d[3]};
    return LensModel::kOmni;
  }
  if (model == "ds" && none) {
    const auto v = doc.numbers(intr, ik, 6, "xi alpha fu fv pu pv");
    *K = detail::camera_matrix(v[2], v[3], v[4], v[5]);
    *coeffs = {v[0], v[1]};
    return LensModel::kDoubleSphere;
  }
  if (model == "eucm") {
    doc.fail(
        cam, key + ".camera_model",
        "eucm (the extended unified camera model) is not supported: calibrate with ds or omni");
  }
  doc.fail(cam, key + ".camera_model",
           "camera model '" + model + "' with distortion model '" + distortion +
               "' is not supported (expected pinhole with radtan, equidistant or none; omni with "
               "radtan or none; ds with none)");
}

CameraCalib kalibr_camera(const detail::YamlDoc& doc,
                          const YAML::Node& cam,
                          const std::string& key) {
  CameraCalib calib;
  calib.format = CameraCalibFormat::kKalibr;
  calib.name = key;
  Eigen::Matrix3d K;
  std::vector<double> coeffs;
  const LensModel model = kalibr_model(doc, cam, key, &K, &coeffs);
  const YAML::Node res = doc.need(cam, key, "resolution");
  const std::string rk = key + ".resolution";
  doc.numbers(res, rk, 2, "width height");
  const int width = doc.integer(res[0], rk + "[0]");
  const int height = doc.integer(res[1], rk + "[1]");
  if (const YAML::Node topic = cam["rostopic"]; topic.IsDefined())
    doc.text(topic, key + ".rostopic");
  calib.camera = detail::make_camera(doc.where(cam, key), model, width, height, K, coeffs);
  calib.T_cam_lidar = detail::read_T_cam_lidar(doc, cam, key);
  return calib;
}

/// The camchain's cam<N> entries in order; they must run from cam0 without a gap.
std::vector<std::pair<std::string, YAML::Node>> chain_entries(const detail::YamlDoc& doc) {
  std::map<int, std::pair<std::string, YAML::Node>> by_index;
  for (const auto& entry : doc.root()) {
    const std::string key = entry.first.Scalar();
    const int index = camera_index(key);
    if (index >= 0) by_index[index] = {key, entry.second};
  }
  std::vector<std::pair<std::string, YAML::Node>> entries;
  for (const auto& [index, entry] : by_index) {
    if (index != static_cast<int>(entries.size())) {
      doc.fail(entry.second, entry.first,
               str("cameras must be numbered cam0, cam1, ... without a gap; found ", entry.first,
                   " after ", entries.size(), " camera(s)"));
    }
    entries.push_back(entry);
  }
  if (entries.empty()) doc.fail(doc.root(), "cam0", "missing key 'cam0' (a Kalibr camchain)");
  return entries;
}

/// Kalibr's radtan has 4 coefficients: k3..k6 must be zero.
std::vector<double> kalibr_radtan(const CameraCalib& calib) {
  const auto& c = calib.camera.coeffs();
  if (std::any_of(c.begin() + 4, c.end(), [](double v) { return v != 0.0; })) {
    detail::refuse_model("a Kalibr camchain", calib,
                         "Kalibr's radtan has k1 k2 r1 r2 only, and this camera has k3..k6 != 0; "
                         "write it as an OpenCV or ROS file");
  }
  return {c[0], c[1], c[2], c[3]};
}

/// A camera in Kalibr's terms.
struct KalibrModel {
  const char* camera_model;
  std::vector<double> intrinsics;
  const char* distortion_model;
  std::vector<double> distortion_coeffs;
};

KalibrModel kalibr_model_of(const CameraCalib& calib) {
  const auto& cam = calib.camera;
  const auto& c = cam.coeffs();
  const std::vector<double> pinhole = {cam.fx(), cam.fy(), cam.cx(), cam.cy()};
  switch (cam.model()) {
    case LensModel::kPinhole:
      return {"pinhole", pinhole, "none", {}};
    case LensModel::kRadtan:
      return {"pinhole", pinhole, "radtan", kalibr_radtan(calib)};
    case LensModel::kEquidistant:
      return {"pinhole", pinhole, "equidistant", c};
    case LensModel::kOmni:
      return {"omni",
              {c[0], cam.fx(), cam.fy(), cam.cx(), cam.cy()},
              "radtan",
              {c[1], c[2], c[3], c[4]}};
    case LensModel::kDoubleSphere:
      return {"ds", {c[0], c[1], cam.fx(), cam.fy(), cam.cx(), cam.cy()}, "none", {}};
  }
  detail::refuse_model("a Kalibr camchain", calib, "unknown lens model");
}

void emit_kalibr_model(YAML::Emitter& out, const CameraCalib& calib) {
  const KalibrModel m = kalibr_model_of(calib);
  out << YAML::Key << "camera_model" << YAML::Value << m.camera_model;
  out << YAML::Key << "intrinsics" << YAML::Value;
  detail::emit_numbers(out, m.intrinsics);
  out << YAML::Key << "distortion_model" << YAML::Value << m.distortion_model;
  out << YAML::Key << "distortion_coeffs" << YAML::Value;
  detail::emit_numbers(out, m.distortion_coeffs);
}

void emit_kalibr_camera(YAML::Emitter& out,
                        const CameraCalib& calib,
                        const std::optional<geometry::Pose>& T_cn_cnm1) {
  if (calib.camera.skew() != 0.0) {
    detail::refuse_model("a Kalibr camchain", calib,
                         str("Kalibr has no skew (this camera has ", calib.camera.skew(),
                             "); write it as an OpenCV or ROS file"));
  }
  out << YAML::BeginMap;
  emit_kalibr_model(out, calib);
  if (T_cn_cnm1) {
    out << YAML::Key << "T_cn_cnm1" << YAML::Value;
    detail::emit_rows(out, T_cn_cnm1->matrix());
  }
  out << YAML::Key << "resolution" << YAML::Value << YAML::Flow << YAML::BeginSeq
      << calib.camera.width() << calib.camera.height() << YAML::EndSeq;
  if (calib.T_cam_lidar) {
    out << YAML::Key << "T_cam_lidar" << YAML::Value;
    detail::emit_rows(out, calib.T_cam_lidar->matrix());
  }
  out << YAML::EndMap;
}
}  // namespace

namespace detail {

bool is_kalibr_doc(const YamlDoc& doc) {
  for (const auto& entry : doc.root()) {
    if (camera_index(entry.first.Scalar()) >= 0) return true;
  }
  return false;
}

KalibrChain kalibr_from_doc(const YamlDoc& doc) {
  KalibrChain chain;
  for (const auto& [key, cam] : chain_entries(doc)) {
    chain.cameras.push_back(kalibr_camera(doc, cam, key));
    const YAML::Node t = doc.get(cam, key, "T_cn_cnm1");
    if (t.IsDefined() && chain.T_cn_cnm1.empty()) {
      doc.fail(t, key + ".T_cn_cnm1", "cam0 has no previous camera to be given relative to");
    }
    chain.T_cn_cnm1.push_back(t.IsDefined() ? std::optional(doc.rigid(t, key + ".T_cn_cnm1"))
                                            : std::nullopt);
  }
  return chain;
}

CameraCalib pick_kalibr_camera(const KalibrChain& chain,
                               const fs::path& path,
                               const std::string& camera) {
  if (camera.empty()) return chain.cameras.front();
  std::string names;
  for (const auto& calib : chain.cameras) {
    if (calib.name == camera) return calib;
    names += (names.empty() ? "" : ", ") + calib.name;
  }
  throw ConfigError(str(path.string(), ": no camera '", camera,
                        "' in this Kalibr camchain (it has ", names, ")"));
}

}  // namespace detail

KalibrChain read_kalibr_camchain(const fs::path& path) {
  return detail::kalibr_from_doc(detail::YamlDoc::read(path));
}

void write_kalibr_camchain(const fs::path& path, const KalibrChain& chain) {
  const auto& t = chain.T_cn_cnm1;
  if (!t.empty() && t.size() != chain.cameras.size()) {
    throw ConfigError(str("cannot write camchain ", path.string(), ": ", chain.cameras.size(),
                          " cameras but ", t.size(), " T_cn_cnm1 entries (expected one each)"));
  }
  if (!t.empty() && t[0]) {
    throw ConfigError(str("cannot write camchain ", path.string(),
                          ": T_cn_cnm1 is set for cam0, which has no previous camera"));
  }
  YAML::Emitter out;
  out << YAML::BeginMap;
  for (std::size_t i = 0; i < chain.cameras.size(); ++i) {
    out << YAML::Key << str("cam", i) << YAML::Value;
    emit_kalibr_camera(out, chain.cameras[i], t.empty() ? std::nullopt : t[i]);
  }
  out << YAML::EndMap;
  core::write_file_atomic(path, detail::emitted_text(out, path));
}

void write_kalibr_camchain(const fs::path& path, const std::vector<CameraCalib>& cameras) {
  write_kalibr_camchain(path, KalibrChain{cameras, {}});
}

}  // namespace calibformer::io
