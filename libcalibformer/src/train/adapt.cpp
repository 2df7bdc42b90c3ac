#include "calibformer/train/adapt.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <c10/util/StringUtil.h>
#include <nlohmann/json.hpp>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/sha256.h"
#include "calibformer/core/units.h"
#include "calibformer/io/json_rows.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/rig.h"

namespace calibformer::train {
namespace fs = std::filesystem;
namespace {
using nlohmann::ordered_json;
/// Relative tolerance of K between a label and its drive: both come from the same calib.txt,
/// written by refine in full double precision.
constexpr double kCameraTolerance = 1e-9;

/// The value at a dotted key ("determinacy.tested"). @throws FormatError naming file and key.
const ordered_json& at(const ordered_json& root, const std::string& dotted, const fs::path& path) {
  const ordered_json* node = &root;
  size_t begin = 0;
  while (true) {
    const size_t dot = dotted.find('.', begin);
    const std::string key = dotted.substr(begin, dot - begin);
    if (!node->is_object() || !node->contains(key)) {
      throw FormatError(c10::str(path.string(), ": field '", dotted,
                                 "' is missing, expected a "
                                 "result.json of calibformer refine or calibrate"));
    }
    node = &(*node)[key];
    if (dot == std::string::npos) return *node;
    begin = dot + 1;
  }
}

double number_at(const ordered_json& j, const std::string& key, const fs::path& path) {
  const auto& v = at(j, key, path);
  if (!v.is_number()) {
    throw FormatError(c10::str(path.string(), ": field '", key, "' is ", io::json_excerpt(v),
                               ", expected a number"));
  }
  return v.get<double>();
}

bool bool_at(const ordered_json& j, const std::string& key, const fs::path& path) {
  const auto& v = at(j, key, path);
  if (!v.is_boolean()) {
    throw FormatError(c10::str(path.string(), ": field '", key, "' is ", io::json_excerpt(v),
                               ", expected true or false"));
  }
  return v.get<bool>();
}

/// One axis of a 1-sigma block; NaN for null (not known). `scale` converts to metres / radians.
double sigma_at(const ordered_json& j, const std::string& key, double scale, const fs::path& path) {
  const auto& v = at(j, key, path);
  if (v.is_null()) return NAN;
  return number_at(j, key, path) * scale;
}

/// The label's "camera" block. @throws FormatError naming the file and the field.
camera::Camera camera_from_json(const ordered_json& j, const fs::path& path) {
  const auto& K = at(j, "camera.K", path);
  if (!K.is_array() || K.size() != 3 || !K[0].is_array() || K[0].size() != 3 || !K[1].is_array() ||
      K[1].size() != 3) {
    throw FormatError(c10::str(path.string(), ": field 'camera.K' is ", io::json_excerpt(K),
                               ", expected 3x3 rows"));
  }
  const auto entry = [&](size_t r, size_t c) {
    if (!K[r][c].is_number()) {
      throw FormatError(c10::str(path.string(), ": field 'camera.K' is ", io::json_excerpt(K),
                                 ", expected numbers"));
    }
    return K[r][c].get<double>();
  };
  const auto& model = at(j, "camera.model", path);
  const auto& coeffs = at(j, "camera.coeffs", path);
  try {
    return camera::Camera::make(
        camera::parse_lens_model(model.is_string() ? model.get<std::string>() : model.dump()),
        static_cast<int>(number_at(j, "camera.width", path)),
        static_cast<int>(number_at(j, "camera.height", path)), entry(0, 0), entry(1, 1),
        entry(0, 2), entry(1, 2), coeffs.get<std::vector<double>>(), entry(0, 1));
  } catch (const ConfigError& e) {
    throw FormatError(c10::str(path.string(), ": field 'camera': ", e.what()));
  } catch (const ordered_json::exception& e) {
    throw FormatError(c10::str(path.string(), ": field 'camera.coeffs' is ",
                               io::json_excerpt(coeffs), ", expected an array of numbers"));
  }
}

/// The label's camera: its "camera" block, else the one camera of rig.yaml beside it.
void read_label_camera(const ordered_json& j, AdaptLabel* label) {
  if (j.contains("camera")) {
    label->camera = camera_from_json(j, label->path);
    label->camera_origin = label->path.string() + " (camera)";
    return;
  }
  const fs::path rig_path = label->path.parent_path() / "rig.yaml";
  if (!fs::exists(rig_path)) {
    throw FormatError(c10::str(label->path.string(), ": field 'camera' is missing and there is no ",
                               rig_path.string(),
                               " beside it, expected the camera (K and "
                               "image size) the label was refined with"));
  }
  const io::Rig rig = io::read_rig(rig_path);
  if (rig.cameras.size() != 1) {
    throw FormatError(c10::str(rig_path.string(), ": ", rig.cameras.size(),
                               " cameras, expected the one camera of ", label->path.string()));
  }
  label->camera = rig.cameras.front().calib.camera;
  label->camera_origin = rig_path.string();
}

/// "2 cm" / "0.1 deg" of a bound in metres / radians, for messages.
std::string cm(double m) { return c10::str(m * 100.0, " cm"); }
std::string deg(double rad) { return c10::str(rad * kRadToDeg, " deg"); }

/// @throws ConfigError naming each 1-sigma axis that is not known or beyond its bound.
void check_sigma(const AdaptLabel& label, const AdaptOptions& o) {
  static const std::array<const char*, 3> kTranslation = {"x", "y", "z"};
  static const std::array<const char*, 3> kRotation = {"roll", "pitch", "yaw"};
  for (int i = 0; i < 3; ++i) {
    const double t = label.sigma_translation_m[i], r = label.sigma_rotation_rad[i];
    const std::string t_key = c10::str("sigma_cm.", kTranslation[i]);
    const std::string r_key = c10::str("sigma_deg.", kRotation[i]);
    if (!std::isfinite(t) || !std::isfinite(r)) {
      throw ConfigError(c10::str(
          label.path.string(), ": field '", std::isfinite(t) ? r_key : t_key,
          "' is null, expected a known 1-sigma (the label's translation was held, or its pose "
          "was not determined): refine a sequence of at least three frames"));
    }
    if (t > o.max_sigma_translation_m) {
      throw ConfigError(c10::str(label.path.string(), ": field '", t_key, "' is ", cm(t),
                                 ", expected at most ", cm(o.max_sigma_translation_m),
                                 " (--max-sigma-cm): the label is too uncertain to learn from"));
    }
    if (r > o.max_sigma_rotation_rad) {
      throw ConfigError(c10::str(label.path.string(), ": field '", r_key, "' is ", deg(r),
                                 ", expected at most ", deg(o.max_sigma_rotation_rad),
                                 " (--max-sigma-deg): the label is too uncertain to learn from"));
    }
  }
}

/// @throws ConfigError when K's entry `name` of the label differs from the drive's.
void check_k_entry(const AdaptLabel& label,
                   const dataset::SequenceInfo& drive,
                   const char* name,
                   double found,
                   double expected) {
  if (std::abs(found - expected) <= kCameraTolerance * std::max(1.0, std::abs(expected))) return;
  throw ConfigError(c10::str(label.camera_origin, ": camera ", name, " = ", found, ", expected ",
                             expected, " like the drive's ",
                             (drive.image_dir.parent_path() / "calib.txt").string(),
                             ": the label is from another camera"));
}

/// A symbolic link `link` -> `target`, replacing an earlier link. @throws IoError.
void replace_symlink(const fs::path& target, const fs::path& link) {
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(link, ec))) fs::remove(link, ec);
  if (fs::exists(fs::symlink_status(link, ec))) {
    throw IoError(c10::str("cannot make the label view: '", link.string(),
                           "' exists and is not a symbolic link"));
  }
  fs::create_directory_symlink(target, link, ec);
  if (ec) {
    throw IoError(
        c10::str("cannot link '", link.string(), "' to '", target.string(), "': ", ec.message()));
  }
}

ordered_json axes(const Eigen::Vector3d& v, double scale, const std::array<const char*, 3>& names) {
  ordered_json j;
  for (int i = 0; i < 3; ++i)
    j[names[i]] = std::isfinite(v[i]) ? ordered_json(v[i] * scale) : ordered_json(nullptr);
  return j;
}

/// adapt.json: what the run adapts, to what, from what, and the bounds the label passed.
ordered_json adapt_description(const AdaptRunOptions& o,
                               const AdaptLabel& label,
                               const dataset::SequenceInfo& drive) {
  ordered_json j;
  j["drive"] = fs::absolute(o.drive).lexically_normal().string();
  j["frames"] = drive.frames.size();
  j["labels"] = {{"file", fs::absolute(label.path).lexically_normal().string()},
                 {"sha256", label.sha256},
                 {"source", label.source},
                 {"T_cam_lidar", io::json_rows(label.T_cam_lidar.matrix())},
                 {"score_before", label.score_before},
                 {"score_after", label.score_after},
                 {"sigma_cm", axes(label.sigma_translation_m, 100.0, {"x", "y", "z"})},
                 {"sigma_deg", axes(label.sigma_rotation_rad, kRadToDeg, {"roll", "pitch", "yaw"})},
                 {"determined", label.determined}};
  j["camera"] = {
      {"width", drive.width}, {"height", drive.height}, {"K", io::json_rows(drive.calib.K)}};
  j["base_checkpoint"] = {
      {"path", o.base_checkpoint.string()},
      {"shipped", o.base_shipped},
      {"sha256", o.base_shipped ? ordered_json(o.base_sha256) : ordered_json(nullptr)}};
  j["thresholds"] = {{"max_sigma_cm", o.checks.max_sigma_translation_m * 100.0},
                     {"max_sigma_deg", o.checks.max_sigma_rotation_rad * kRadToDeg},
                     {"min_score", o.checks.min_score},
                     {"score_after_at_least_score_before", true},
                     {"determined", true}};
  j["config_overlay"] =
      o.overlay.empty() ? ordered_json(nullptr) : ordered_json(o.overlay.string());
  j["overrides"] = o.overrides;
  j["label_view"] = (o.train.out_dir / "label_view").string();
  return j;
}

/// With --resume, an existing adapt.json must describe the same adaptation.
/// @throws ConfigError naming the file and what differs.
void check_same_adaptation(const fs::path& adapt_json, const ordered_json& now) {
  if (!fs::exists(adapt_json)) return;
  ordered_json before;
  try {
    before =
        ordered_json::parse(core::read_file(adapt_json, core::kMaxSmallTextBytes, "adapt.json"));
  } catch (const ordered_json::parse_error& e) {
    throw FormatError(c10::str(adapt_json.string(), ": not JSON (", e.what(), ")"));
  }
  for (const auto& key : {"/drive", "/labels/sha256", "/base_checkpoint/path"}) {
    const ordered_json::json_pointer p(key);
    const ordered_json was = before.contains(p) ? before[p] : ordered_json(nullptr);
    if (was != now[p]) {
      throw ConfigError(c10::str("--resume: ", adapt_json.string(), " has ", key + 1, " = ",
                                 was.dump(), ", this run ", now[p].dump(),
                                 ": it is another adaptation, expected another --out"));
    }
  }
}
}  // namespace

void AdaptOptions::validate() const {
  const auto positive = [](const char* name, double v) {
    if (!(std::isfinite(v) && v > 0)) {
      throw ConfigError(
          c10::str("AdaptOptions::", name, " = ", v, ", expected a finite value > 0"));
    }
  };
  positive("max_sigma_translation_m", max_sigma_translation_m);
  positive("max_sigma_rotation_rad", max_sigma_rotation_rad);
  if (!(min_score >= 0.0 && min_score <= 1.0)) {
    throw ConfigError(
        c10::str("AdaptOptions::min_score = ", min_score, ", expected a value in [0, 1]"));
  }
}

AdaptLabel read_adapt_label(const fs::path& path) {
  AdaptLabel label;
  label.path = path;
  const std::string text = core::read_file(path, core::kMaxSmallTextBytes, "label");
  ordered_json j;
  try {
    j = ordered_json::parse(text);
  } catch (const ordered_json::parse_error& e) {
    throw FormatError(c10::str(path.string(), ": not JSON (", e.what(), ")"));
  }
  label.sha256 = core::sha256_hex(text);
  label.source = j.is_object() && j.contains("stages") ? "calibrate" : "refine";
  label.T_cam_lidar = io::read_pose_json(path);
  label.score_before = number_at(j, "score_before", path);
  label.score_after = number_at(j, "score_after", path);
  label.kept_start = bool_at(j, "kept_start", path);
  label.determined = bool_at(j, "determined", path);
  label.determinacy_tested = bool_at(j, "determinacy.tested", path);
  const auto& reason = at(j, "determinacy.reason", path);
  if (reason.is_string()) label.determinacy_reason = reason.get<std::string>();
  const std::array<const char*, 3> t = {"x", "y", "z"}, r = {"roll", "pitch", "yaw"};
  for (int i = 0; i < 3; ++i) {
    label.sigma_translation_m[i] = sigma_at(j, c10::str("sigma_cm.", t[i]), 0.01, path);
    label.sigma_rotation_rad[i] = sigma_at(j, c10::str("sigma_deg.", r[i]), 1.0 / kRadToDeg, path);
  }
  if (j.contains("lidar_elevation_offset_deg")) {
    label.lidar_elevation_offset_deg = number_at(j, "lidar_elevation_offset_deg", path);
  }
  read_label_camera(j, &label);
  return label;
}

void check_adapt_label(const AdaptLabel& label, const AdaptOptions& o) {
  const std::string file = label.path.string();
  if (!label.determinacy_tested) {
    throw ConfigError(
        c10::str(file, ": field 'determinacy.tested' is false, expected true: the ",
                 "label's pose must have passed refine's determinacy test (run refine "
                 "without --determinacy off, or calibrate with --refine on)"));
  }
  if (!label.determined) {
    throw ConfigError(c10::str(file, ": field 'determined' is false (", label.determinacy_reason,
                               "), expected true: the frames do not determine the pose"));
  }
  if (label.kept_start) {
    throw ConfigError(c10::str(file,
                               ": field 'kept_start' is true, expected false: no stage "
                               "improved the start, so the label would be the start"));
  }
  if (!(label.score_after >= label.score_before)) {
    throw ConfigError(c10::str(file, ": field 'score_after' is ", label.score_after,
                               ", expected at least score_before ", label.score_before));
  }
  if (!(label.score_after >= o.min_score)) {
    throw ConfigError(c10::str(file, ": field 'score_after' is ", label.score_after,
                               ", expected at least ", o.min_score, " (--min-score)"));
  }
  check_sigma(label, o);
  if (label.lidar_elevation_offset_deg != 0.0) {
    throw ConfigError(c10::str(file, ": field 'lidar_elevation_offset_deg' is ",
                               label.lidar_elevation_offset_deg,
                               ", expected 0: the label holds "
                               "for scans corrected so, and training reads them as stored"));
  }
}

void check_label_camera(const AdaptLabel& label, const dataset::SequenceInfo& drive) {
  const camera::Camera& c = label.camera;
  if (c.model() != camera::LensModel::kPinhole) {
    throw ConfigError(c10::str(label.camera_origin, ": camera model ", camera::to_string(c.model()),
                               ", expected pinhole like the drive's calib.txt (",
                               drive.image_dir.parent_path().string(), ")"));
  }
  if (c.width() != drive.width || c.height() != drive.height) {
    throw ConfigError(c10::str(label.camera_origin, ": image size ", c.width(), "x", c.height(),
                               " px, expected ", drive.width, "x", drive.height, " px like ",
                               drive.image_dir.string(), ": the label is from another camera"));
  }
  const Eigen::Matrix3d& K = drive.calib.K;
  check_k_entry(label, drive, "fx", c.fx(), K(0, 0));
  check_k_entry(label, drive, "fy", c.fy(), K(1, 1));
  check_k_entry(label, drive, "cx", c.cx(), K(0, 2));
  check_k_entry(label, drive, "cy", c.cy(), K(1, 2));
  check_k_entry(label, drive, "skew", c.skew(), K(0, 1));
}

fs::path write_label_view(const dataset::SequenceInfo& drive,
                          const AdaptLabel& label,
                          const fs::path& run_dir) {
  const fs::path root = run_dir / "label_view";
  const fs::path sequence = root / "sequences" / "00";
  std::error_code ec;
  fs::create_directories(sequence, ec);
  if (ec) throw IoError(c10::str("cannot create folder '", sequence.string(), "': ", ec.message()));
  replace_symlink(fs::absolute(drive.image_dir), sequence / "image_2");
  replace_symlink(fs::absolute(drive.scan_dir), sequence / "velodyne");
  io::write_calib(sequence / "calib.txt", io::with_extrinsic(drive.calib, label.T_cam_lidar),
                  "odometry");
  return root;
}

config::CalibConfig adapt_config(const config::CalibConfig& base,
                                 const fs::path& overlay,
                                 const std::vector<std::string>& overrides) {
  config::CalibConfig cfg = base;
  if (!overlay.empty()) config::apply_config_file(cfg, overlay);
  for (const auto& s : overrides) config::apply_override(cfg, s);
  cfg.validate();
  for (const auto& key : config::differing_keys(base, cfg)) {
    if (key.rfind("model.", 0) == 0 || key.rfind("input.", 0) == 0) {
      throw ConfigError(
          c10::str(key, " differs from the base checkpoint's (set by ",
                   overlay.empty() ? std::string("--set") : overlay.string() + " or --set",
                   "), expected the base network and input unchanged: adapt "
                   "changes only how it is trained"));
    }
  }
  return cfg;
}

AdaptSummary run_adaptation(const config::CalibConfig& base_config, const AdaptRunOptions& o) {
  o.checks.validate();
  AdaptSummary out;
  out.label = read_adapt_label(o.labels);
  check_adapt_label(out.label, o.checks);
  const dataset::KittiDataset drive_set = dataset::KittiDataset::folder(o.drive);
  const dataset::SequenceInfo& drive = drive_set.sequences().front();
  check_label_camera(out.label, drive);
  const config::CalibConfig cfg = adapt_config(base_config, o.overlay, o.overrides);
  out.frames = static_cast<int64_t>(drive.frames.size());
  if (cfg.train.batch_size > out.frames) {
    throw ConfigError(c10::str("train.batch_size = ", cfg.train.batch_size, " exceeds the ",
                               out.frames, " frames of the drive ", o.drive.string()));
  }
  const ordered_json description = adapt_description(o, out.label, drive);
  out.adapt_json = o.train.out_dir / "adapt.json";
  if (o.train.resume) check_same_adaptation(out.adapt_json, description);

  TrainRunOptions t = o.train;
  t.data_root = write_label_view(drive, out.label, o.train.out_dir);
  t.preset = "adapt";
  t.init_weights = o.base_checkpoint;
  t.checkpoint_metadata = description.dump(2) + "\n";
  core::write_file_atomic(out.adapt_json, t.checkpoint_metadata);
  out.train = run_training(cfg, t);
  return out;
}

}  // namespace calibformer::train
