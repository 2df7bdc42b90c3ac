#pragma once
/// @file LiDAR scans: KITTI Velodyne `.bin` (little-endian float32 records x, y, z, reflectance
/// in [0, 1], 16 bytes) and nuScenes `.pcd.bin` (float32 x, y, z, intensity 0-255, ring,
/// 20 bytes), both in the LiDAR frame and both read as a PointCloud (x, y, z [m], reflectance
/// in [0, 1]: nuScenes intensity / 255). One is never read as the other: a size that fits
/// neither record, and a file whose values break the other format's ranges, are errors.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace calibformer::io {

/// A scan as read: N rows of 4 float32 (x, y, z [m] in the LiDAR frame, reflectance in [0, 1]),
/// in the order the file stores them, and the per-point channels the file has.
struct PointCloud {
  std::vector<float> rows;  ///< 4 N values, row-major
  /// The laser (ring) of each point, where the file stores one (nuScenes, PCD/PLY `ring`);
  /// empty otherwise. Any numbering: only equality matters.
  std::vector<int32_t> ring;
  /// Seconds after the scan's first return, where the file stores per-point times (PCD/PLY);
  /// empty otherwise.
  std::vector<double> time_s;

  int64_t size() const { return static_cast<int64_t>(rows.size() / 4); }
  const float* data() const { return rows.data(); }
  float* data() { return rows.data(); }
  /// The n x 4 rows starting at `first` (n values * 4 copied).
  static PointCloud from_rows(const float* first, int64_t n) {
    PointCloud cloud;
    cloud.rows.assign(first, first + 4 * n);
    return cloud;
  }
};

/// Most points one scan may hold (4 Mi: 64 MiB of KITTI records, ~14x a 128-beam sweep). A
/// larger file is refused from its size before anything is read.
constexpr int64_t kMaxScanPoints = int64_t{1} << 22;

/// Largest coordinate a scan may hold [m]: long-range LiDARs reach a few hundred metres, so a
/// point beyond 1 km is a scan in other units (millimetres) or garbage.
constexpr float kMaxCoordinateM = 1000.0f;

/// Reads a scan -> a PointCloud.
/// @throws IoError when missing/unreadable; FormatError when the size is not a multiple of 16
///         or a point has a NaN/Inf value or a coordinate beyond kMaxCoordinateM (message names
///         the file and the point index).
PointCloud read_velodyne_bin(const std::filesystem::path& path);

enum class CloudFormat {
  kAuto,  ///< by the name: ".pcd.bin" nuScenes, ".pcd" PCD, ".ply" PLY, KITTI otherwise
  kKitti,
  kNuscenes,
  kPcd,  ///< point_cloud_file.h
  kPly,
};
/// "auto" | "kitti" | "nuscenes" | "pcd" | "ply". @throws ConfigError naming --cloud-format.
CloudFormat parse_cloud_format(const std::string& name);
std::string to_string(CloudFormat format);
/// kAuto resolved by the file name; the others as they are.
CloudFormat resolve_cloud_format(CloudFormat format, const std::filesystem::path& path);

/// Reads a nuScenes `.pcd.bin` -> a PointCloud (x, y, z, intensity / 255, and its ring).
/// @throws IoError; FormatError when the size is not a multiple of 20, a value is not finite,
///         the intensity lies outside [0, 255] or the ring is not an integer in [0, 255]
///         (e.g. a KITTI scan read as nuScenes).
PointCloud read_nuscenes_bin(const std::filesystem::path& path);

/// Reads a scan of any of the formats. A KITTI read also rejects a file whose "reflectance" lies
/// outside [0, 1.5] for more than 5 % of its points, which is what a nuScenes file gives when
/// read with 16-byte records (docs/calibrate.md).
PointCloud read_scan(const std::filesystem::path& path, CloudFormat format = CloudFormat::kAuto);

/// Raises every point's elevation angle by `offset_rad` (a negative one lowers it), keeping its
/// range and azimuth: the correction for a spinning LiDAR whose beams all point lower than its
/// intrinsic calibration says. KITTI's HDL-64E scans need +0.205 deg (Deschaud, IMLS-SLAM,
/// ICRA 2018; docs/refine.md "LiDAR elevation"). Points on the sensor's z axis are kept.
/// `points` is changed in place.
void raise_elevation(PointCloud& points, double offset_rad);

/// Writes the rows as KITTI 16-byte records, atomically. @throws IoError.
void write_velodyne_bin(const std::filesystem::path& path, const PointCloud& points);

}  // namespace calibformer::io
