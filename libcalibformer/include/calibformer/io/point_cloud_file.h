#pragma once
/// @file Point-cloud files of the common tools: PCD (PCL; `ascii`, `binary`,
/// `binary_compressed`) and PLY (`ascii`, `binary_little_endian`), read as a PointCloud.
///
/// Fields, in any order and of any numeric type:
/// - `x y z` (required, count 1) in metres;
/// - the reflectance from `intensity`, else `reflectivity`, else `i`: kept where every value
///   lies in [0, 1], else divided by 255 where every value is at most 255 (8-bit drivers), else
///   by 65535 (Ouster's 16-bit reflectivity), else by the largest value; 0 without such a field;
/// - `ring`: the laser of each point (integer values);
/// - a per-point time from `t`, else `time`, else `timestamp`, else `offset_time`. Its unit is
///   the one that makes the scan's time span a sweep, 5 ms to 0.5 s: seconds (Velodyne's ROS
///   driver, Hesai), milliseconds, microseconds, or nanoseconds (Ouster `t`, Livox
///   `offset_time`); the four ranges do not overlap. Times are stored as seconds after the
///   scan's first return. A span that fits no unit is an error; a field whose values are all
///   equal carries no time and is ignored.
/// Points with a non-finite coordinate (the empty cells of an organised cloud) are dropped;
/// other fields' values must be finite. Every error names the file and the field or line.
///
/// The readers are our own: PCL's `pcl_io` needs 270 Debian packages (77 MB, VTK and Qt among
/// them) and Open3D's readers keep no ring or time field (docs/lidars.md).
#include <filesystem>
#include <string>

#include "calibformer/io/velodyne_io.h"

namespace calibformer::io {

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };
/// "ascii" | "binary" | "binary_compressed". @throws ConfigError.
PcdEncoding parse_pcd_encoding(const std::string& name);

/// @throws IoError when unreadable; FormatError naming the file and what is wrong.
PointCloud read_pcd(const std::filesystem::path& path);
PointCloud read_ply(const std::filesystem::path& path);

/// Writes x y z intensity (float32), ring (uint16, where the cloud has rings) and t (float64
/// seconds, where it has times), atomically. @throws IoError.
void write_pcd(const std::filesystem::path& path, const PointCloud& cloud, PcdEncoding encoding);
void write_ply(const std::filesystem::path& path, const PointCloud& cloud, bool binary);

/// LZF (liblzf's format, as PCD's binary_compressed uses it). decompress throws FormatError
/// naming `what` unless the stream decodes to exactly `size` bytes.
std::string lzf_compress(const std::string& data);
std::string lzf_decompress(const std::string& data, size_t size, const std::string& what);

}  // namespace calibformer::io
