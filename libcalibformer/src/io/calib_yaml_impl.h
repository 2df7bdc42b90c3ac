#pragma once
/// @file Private helpers for the YAML calibration formats (camera_calib*.cpp, rig.cpp): one
/// document tree for yaml-cpp and cv::FileStorage input, typed field access whose errors name
/// the file, the key and (for yaml-cpp input) the line, and exact number output.
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "calibformer/geometry/pose.h"

namespace calibformer::io::detail {

/// Largest accepted max |R R^T - I| of a 4x4 rigid transform in a YAML file.
constexpr double kMaxRigidOrthonormalityError = 1e-6;

/// A parsed YAML document and the file it came from.
class YamlDoc {
 public:
  /// Reads and parses `path` (see parse); `what` names the file in an IoError ("cannot read
  /// <what> '<path>'"). @throws IoError, FormatError.
  static YamlDoc read(const std::filesystem::path& path, const std::string& what = "calibration");
  /// Parses `text`, the contents of `path`: with cv::FileStorage when it starts with
  /// "%YAML:" (OpenCV's YAML 1.0 header) or is XML, with yaml-cpp otherwise. FileStorage's
  /// tree is converted to YAML nodes (numbers exactly), without line numbers.
  /// @throws FormatError naming the file (and the line for yaml-cpp) when it is malformed.
  static YamlDoc parse(const std::filesystem::path& path, const std::string& text);

  const std::filesystem::path& path() const { return path_; }
  const YAML::Node& root() const { return root_; }
  /// True when the document was read through cv::FileStorage.
  bool is_opencv() const { return opencv_; }

  /// "<path>:<line>: <key>", or "<path>: <key>" when the node has no line.
  std::string where(const YAML::Node& node, const std::string& key) const;
  /// Throws FormatError "<where(node, key)>: <message>".
  [[noreturn]] void fail(const YAML::Node& node,
                         const std::string& key,
                         const std::string& message) const;

  /// The map entry `name` of `map`, undefined when absent. @throws FormatError when `map` is
  /// not a map (`key` names it).
  YAML::Node get(const YAML::Node& map, const std::string& key, const std::string& name) const;
  /// The map entry `name`. @throws FormatError "missing key" naming `key` + "." + name.
  YAML::Node need(const YAML::Node& map, const std::string& key, const std::string& name) const;

  double number(const YAML::Node& node, const std::string& key) const;
  int integer(const YAML::Node& node, const std::string& key) const;
  std::string text(const YAML::Node& node, const std::string& key) const;
  /// A sequence of numbers; `expected` (when not 0) is the count it must have, `meaning` names
  /// the values in the message ("fu fv pu pv").
  std::vector<double> numbers(const YAML::Node& node,
                              const std::string& key,
                              std::size_t expected = 0,
                              const std::string& meaning = "") const;
  /// A vector given as a list or as a {rows, cols, data} map with one row or one column.
  std::vector<double> vector(const YAML::Node& node, const std::string& key) const;
  /// A rows x cols matrix given as a {rows, cols, data} map (OpenCV's opencv-matrix, ROS's
  /// matrices), a list of rows, or a flat list in row-major order.
  Eigen::MatrixXd matrix(const YAML::Node& node, const std::string& key, int rows, int cols) const;
  /// A rigid 4x4 matrix (check_rigid). @throws FormatError naming the key.
  geometry::Pose rigid(const YAML::Node& node, const std::string& key) const;

  /// @throws FormatError naming each key of `map` that `known` lacks (and listing `known`), and
  ///         a key given twice.
  void check_keys(const YAML::Node& map,
                  const std::string& key,
                  std::initializer_list<const char*> known) const;

 private:
  YamlDoc(std::filesystem::path path, YAML::Node root, bool opencv);
  std::filesystem::path path_;
  YAML::Node root_;
  bool opencv_ = false;
};

/// Checks that `m` is rigid: max |R R^T - I| <= kMaxRigidOrthonormalityError, det R > 0 and
/// last row (0, 0, 0, 1); returns it with R orthonormalised (unless it already is, to rounding).
/// @throws FormatError "<where>: ..." saying which test failed and by how much.
geometry::Pose check_rigid(const Eigen::Matrix4d& m, const std::string& where);

/// The shortest decimal form of `value` that reads back to the same double ("0.1", "1e-05").
std::string format_number(double value);

/// An OpenCV FileStorage XML file (`<opencv_storage>`) as the YAML tree cv::FileStorage would
/// give: our own parser, not OpenCV's (which crashes on some malformed files).
/// @throws FormatError naming the file and line.
YAML::Node parse_opencv_xml(const std::filesystem::path& path, const std::string& text);

/// Emits numbers as a flow sequence, each in format_number's form.
void emit_numbers(YAML::Emitter& out, const std::vector<double>& values);
/// Emits a matrix as a block sequence of rows (flow sequences), as Kalibr writes T_cn_cnm1.
void emit_rows(YAML::Emitter& out, const Eigen::MatrixXd& m);
/// Emits a matrix as a {rows, cols, data} map (data row-major), as ROS camera_info writes one.
void emit_rows_cols_data(YAML::Emitter& out, const Eigen::MatrixXd& m);

/// Emitter text plus a final newline. @throws IoError naming `path` when the emitter failed.
std::string emitted_text(const YAML::Emitter& out, const std::filesystem::path& path);

}  // namespace calibformer::io::detail
