#include <charconv>
#include <cmath>
#include <limits>
#include <set>
#include <utility>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"

#include "calib_yaml_impl.h"
#include "kitti_text_impl.h"

namespace calibformer::io::detail {
namespace fs = std::filesystem;

namespace {
/// Tolerance on the last row (0, 0, 0, 1) of a rigid 4x4 matrix.
constexpr double kLastRowTolerance = 1e-9;
/// max |R R^T - I| of a rotation orthonormal up to rounding (a few ulps of 1).
constexpr double kExactOrthonormalityError = 1e-14;

bool starts_with_at(const std::string& text, std::size_t pos, const char* prefix) {
  return text.compare(pos, std::char_traits<char>::length(prefix), prefix) == 0;
}

/// OpenCV's own dialects: its YAML 1.0 header ("%YAML:1.0", which yaml-cpp rejects) or XML.
bool is_filestorage_text(const std::string& text) {
  const std::size_t begin = text.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return false;
  return starts_with_at(text, begin, "%YAML:") || starts_with_at(text, begin, "<?xml") ||
         starts_with_at(text, begin, "<opencv_storage>");
}

YAML::Node parse_yaml(const fs::path& path, const std::string& text) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw FormatError(str(path.string(), ":", e.mark.line + 1, ":", e.mark.column + 1,
                          ": malformed YAML: ", e.msg));
  }
}

/// OpenCV's FileStorage files, read without OpenCV's parser (it crashes or hangs on some
/// malformed files): XML by parse_opencv_xml; YAML by yaml-cpp once the "%YAML:1.0" directive
/// line (which yaml-cpp does not accept) is made a comment, so line numbers stay the file's.
/// OpenCV's `!!opencv-matrix` tags are kept by yaml-cpp and ignored here: a matrix reads as its
/// map of rows, cols, dt and data.
YAML::Node parse_filestorage(const fs::path& path, const std::string& text) {
  const std::size_t begin = text.find_first_not_of(" \t\r\n");
  if (text[begin] == '<') return parse_opencv_xml(path, text);
  std::string yaml = text;
  yaml[begin] = '#';  // "%YAML:1.0" -> "#YAML:1.0"
  return parse_yaml(path, yaml);
}

/// How a node that is not what was expected looks, for messages.
std::string describe(const YAML::Node& node) {
  if (!node.IsDefined()) return "nothing";
  if (node.IsMap()) return "a map";
  if (node.IsSequence()) return str("a list of ", node.size());
  if (node.IsNull()) return "an empty value";
  return "'" + node.Scalar() + "'";
}

bool parse_double(std::string_view token, double* value) {
  if (token.size() > 1 && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

std::string join(std::initializer_list<const char*> names) {
  std::string out;
  for (const char* name : names) out += (out.empty() ? "" : ", ") + std::string(name);
  return out;
}
}  // namespace

YamlDoc::YamlDoc(fs::path path, YAML::Node root, bool opencv)
    : path_(std::move(path)), root_(std::move(root)), opencv_(opencv) {}

YamlDoc YamlDoc::read(const fs::path& path, const std::string& what) {
  return parse(path, read_text_file(path, what, core::kMaxSmallTextBytes));
}

namespace {
/// A calibration file is text: a NUL or another control byte (tab, CR and LF aside) is refused
/// before any parser sees it (OpenCV's FileStorage crashes on some such input).
void check_text(const fs::path& path, const std::string& text) {
  for (size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') {
      throw FormatError(str(path.string(), ": byte ", i, " is the control character ",
                            static_cast<int>(c), ", expected a text file"));
    }
    if (c == 0x7f) {
      throw FormatError(str(path.string(), ": byte ", i, " is DEL, expected a text file"));
    }
  }
}
}  // namespace

YamlDoc YamlDoc::parse(const fs::path& path, const std::string& text) {
  check_text(path, text);
  const bool opencv = is_filestorage_text(text);
  YAML::Node root = opencv ? parse_filestorage(path, text) : parse_yaml(path, text);
  if (!root.IsMap()) {
    throw FormatError(str(path.string(), ": expected a YAML map of keys at the top level, found ",
                          describe(root)));
  }
  return YamlDoc(path, std::move(root), opencv);
}

std::string YamlDoc::where(const YAML::Node& node, const std::string& key) const {
  const int line = node.IsDefined() ? node.Mark().line : -1;
  if (line < 0) return str(path_.string(), ": ", key);
  return str(path_.string(), ":", line + 1, ": ", key);
}

void YamlDoc::fail(const YAML::Node& node,
                   const std::string& key,
                   const std::string& message) const {
  throw FormatError(where(node, key) + ": " + message);
}

YAML::Node YamlDoc::get(const YAML::Node& map,
                        const std::string& key,
                        const std::string& name) const {
  if (!map.IsMap()) fail(map, key, "expected a map of keys, found " + describe(map));
  return map[name];
}

YAML::Node YamlDoc::need(const YAML::Node& map,
                         const std::string& key,
                         const std::string& name) const {
  YAML::Node value = get(map, key, name);
  if (!value.IsDefined()) {
    fail(map, key.empty() ? name : key + "." + name, "missing key '" + name + "'");
  }
  return value;
}

double YamlDoc::number(const YAML::Node& node, const std::string& key) const {
  double value = 0.0;
  if (!node.IsScalar() || !parse_double(node.Scalar(), &value)) {
    fail(node, key, "expected a number, found " + describe(node));
  }
  if (!std::isfinite(value)) fail(node, key, "expected a finite number, found " + describe(node));
  return value;
}

int YamlDoc::integer(const YAML::Node& node, const std::string& key) const {
  const double value = number(node, key);
  if (value != std::floor(value) || std::abs(value) > std::numeric_limits<int>::max()) {
    fail(node, key, "expected an integer, found " + describe(node));
  }
  return static_cast<int>(value);
}

std::string YamlDoc::text(const YAML::Node& node, const std::string& key) const {
  if (!node.IsScalar()) fail(node, key, "expected a text value, found " + describe(node));
  return node.Scalar();
}

std::vector<double> YamlDoc::numbers(const YAML::Node& node,
                                     const std::string& key,
                                     std::size_t expected,
                                     const std::string& meaning) const {
  if (!node.IsSequence()) fail(node, key, "expected a list of numbers, found " + describe(node));
  std::vector<double> values;
  for (std::size_t i = 0; i < node.size(); ++i) {
    values.push_back(number(node[i], str(key, "[", i, "]")));
  }
  if (expected != 0 && values.size() != expected) {
    fail(node, key,
         str("found ", values.size(), " numbers, expected ", expected,
             meaning.empty() ? "" : " (" + meaning + ")"));
  }
  return values;
}

std::vector<double> YamlDoc::vector(const YAML::Node& node, const std::string& key) const {
  if (!node.IsMap()) return numbers(node, key);
  const int rows = integer(need(node, key, "rows"), key + ".rows");
  const int cols = integer(need(node, key, "cols"), key + ".cols");
  if (rows < 0 || cols < 0 || (rows != 1 && cols != 1)) {
    fail(node, key, str("is ", rows, " x ", cols, ", expected one row or one column"));
  }
  const std::size_t count = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  if (count == 0) fail(node, key, str("is ", rows, " x ", cols, ", expected at least one value"));
  return numbers(need(node, key, "data"), key + ".data", count,
                 str("rows x cols = ", rows, " x ", cols));
}

Eigen::MatrixXd YamlDoc::matrix(const YAML::Node& node,
                                const std::string& key,
                                int rows,
                                int cols) const {
  const auto count = static_cast<std::size_t>(rows * cols);
  std::vector<double> values;
  if (node.IsMap()) {
    const int r = integer(need(node, key, "rows"), key + ".rows");
    const int c = integer(need(node, key, "cols"), key + ".cols");
    if (r != rows || c != cols) {
      fail(node, key, str("is ", r, " x ", c, ", expected ", rows, " x ", cols));
    }
    values = numbers(need(node, key, "data"), key + ".data", count);
  } else if (node.IsSequence() && node.size() > 0 && node[0].IsSequence()) {
    if (node.size() != static_cast<std::size_t>(rows)) {
      fail(node, key, str("has ", node.size(), " rows, expected ", rows));
    }
    for (std::size_t r = 0; r < node.size(); ++r) {
      const auto row = numbers(node[r], str(key, "[", r, "]"), static_cast<std::size_t>(cols));
      values.insert(values.end(), row.begin(), row.end());
    }
  } else {
    values = numbers(node, key, count, str(rows, " x ", cols, " row by row"));
  }
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      values.data(), rows, cols);
}

geometry::Pose YamlDoc::rigid(const YAML::Node& node, const std::string& key) const {
  return check_rigid(matrix(node, key, 4, 4), where(node, key));
}

void YamlDoc::check_keys(const YAML::Node& map,
                         const std::string& key,
                         std::initializer_list<const char*> known) const {
  if (!map.IsMap()) fail(map, key, "expected a map of keys, found " + describe(map));
  std::set<std::string> seen;
  for (const auto& entry : map) {
    const std::string name = entry.first.Scalar();
    bool is_known = false;
    for (const char* k : known) is_known = is_known || name == k;
    const std::string full = key.empty() ? name : key + "." + name;
    if (!is_known) {
      fail(entry.first, full, "unknown key '" + name + "' (known: " + join(known) + ")");
    }
    if (!seen.insert(name).second) fail(entry.first, full, "key '" + name + "' is given twice");
  }
}

geometry::Pose check_rigid(const Eigen::Matrix4d& m, const std::string& where) {
  const Eigen::RowVector4d last = m.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kLastRowTolerance) {
    throw FormatError(str(where, ": not a rigid transform: last row is (", last(0), ", ", last(1),
                          ", ", last(2), ", ", last(3), "), expected (0, 0, 0, 1)"));
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double error = geometry::orthonormality_error(r);
  if (!(error <= kMaxRigidOrthonormalityError)) {
    throw FormatError(str(where, ": not a rigid transform: max |R R^T - I| = ", error,
                          ", expected <= ", kMaxRigidOrthonormalityError));
  }
  if (r.determinant() < 0) {
    throw FormatError(str(where, ": not a rigid transform: R is a reflection (det = ",
                          r.determinant(), ", expected +1)"));
  }
  // A rotation orthonormal to rounding is kept as written, so that files round-trip exactly.
  const bool exact = error <= kExactOrthonormalityError;
  return geometry::pose_from_rt(exact ? r : geometry::orthonormalize(r), m.block<3, 1>(0, 3));
}

std::string format_number(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

void emit_numbers(YAML::Emitter& out, const std::vector<double>& values) {
  out << YAML::Flow << YAML::BeginSeq;
  for (const double v : values) out << format_number(v);
  out << YAML::EndSeq;
}

void emit_rows(YAML::Emitter& out, const Eigen::MatrixXd& m) {
  out << YAML::BeginSeq;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    const Eigen::RowVectorXd row = m.row(r);
    emit_numbers(out, std::vector<double>(row.data(), row.data() + row.size()));
  }
  out << YAML::EndSeq;
}

void emit_rows_cols_data(YAML::Emitter& out, const Eigen::MatrixXd& m) {
  out << YAML::BeginMap << YAML::Key << "rows" << YAML::Value << m.rows() << YAML::Key << "cols"
      << YAML::Value << m.cols() << YAML::Key << "data" << YAML::Value;
  emit_numbers(out, row_major(m));
  out << YAML::EndMap;
}

std::string emitted_text(const YAML::Emitter& out, const fs::path& path) {
  if (!out.good()) {
    throw IoError(str("cannot write '", path.string(), "': YAML emitter: ", out.GetLastError()));
  }
  return std::string(out.c_str()) + "\n";
}

}  // namespace calibformer::io::detail
