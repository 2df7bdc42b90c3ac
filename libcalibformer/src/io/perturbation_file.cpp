#include "calibformer/io/perturbation_file.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"

namespace calibformer::io {
namespace {
constexpr const char* kHeader = "frame,tx_m,ty_m,tz_m,rx_rad,ry_rad,rz_rad";
/// Largest deviation CSV [bytes]: 64 MiB (~500k rows).
constexpr std::uintmax_t kMaxDeviationFileBytes = std::uintmax_t{64} << 20;

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

double parse_number(const std::filesystem::path& path, int line_no, const std::string& cell) {
  try {
    size_t used = 0;
    const double v = std::stod(cell, &used);
    if (used != cell.size() && cell.find_first_not_of(" \t\r", used) != std::string::npos) throw 1;
    if (!std::isfinite(v)) throw 1;
    return v;
  } catch (...) {
    throw FormatError(
        str(path.string(), ":", line_no, ": expected a finite number, found '", cell, "'"));
  }
}
}  // namespace

std::vector<Deviation> generate_deviations(int64_t num_frames,
                                           const geometry::PerturbationRange& range,
                                           uint64_t seed) {
  range.validate();
  if (num_frames < 0 || num_frames > kMaxDeviations) {
    throw ConfigError(str(num_frames, " deviations requested, expected 0 to ", kMaxDeviations,
                          " (one per test frame)"));
  }
  std::vector<Deviation> out;
  out.reserve(static_cast<size_t>(num_frames));
  for (int64_t i = 0; i < num_frames; ++i) {
    out.push_back({i, geometry::sample_perturbation(range, seed, static_cast<uint64_t>(i))});
  }
  return out;
}

std::vector<Deviation> read_deviations(const std::filesystem::path& path) {
  std::istringstream in(core::read_file(path, kMaxDeviationFileBytes, "deviation CSV"));
  std::string line;
  int line_no = 0;
  std::vector<Deviation> out;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line_no == 1) {
      if (line != kHeader) {
        throw FormatError(
            str(path.string(), ":1: expected header '", kHeader, "', found '", line, "'"));
      }
      continue;
    }
    if (line.empty()) continue;
    const auto cells = split_csv(line);
    if (cells.size() != 7) {
      throw FormatError(
          str(path.string(), ":", line_no, ": expected 7 columns, found ", cells.size()));
    }
    double v[7];
    for (int k = 0; k < 7; ++k) v[k] = parse_number(path, line_no, cells[static_cast<size_t>(k)]);
    // 2^53: the largest frame a double holds exactly (and far inside int64_t).
    if (v[0] < 0 || v[0] != std::floor(v[0]) || v[0] > 9007199254740992.0) {
      throw FormatError(str(path.string(), ":", line_no,
                            ": frame must be an integer in "
                            "[0, 2^53], found ",
                            cells[0]));
    }
    Deviation d;
    d.frame = static_cast<int64_t>(v[0]);
    d.dT = geometry::pose_from_rt(geometry::rotation_from_euler({v[4], v[5], v[6]}),
                                  {v[1], v[2], v[3]});
    out.push_back(d);
  }
  if (line_no == 0) throw FormatError(path.string() + ": empty file, expected a CSV header");
  return out;
}

void write_deviations(const std::filesystem::path& path, const std::vector<Deviation>& deviations) {
  std::string text = std::string(kHeader) + "\n";
  char buf[256];
  for (const auto& d : deviations) {
    const Eigen::Vector3d t = d.dT.translation();
    const Eigen::Vector3d e = geometry::euler_from_rotation(d.dT.linear());
    std::snprintf(buf, sizeof(buf), "%ld,%.12e,%.12e,%.12e,%.12e,%.12e,%.12e\n",
                  static_cast<long>(d.frame), t.x(), t.y(), t.z(), e.x(), e.y(), e.z());
    text += buf;
  }
  core::write_file_atomic(path, text);
}

std::vector<geometry::Pose> deviations_for_frames(const std::vector<io::Deviation>& deviations,
                                                  size_t num_frames,
                                                  const std::string& source) {
  std::vector<geometry::Pose> out(num_frames, geometry::Pose::Identity());
  std::vector<bool> seen(num_frames, false);
  for (const auto& d : deviations) {
    if (d.frame < 0 || static_cast<size_t>(d.frame) >= num_frames) continue;  // extra rows
    out[static_cast<size_t>(d.frame)] = d.dT;
    seen[static_cast<size_t>(d.frame)] = true;
  }
  const auto missing = std::find(seen.begin(), seen.end(), false);
  if (missing != seen.end()) {
    throw FormatError(str(source, ": has ", deviations.size(), " deviation rows but the split has ",
                          num_frames, " frames (no row for frame ", missing - seen.begin(), ")"));
  }
  return out;
}

}  // namespace calibformer::io
