#pragma once
/// @file Test deviations fixed in a file, so every evaluation of every model sees the same dT.
/// CSV with header `frame,tx_m,ty_m,tz_m,rx_rad,ry_rad,rz_rad`; each row is one dT with
/// R = Rz(rz) Ry(ry) Rx(rx), and T_init = dT * T_cam_lidar for test frame `frame`.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "calibformer/geometry/perturbation.h"

namespace calibformer::io {

struct Deviation {
  int64_t frame = 0;  ///< index into the test split, 0-based
  geometry::Pose dT = geometry::Pose::Identity();
};

/// Most rows of a deviation file: frame names have six digits (000000..999999).
inline constexpr int64_t kMaxDeviations = 1000000;

/// Draws one deviation per frame: dT_i = sample_perturbation(range, seed, i).
/// @throws ConfigError when num_frames is outside [0, kMaxDeviations] or the range is invalid.
std::vector<Deviation> generate_deviations(int64_t num_frames,
                                           const geometry::PerturbationRange& range,
                                           uint64_t seed);

/// Reads the CSV. @throws IoError (missing), FormatError (header, column count, non-number,
/// non-finite, with the line number).
std::vector<Deviation> read_deviations(const std::filesystem::path& path);

/// Writes the CSV atomically (%.12e). @throws IoError.
void write_deviations(const std::filesystem::path& path, const std::vector<Deviation>& deviations);

/// The deviation of every frame 0..num_frames-1, looked up by the rows' `frame` column.
/// Rows for frames >= num_frames are ignored.
/// @throws FormatError naming `source` and both counts when a frame has no row.
std::vector<geometry::Pose> deviations_for_frames(const std::vector<io::Deviation>& deviations,
                                                  size_t num_frames,
                                                  const std::string& source);

}  // namespace calibformer::io
