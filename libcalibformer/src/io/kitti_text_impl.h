#pragma once
/// @file Private helpers for KITTI's whitespace-separated text formats (calib, poses, times).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace calibformer::io::detail {

/// Largest accepted max |R R^T - I| of a parsed rotation (KITTI prints 7 digits: ~1e-7).
constexpr double kMaxOrthonormalityError = 1e-5;

/// Largest poses/times file [bytes]: 256 MiB (over a million frames).
constexpr std::uintmax_t kMaxSequenceTextBytes = std::uintmax_t{256} << 20;

/// Reads a whole text file of at most `max_bytes` (checked before reading), without a leading
/// UTF-8 byte order mark.
/// @throws IoError "cannot read <what> '<path>'", FormatError when it is larger.
std::string read_text_file(const std::filesystem::path& path,
                           const std::string& what,
                           std::uintmax_t max_bytes);

/// Splits text into lines; a trailing '\r' (CRLF files) is dropped from each line.
std::vector<std::string_view> split_lines(std::string_view text);

/// True when the line holds only spaces and tabs.
bool is_blank(std::string_view line);

/// Parses whitespace-separated numbers, exactly `expected_count` of them, all finite.
/// `where` starts every error message, e.g. "calib.txt:3: key 'P2'".
/// @throws FormatError saying what was found and what was expected.
std::vector<double> parse_numbers(std::string_view text,
                                  const std::string& where,
                                  std::size_t expected_count);

/// Formats numbers with the printf format `fmt` (such as "%.12e"), separated by single spaces.
std::string format_numbers(const std::vector<double>& values, const char* fmt);

/// Row-major copy of a matrix's coefficients (KITTI stores 3x4 and 3x3 matrices row by row).
std::vector<double> row_major(const Eigen::MatrixXd& m);

/// Checks that `r` is a rotation (max |R R^T - I| <= kMaxOrthonormalityError, det > 0) and
/// returns the closest exact rotation. @throws FormatError starting with `where`.
Eigen::Matrix3d checked_rotation(const Eigen::Matrix3d& r, const std::string& where);

/// Numbers of one key with the location to use in later error messages.
struct KeyValues {
  std::vector<double> values;
  std::string where;  ///< "<path>:<line>: key '<name>'"
};

/// The key lines of a KITTI calibration file: `NAME: v1 v2 ...` or `NAME v1 v2 ...` (KITTI
/// tracking calibs omit the colon). Lines are indexed by key; values are parsed only on request,
/// so keys we do not need (`calib_time: 09-Jan-2012 13:57:47`, `S_00`, ...) are never parsed.
class KeyValueText {
 public:
  /// @throws IoError when the file cannot be read.
  static KeyValueText read(const std::filesystem::path& path);
  KeyValueText(std::filesystem::path path, std::string_view text);

  bool has(const std::string& key) const { return lines_.count(key) > 0; }
  const std::filesystem::path& path() const { return path_; }

  /// The values of `key`: exactly `count` finite numbers.
  /// @throws FormatError naming the file and key when it is missing or appears twice, and its
  ///         line number when a value is malformed.
  KeyValues numbers(const std::string& key, std::size_t count) const;

 private:
  struct Line {
    std::string values;  ///< the text after the key (and its colon)
    int number = 0;      ///< 1-based line number
  };
  std::filesystem::path path_;
  std::map<std::string, std::vector<Line>> lines_;
};

}  // namespace calibformer::io::detail
