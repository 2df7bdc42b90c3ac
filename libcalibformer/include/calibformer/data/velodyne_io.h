#pragma once
/// @file KITTI Velodyne scans: little-endian float32 records (x, y, z, reflectance), LiDAR frame.
#include <filesystem>

#include <torch/types.h>

namespace calibformer::data {

/// Reads a scan -> [N, 4] float32 (x, y, z [m], reflectance).
/// @throws IoError when missing/unreadable; FormatError when the size is not a multiple of 16
///         or a point has a NaN/Inf coordinate (message names the file and the point index).
torch::Tensor read_velodyne_bin(const std::filesystem::path& path);

/// Writes [N, 4] float32 atomically. @throws IoError.
void write_velodyne_bin(const std::filesystem::path& path, const torch::Tensor& points);

}  // namespace calibformer::data
