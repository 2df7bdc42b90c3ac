#pragma once
/// @file KITTI odometry per-sequence text files: poses/NN.txt and times.txt.
#include <filesystem>
#include <vector>

#include "calibformer/geometry/pose.h"

namespace calibformer::io {

/// Reads poses/NN.txt: one 3x4 row-major pose of camera 0 in the world frame per line.
/// @throws IoError / FormatError (line number, non-finite value).
std::vector<geometry::Pose> read_kitti_poses(const std::filesystem::path& path);
/// Writes poses in the same format (%.12e) atomically.
void write_kitti_poses(const std::filesystem::path& path, const std::vector<geometry::Pose>& poses);

/// Reads times.txt: one timestamp [s] per line. @throws IoError / FormatError.
std::vector<double> read_kitti_times(const std::filesystem::path& path);
/// Writes times.txt (%.6e, as KITTI) atomically.
void write_kitti_times(const std::filesystem::path& path, const std::vector<double>& times);

}  // namespace calibformer::io
