#include "calibformer/io/rig.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"

#include "calib_yaml_impl.h"
#include "camera_calib_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
constexpr const char* kLidarFormats[] = {"auto", "kitti", "nuscenes"};

bool is_lidar_format(const std::string& format) {
  return std::find(std::begin(kLidarFormats), std::end(kLidarFormats), format) !=
         std::end(kLidarFormats);
}

/// "cameras[1] (left)" for messages.
std::string camera_key(std::size_t index, const std::string& name) {
  return str("cameras[", index, "]", name.empty() ? "" : " (" + name + ")");
}

/// Reads one rig.yaml, resolving its paths against the file's folder.
class RigReader {
 public:
  explicit RigReader(const detail::YamlDoc& doc)
      : doc_(doc), folder_(fs::absolute(doc.path()).parent_path()) {}

  Rig read() const;

 private:
  fs::path folder_path(const YAML::Node& node, const std::string& key) const;
  RigCamera camera(const YAML::Node& node, std::size_t index) const;
  CameraCalib calib_file(const YAML::Node& node, const std::string& key, RigCamera* cam) const;
  CameraCalib inline_calib(const YAML::Node& node, const std::string& key) const;
  RigLidar lidar(const YAML::Node& node) const;
  std::vector<RigPair> pairs(const YAML::Node& node, const std::vector<RigCamera>& cams) const;

  const detail::YamlDoc& doc_;
  fs::path folder_;
};

fs::path RigReader::folder_path(const YAML::Node& node, const std::string& key) const {
  const fs::path p = doc_.text(node, key);
  if (p.empty()) doc_.fail(node, key, "expected a path, found an empty one");
  return (p.is_absolute() ? p : folder_ / p).lexically_normal();
}

CameraCalib RigReader::calib_file(const YAML::Node& node,
                                  const std::string& key,
                                  RigCamera* cam) const {
  for (const char* lens_key : {"model", "size", "intrinsics", "skew", "coeffs"}) {
    if (node[lens_key].IsDefined()) {
      doc_.fail(node[lens_key], key + "." + lens_key,
                "calib: and the inline lens keys (model, size, intrinsics, skew, coeffs) exclude "
                "each other");
    }
  }
  const YAML::Node file = doc_.need(node, key, "calib");
  cam->calib_file = folder_path(file, key + ".calib");
  const YAML::Node pick = node["camera"];
  const std::string selection = pick.IsDefined() ? doc_.text(pick, key + ".camera") : "";
  const std::string context = doc_.where(file, key + ".calib") + ": ";
  try {
    return read_camera_calib(cam->calib_file, selection);
  } catch (const IoError& e) {
    throw IoError(context + e.what());
  } catch (const Error& e) {
    throw FormatError(context + e.what());
  }
}

CameraCalib RigReader::inline_calib(const YAML::Node& node, const std::string& key) const {
  if (node["camera"].IsDefined()) {
    doc_.fail(node["camera"], key + ".camera",
              "camera: picks a camera of a calib: file, and this camera has no calib:");
  }
  const YAML::Node model_node = doc_.need(node, key, "model");
  camera::LensModel model{};
  try {
    model = camera::parse_lens_model(doc_.text(model_node, key + ".model"));
  } catch (const ConfigError& e) {
    doc_.fail(model_node, key + ".model", e.what());
  }
  const YAML::Node size = doc_.need(node, key, "size");
  doc_.numbers(size, key + ".size", 2, "width height");
  const auto intr =
      doc_.numbers(doc_.need(node, key, "intrinsics"), key + ".intrinsics", 4, "fx fy cx cy");
  const YAML::Node skew = node["skew"];
  const YAML::Node coeffs = node["coeffs"];
  CameraCalib calib;
  calib.format = CameraCalibFormat::kRig;
  try {
    calib.camera = camera::Camera::make(
        model, doc_.integer(size[0], key + ".size[0]"), doc_.integer(size[1], key + ".size[1]"),
        intr[0], intr[1], intr[2], intr[3],
        coeffs.IsDefined() ? doc_.numbers(coeffs, key + ".coeffs") : std::vector<double>{},
        skew.IsDefined() ? doc_.number(skew, key + ".skew") : 0.0);
  } catch (const ConfigError& e) {
    doc_.fail(node, key, e.what());
  }
  return calib;
}

RigCamera RigReader::camera(const YAML::Node& node, std::size_t index) const {
  doc_.check_keys(node, camera_key(index, ""),
                  {"name", "images", "calib", "camera", "model", "size", "intrinsics", "skew",
                   "coeffs", "T_cam_lidar"});
  RigCamera cam;
  cam.name =
      doc_.text(doc_.need(node, camera_key(index, ""), "name"), camera_key(index, "") + ".name");
  const std::string key = camera_key(index, cam.name);
  cam.images = folder_path(doc_.need(node, key, "images"), key + ".images");
  const auto T_inline = detail::read_T_cam_lidar(doc_, node, key);
  if (node["calib"].IsDefined()) {
    cam.calib = calib_file(node, key, &cam);
    if (T_inline && cam.calib.T_cam_lidar) {
      doc_.fail(
          node["T_cam_lidar"], key + ".T_cam_lidar",
          "given both here and in its calib: file " + cam.calib_file.string() + " (give one)");
    }
  } else {
    cam.calib = inline_calib(node, key);
    cam.calib.name = cam.name;
  }
  if (T_inline) cam.calib.T_cam_lidar = T_inline;
  if (!cam.calib.T_cam_lidar) {
    doc_.fail(node, key, "no T_cam_lidar (give T_cam_lidar: or a calib: file that holds one)");
  }
  return cam;
}

RigLidar RigReader::lidar(const YAML::Node& node) const {
  doc_.check_keys(node, "lidar", {"scans", "format", "elevation_offset_deg"});
  RigLidar lidar;
  lidar.scans = folder_path(doc_.need(node, "lidar", "scans"), "lidar.scans");
  if (const YAML::Node format = node["format"]; format.IsDefined()) {
    lidar.format = doc_.text(format, "lidar.format");
    if (!is_lidar_format(lidar.format)) {
      doc_.fail(format, "lidar.format",
                "unknown LiDAR format '" + lidar.format + "' (expected auto, kitti or nuscenes)");
    }
  }
  if (const YAML::Node offset = node["elevation_offset_deg"]; offset.IsDefined()) {
    lidar.elevation_offset_rad = doc_.number(offset, "lidar.elevation_offset_deg") * kPi / 180.0;
  }
  return lidar;
}

std::vector<RigPair> RigReader::pairs(const YAML::Node& node,
                                      const std::vector<RigCamera>& cams) const {
  if (!node.IsSequence()) doc_.fail(node, "pairs", "expected a list of {from, to, T_to_from}");
  std::vector<RigPair> out;
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string key = str("pairs[", i, "]");
    doc_.check_keys(node[i], key, {"from", "to", "T_to_from"});
    RigPair pair;
    pair.from = doc_.text(doc_.need(node[i], key, "from"), key + ".from");
    pair.to = doc_.text(doc_.need(node[i], key, "to"), key + ".to");
    for (const std::string* name : {&pair.from, &pair.to}) {
      const bool known = std::any_of(cams.begin(), cams.end(),
                                     [&](const RigCamera& c) { return c.name == *name; });
      if (!known) doc_.fail(node[i], key, "names no camera '" + *name + "' of the rig");
    }
    if (pair.from == pair.to) doc_.fail(node[i], key, "from and to are both '" + pair.to + "'");
    pair.T_to_from = doc_.rigid(doc_.need(node[i], key, "T_to_from"), key + ".T_to_from");
    out.push_back(pair);
  }
  return out;
}

Rig RigReader::read() const {
  const YAML::Node& root = doc_.root();
  doc_.check_keys(root, "", {"cameras", "lidar", "pairs"});
  const YAML::Node cameras = doc_.need(root, "", "cameras");
  if (!cameras.IsSequence() || cameras.size() == 0) {
    doc_.fail(cameras, "cameras", "expected a list of one or more cameras");
  }
  Rig rig;
  std::map<std::string, std::size_t> seen;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    rig.cameras.push_back(camera(cameras[i], i));
    const std::string& name = rig.cameras.back().name;
    if (!seen.emplace(name, i).second) {
      doc_.fail(cameras[i], camera_key(i, name),
                str("camera name '", name, "' is used twice (first by cameras[", seen[name], "])"));
    }
  }
  rig.lidar = lidar(doc_.need(root, "", "lidar"));
  if (const YAML::Node p = root["pairs"]; p.IsDefined()) rig.pairs = pairs(p, rig.cameras);
  return rig;
}

// ----- writing -----

/// `p` relative to `folder` when it lies below it, else absolute.
std::string path_text(const fs::path& p, const fs::path& folder) {
  const fs::path absolute = fs::absolute(p).lexically_normal();
  const fs::path relative = absolute.lexically_relative(folder);
  if (relative.empty() || *relative.begin() == "..") return absolute.string();
  return relative.string();
}

/// @throws ConfigError for a rig read_rig would refuse.
void check_rig(const Rig& rig, const fs::path& path) {
  const std::string prefix = str("cannot write rig ", path.string(), ": ");
  std::map<std::string, std::size_t> seen;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const RigCamera& cam = rig.cameras[i];
    const std::string key = str(prefix, "cameras[", i, "] (", cam.name, ")");
    if (cam.name.empty()) throw ConfigError(key + ": empty name");
    if (!seen.emplace(cam.name, i).second) throw ConfigError(key + ": name used twice");
    if (!cam.calib.T_cam_lidar) throw ConfigError(key + ": no T_cam_lidar");
    if (cam.images.empty()) throw ConfigError(key + ": no images folder");
  }
  if (rig.cameras.empty()) throw ConfigError(prefix + "no cameras");
  if (rig.lidar.scans.empty()) throw ConfigError(prefix + "lidar: no scans folder");
  if (!is_lidar_format(rig.lidar.format)) {
    throw ConfigError(prefix + "lidar.format = '" + rig.lidar.format +
                      "', expected auto, kitti or nuscenes");
  }
  for (std::size_t i = 0; i < rig.pairs.size(); ++i) {
    const RigPair& pair = rig.pairs[i];
    if (!seen.count(pair.from) || !seen.count(pair.to) || pair.from == pair.to) {
      throw ConfigError(str(prefix, "pairs[", i, "] (", pair.from, " -> ", pair.to,
                            "): expected two different cameras of the rig"));
    }
  }
}

void emit_camera(YAML::Emitter& out, const RigCamera& rig_cam, const fs::path& folder) {
  const camera::Camera& cam = rig_cam.calib.camera;
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << rig_cam.name;
  out << YAML::Key << "images" << YAML::Value << path_text(rig_cam.images, folder);
  out << YAML::Key << "model" << YAML::Value << camera::to_string(cam.model());
  out << YAML::Key << "size" << YAML::Value << YAML::Flow << YAML::BeginSeq << cam.width()
      << cam.height() << YAML::EndSeq;
  out << YAML::Key << "intrinsics" << YAML::Value;
  detail::emit_numbers(out, {cam.fx(), cam.fy(), cam.cx(), cam.cy()});
  if (cam.skew() != 0.0)
    out << YAML::Key << "skew" << YAML::Value << detail::format_number(cam.skew());
  if (!cam.coeffs().empty()) {
    out << YAML::Key << "coeffs" << YAML::Value;
    detail::emit_numbers(out, cam.coeffs());
  }
  out << YAML::Key << "T_cam_lidar" << YAML::Value;
  detail::emit_rows(out, rig_cam.calib.T_cam_lidar->matrix());
  out << YAML::EndMap;
}

void emit_lidar(YAML::Emitter& out, const RigLidar& lidar, const fs::path& folder) {
  out << YAML::BeginMap;
  out << YAML::Key << "scans" << YAML::Value << path_text(lidar.scans, folder);
  out << YAML::Key << "format" << YAML::Value << lidar.format;
  out << YAML::Key << "elevation_offset_deg" << YAML::Value
      << detail::format_number(lidar.elevation_offset_rad * 180.0 / kPi);
  out << YAML::EndMap;
}

void emit_pairs(YAML::Emitter& out, const std::vector<RigPair>& pairs) {
  out << YAML::BeginSeq;
  for (const RigPair& pair : pairs) {
    out << YAML::BeginMap << YAML::Key << "from" << YAML::Value << pair.from << YAML::Key << "to"
        << YAML::Value << pair.to << YAML::Key << "T_to_from" << YAML::Value;
    detail::emit_rows(out, pair.T_to_from.matrix());
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
}
}  // namespace

Rig read_rig(const fs::path& path) {
  return RigReader(detail::YamlDoc::read(path, "rig file")).read();
}

void write_rig(const fs::path& path, const Rig& rig) {
  check_rig(rig, path);
  const fs::path folder = fs::absolute(path).parent_path().lexically_normal();
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const RigCamera& cam : rig.cameras) emit_camera(out, cam, folder);
  out << YAML::EndSeq;
  out << YAML::Key << "lidar" << YAML::Value;
  emit_lidar(out, rig.lidar, folder);
  if (!rig.pairs.empty()) {
    out << YAML::Key << "pairs" << YAML::Value;
    emit_pairs(out, rig.pairs);
  }
  out << YAML::EndMap;
  core::write_file_atomic(path, detail::emitted_text(out, path));
}

}  // namespace calibformer::io
