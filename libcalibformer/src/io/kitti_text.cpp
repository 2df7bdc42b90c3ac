#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <utility>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/geometry/pose.h"

#include "kitti_text_impl.h"

namespace calibformer::io::detail {
namespace fs = std::filesystem;

namespace {
constexpr std::string_view kSpace = " \t";

/// Splits a line at spaces and tabs.
std::vector<std::string_view> split_tokens(std::string_view text) {
  std::vector<std::string_view> tokens;
  std::size_t pos = text.find_first_not_of(kSpace);
  while (pos != std::string_view::npos) {
    const std::size_t end = text.find_first_of(kSpace, pos);
    tokens.push_back(text.substr(pos, end == std::string_view::npos ? end : end - pos));
    pos = end == std::string_view::npos ? end : text.find_first_not_of(kSpace, end);
  }
  return tokens;
}

/// Parses a whole token as a double (C locale, no leading whitespace); false when it is not one.
bool parse_double(std::string_view token, double* value) {
  if (token.size() > 1 && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}
}  // namespace

std::string read_text_file(const fs::path& path,
                           const std::string& what,
                           std::uintmax_t max_bytes) {
  core::require_regular_file(path, "read " + what);
  std::string text = core::read_file(path, max_bytes, what);
  // A UTF-8 byte order mark, as some Windows editors write one, is no part of the text.
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  return text;
}

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    if (end == std::string_view::npos) break;
    text.remove_prefix(end + 1);
  }
  return lines;
}

bool is_blank(std::string_view line) {
  return line.find_first_not_of(kSpace) == std::string_view::npos;
}

std::vector<double> parse_numbers(std::string_view text,
                                  const std::string& where,
                                  std::size_t expected_count) {
  const auto tokens = split_tokens(text);
  std::vector<double> values(tokens.size());
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    if (!parse_double(tokens[i], &values[i])) {
      throw FormatError(str(where, ": value ", i + 1, " '", tokens[i],
                            "' is not a number (expected ", expected_count, " numbers)"));
    }
    if (!std::isfinite(values[i])) {
      throw FormatError(str(where, ": value ", i + 1, " '", tokens[i], "' is not finite (expected ",
                            expected_count, " finite numbers)"));
    }
  }
  if (values.size() != expected_count) {
    throw FormatError(str(where, ": found ", values.size(), " numbers, expected ", expected_count));
  }
  return values;
}

std::string format_numbers(const std::vector<double>& values, const char* fmt) {
  std::string out;
  char buffer[64];
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::snprintf(buffer, sizeof(buffer), fmt, values[i]);
    if (i > 0) out += ' ';
    out += buffer;
  }
  return out;
}

std::vector<double> row_major(const Eigen::MatrixXd& m) {
  std::vector<double> values;
  values.reserve(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) values.push_back(m(r, c));
  }
  return values;
}

Eigen::Matrix3d checked_rotation(const Eigen::Matrix3d& r, const std::string& where) {
  const double error = geometry::orthonormality_error(r);
  if (!(error <= kMaxOrthonormalityError)) {
    throw FormatError(str(where, ": rotation is not orthonormal (max |R R^T - I| = ", error,
                          ", expected <= ", kMaxOrthonormalityError, ")"));
  }
  const double det = r.determinant();
  if (det < 0) {
    throw FormatError(str(where, ": rotation is a reflection (det = ", det, ", expected +1)"));
  }
  return geometry::orthonormalize(r);
}

KeyValueText KeyValueText::read(const fs::path& path) {
  return KeyValueText(path, read_text_file(path, "KITTI calibration", core::kMaxSmallTextBytes));
}

KeyValueText::KeyValueText(fs::path path, std::string_view text) : path_(std::move(path)) {
  const auto lines = split_lines(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::string_view line = lines[i];
    const std::size_t begin = line.find_first_not_of(kSpace);
    if (begin == std::string_view::npos) continue;  // blank line
    line.remove_prefix(begin);
    // The key ends at the first colon or blank: "P2: 7.2e+02 ...", "R_rect 9.9e-01 ...".
    const std::size_t key_end = std::min(line.find(':'), line.find_first_of(kSpace));
    std::string_view rest = key_end == std::string_view::npos ? "" : line.substr(key_end);
    const std::size_t value_begin = rest.find_first_not_of(kSpace);
    rest = value_begin == std::string_view::npos ? "" : rest.substr(value_begin);
    if (!rest.empty() && rest.front() == ':') rest.remove_prefix(1);
    lines_[std::string(line.substr(0, key_end))].push_back(
        Line{std::string(rest), static_cast<int>(i + 1)});
  }
}

KeyValues KeyValueText::numbers(const std::string& key, std::size_t count) const {
  const auto it = lines_.find(key);
  if (it == lines_.end()) {
    throw FormatError(str(path_.string(), ": missing key '", key, "' (expected a line '", key,
                          ": <", count, " numbers>')"));
  }
  const auto& found = it->second;
  if (found.size() > 1) {
    throw FormatError(str(path_.string(), ":", found[1].number, ": key '", key,
                          "' appears again (first on line ", found[0].number, "), expected once"));
  }
  KeyValues kv;
  kv.where = str(path_.string(), ":", found[0].number, ": key '", key, "'");
  kv.values = parse_numbers(found[0].values, kv.where, count);
  return kv;
}

}  // namespace calibformer::io::detail
