// Writers of the three calibration formats and the JSON pose reader (see kitti_calib.h).
#include <cmath>

#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/json_rows.h"
#include "calibformer/io/kitti_calib.h"

#include "kitti_text_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
constexpr const char* kTxtNumber = "%.12e";
/// Tolerance on the (0, 0, 0, 1) last row of a JSON pose.
constexpr double kLastRowTolerance = 1e-9;

std::string key_line(const std::string& key, const Eigen::MatrixXd& m) {
  return key + ": " + detail::format_numbers(detail::row_major(m), kTxtNumber) + "\n";
}

std::string projection_lines(const KittiCalib& calib) {
  std::string out;
  for (std::size_t i = 0; i < 4; ++i) out += key_line("P" + std::to_string(i), calib.P[i]);
  return out;
}

/// R0_rect * Tr_velo_to_cam as 3x4: LiDAR -> rectified camera 0.
Matrix34d lidar_to_rectified_cam0(const KittiCalib& calib) {
  geometry::Pose rect = geometry::Pose::Identity();
  rect.linear() = calib.R0_rect;
  return (rect * calib.Tr_velo_to_cam).matrix().topRows<3>();
}

/// The 4x4 "T_cam_lidar" field; `where` names the file and field in errors.
Eigen::Matrix4d json_matrix4(const nlohmann::json& field, const std::string& where) {
  if (!field.is_array() || field.size() != 4) {
    throw FormatError(
        str(where, ": found ", json_excerpt(field), ", expected 4 rows of 4 numbers"));
  }
  Eigen::Matrix4d m;
  for (std::size_t r = 0; r < 4; ++r) {
    const auto& row = field[r];
    if (!row.is_array() || row.size() != 4) {
      throw FormatError(str(where, ": row ", r, " is ", json_excerpt(row), ", expected 4 numbers"));
    }
    for (std::size_t c = 0; c < 4; ++c) {
      if (!row[c].is_number() || !std::isfinite(row[c].get<double>())) {
        throw FormatError(str(where, ": row ", r, " column ", c, " is ", json_excerpt(row[c]),
                              ", expected a finite number"));
      }
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = row[c].get<double>();
    }
  }
  return m;
}
}  // namespace

std::string format_kitti_odometry_calib(const KittiCalib& calib) {
  return projection_lines(calib) + key_line("Tr", lidar_to_rectified_cam0(calib));
}

std::string format_kitti_object_calib(const KittiCalib& calib) {
  return projection_lines(calib) + key_line("R0_rect", Eigen::Matrix3d::Identity()) +
         key_line("Tr_velo_to_cam", lidar_to_rectified_cam0(calib));
}

std::string format_calib_json(const KittiCalib& calib) {
  const geometry::Pose& t = calib.T_cam_lidar;
  const Eigen::Vector3d euler_deg = geometry::euler_from_rotation(t.linear()) * (180.0 / M_PI);
  const Eigen::Vector4d q = geometry::quaternion_from_rotation(t.linear());
  nlohmann::ordered_json j;
  j["frames"] = {{"target", "camera_2_rectified"}, {"source", "lidar"}};
  j["convention"] = "p_target = T_cam_lidar * p_source; metres";
  j["K"] = json_rows(calib.K);
  j["T_cam_lidar"] = json_rows(t.matrix());
  j["translation_m"] = {t.translation().x(), t.translation().y(), t.translation().z()};
  j["quaternion_wxyz"] = {q[0], q[1], q[2], q[3]};
  j["euler_deg"] = {{"rx", euler_deg.x()}, {"ry", euler_deg.y()}, {"rz", euler_deg.z()}};
  j["euler_convention"] = "R = Rz(rz) * Ry(ry) * Rx(rx)";
  // nlohmann prints the shortest text that reads back to the same double (round-trip exact).
  return j.dump(2) + "\n";
}

void write_calib(const fs::path& path, const KittiCalib& calib, const std::string& format) {
  std::string text;
  if (format == "odometry") {
    text = format_kitti_odometry_calib(calib);
  } else if (format == "object") {
    text = format_kitti_object_calib(calib);
  } else if (format == "json") {
    text = format_calib_json(calib);
  } else {
    throw ConfigError(
        str("calibration format = '", format, "', expected one of: odometry, object, json"));
  }
  core::write_file_atomic(path, text);
}

geometry::Pose read_pose_json(const fs::path& path) {
  const std::string text = detail::read_text_file(path, "pose JSON", core::kMaxSmallTextBytes);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(str(path.string(), ": invalid JSON: ", e.what()));
  }
  if (!j.is_object() || !j.contains("T_cam_lidar")) {
    throw FormatError(str(path.string(),
                          ": missing field 'T_cam_lidar' (expected 4 rows "
                          "of 4 numbers)"));
  }
  const std::string where = str(path.string(), ": field 'T_cam_lidar'");
  const Eigen::Matrix4d m = json_matrix4(j["T_cam_lidar"], where);
  const Eigen::RowVector4d last_row = m.row(3);
  if ((last_row - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kLastRowTolerance) {
    throw FormatError(str(where, ": last row is (", last_row[0], ", ", last_row[1], ", ",
                          last_row[2], ", ", last_row[3], "), expected (0, 0, 0, 1)"));
  }
  const Eigen::Matrix3d r = detail::checked_rotation(m.topLeftCorner<3, 3>(), where);
  return geometry::pose_from_rt(r, m.topRightCorner<3, 1>());
}

nlohmann::ordered_json error_summary_json(const geometry::ErrorSummary& s) {
  nlohmann::ordered_json j;
  j["translation_cm"] = {{"mean", s.translation_mean_cm},
                         {"x", s.translation_cm.x()},
                         {"y", s.translation_cm.y()},
                         {"z", s.translation_cm.z()},
                         {"median", s.translation_l2_median_cm},
                         {"p95", s.translation_l2_p95_cm},
                         {"l2_mean", s.translation_l2_mean_cm}};
  j["rotation_deg"] = {{"mean", s.rotation_mean_deg},         {"roll", s.rotation_deg.x()},
                       {"pitch", s.rotation_deg.y()},         {"yaw", s.rotation_deg.z()},
                       {"median", s.geodesic_median_deg},     {"p95", s.geodesic_p95_deg},
                       {"geodesic_mean", s.geodesic_mean_deg}};
  return j;
}

namespace {
/// Whether `value` nests at most `levels` arrays or objects deep (recursing no deeper).
bool nests_at_most(const nlohmann::json& value, int levels) {
  if (!value.is_structured()) return true;
  if (levels == 0) return false;
  for (const auto& e : value) {
    if (!nests_at_most(e, levels - 1)) return false;
  }
  return true;
}
}  // namespace

std::string json_excerpt(const nlohmann::json& value) {
  constexpr int kLevels = 4;
  constexpr std::size_t kChars = 200;
  if (!nests_at_most(value, kLevels)) {
    return str(value.is_array() ? "an array" : "an object", " of ", value.size(),
               " elements nested more than ", kLevels, " deep");
  }
  std::string text = value.dump();
  if (text.size() > kChars) {
    text = str(text.substr(0, kChars), "... (", text.size(), " characters)");
  }
  return text;
}

nlohmann::ordered_json json_rows(const Eigen::MatrixXd& m) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace calibformer::io
