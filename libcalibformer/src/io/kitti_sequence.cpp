#include "calibformer/io/kitti_sequence.h"

#include <string>
#include <string_view>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"

#include "kitti_text_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
constexpr std::size_t kNumbersPerPose = 12;

/// One line per frame. Trailing blank lines are dropped; a blank line before the last frame
/// would shift every later frame, so it is an error.
std::vector<std::string_view> frame_lines(std::string_view text, const fs::path& path) {
  auto lines = detail::split_lines(text);
  while (!lines.empty() && detail::is_blank(lines.back())) lines.pop_back();
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (detail::is_blank(lines[i])) {
      throw FormatError(str(path.string(), ":", i + 1,
                            ": blank line before the last frame, expected one frame a line"));
    }
  }
  return lines;
}

std::string where(const fs::path& path, std::size_t index, const char* what) {
  return str(path.string(), ":", index + 1, ": ", what);
}
}  // namespace

std::vector<geometry::Pose> read_kitti_poses(const fs::path& path) {
  const std::string text =
      detail::read_text_file(path, "KITTI poses", detail::kMaxSequenceTextBytes);
  const auto lines = frame_lines(text, path);
  std::vector<geometry::Pose> poses;
  poses.reserve(lines.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto v = detail::parse_numbers(lines[i], where(path, i, "pose"), kNumbersPerPose);
    geometry::Pose pose = geometry::Pose::Identity();
    pose.matrix().topRows<3>() =
        Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(v.data());
    poses.push_back(pose);
  }
  return poses;
}

void write_kitti_poses(const fs::path& path, const std::vector<geometry::Pose>& poses) {
  std::string text;
  for (const auto& pose : poses) {
    const Eigen::MatrixXd rows = pose.matrix().topRows<3>();
    text += detail::format_numbers(detail::row_major(rows), "%.12e") + "\n";
  }
  core::write_file_atomic(path, text);
}

std::vector<double> read_kitti_times(const fs::path& path) {
  const std::string text =
      detail::read_text_file(path, "KITTI times", detail::kMaxSequenceTextBytes);
  const auto lines = frame_lines(text, path);
  std::vector<double> times;
  times.reserve(lines.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    times.push_back(detail::parse_numbers(lines[i], where(path, i, "timestamp"), 1)[0]);
    if (i > 0 && !(times[i] > times[i - 1])) {
      throw FormatError(str(where(path, i, "timestamp"), ": ", times[i],
                            " s is not after the line before (", times[i - 1],
                            " s); expected increasing times"));
    }
  }
  return times;
}

void write_kitti_times(const fs::path& path, const std::vector<double>& times) {
  std::string text;
  for (const double t : times) text += detail::format_numbers({t}, "%.6e") + "\n";
  core::write_file_atomic(path, text);
}

}  // namespace calibformer::io
