#include "calibformer/io/velodyne_io.h"

#include <cmath>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/point_cloud_file.h"

namespace calibformer::io {
namespace fs = std::filesystem;

// KITTI scans are little-endian float32; we read them by memcpy.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "velodyne_io assumes a little-endian host");

namespace {
constexpr int64_t kFloatsPerPoint = 4;
constexpr int64_t kBytesPerPoint = kFloatsPerPoint * static_cast<int64_t>(sizeof(float));
constexpr int64_t kNuscenesFloats = 5;
constexpr int64_t kNuscenesBytes = kNuscenesFloats * static_cast<int64_t>(sizeof(float));

/// The file's size, after checking it is a regular file. @throws IoError.
int64_t scan_size(const fs::path& path) {
  core::require_regular_file(path, "open scan");
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw IoError(str("cannot read scan '", path.string(), "': ", ec.message()));
  return static_cast<int64_t>(size);
}

/// Reads `num_bytes` from the start of `path` into `out`. @throws IoError.
void read_bytes(const fs::path& path, int64_t num_bytes, char* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(str("cannot open scan '", path.string(), "'"));
  in.read(out, num_bytes);
  if (!in) throw IoError(str(path.string(), ": short read"));
}

/// @throws FormatError when a scan claims more than kMaxScanPoints (checked on the file size,
/// before any memory is taken: a sparse multi-GB file fails at once).
void check_scan_points(int64_t num_bytes, int64_t record_bytes, const fs::path& path) {
  if (num_bytes / record_bytes > kMaxScanPoints) {
    throw FormatError(str(path.string(), ": ", num_bytes, " bytes is ", num_bytes / record_bytes,
                          " points, expected at most ", kMaxScanPoints,
                          " points in one scan (a spinning LiDAR's sweep has up to ~300k)"));
  }
}

/// @throws FormatError naming the first point with a NaN or Inf value, or a coordinate beyond
/// kMaxCoordinateM (a scan not in metres, or garbage).
void check_finite(const PointCloud& points, const fs::path& path) {
  const float* v = points.data();
  const auto n = static_cast<int64_t>(points.rows.size());
  static constexpr const char* kFields[] = {"x", "y", "z", "reflectance"};
  for (int64_t i = 0; i < n; ++i) {
    const bool coordinate = i % kFloatsPerPoint < 3;
    if (std::isfinite(v[i]) && !(coordinate && std::fabs(v[i]) > kMaxCoordinateM)) continue;
    throw FormatError(
        str(path.string(), ": point ", i / kFloatsPerPoint, " has ", kFields[i % kFloatsPerPoint],
            " = ", v[i],
            std::isfinite(v[i])
                ? str(", expected coordinates within +-", kMaxCoordinateM, " m (a scan in metres)")
                : std::string(", expected finite x, y, z, reflectance")));
  }
}
}  // namespace

PointCloud read_velodyne_bin(const fs::path& path) {
  const int64_t num_bytes = scan_size(path);
  if (num_bytes % kBytesPerPoint != 0) {
    throw FormatError(str(
        path.string(), ": ", num_bytes, " bytes is not a multiple of 16 (x, y, z, r as float32)",
        num_bytes % kNuscenesBytes == 0 ? "; it fits nuScenes 20-byte records: use --cloud-format "
                                          "nuscenes"
                                        : ""));
  }
  check_scan_points(num_bytes, kBytesPerPoint, path);
  PointCloud points;
  points.rows.resize(static_cast<size_t>(num_bytes / kBytesPerPoint * kFloatsPerPoint));
  read_bytes(path, num_bytes, reinterpret_cast<char*>(points.data()));
  check_finite(points, path);
  return points;
}

namespace {
constexpr const char* kNuscenesSuffix = ".pcd.bin";

bool has_nuscenes_suffix(const fs::path& path) {
  const std::string name = path.filename().string();
  const std::string suffix = kNuscenesSuffix;
  return name.size() > suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// KITTI reflectance is in [0, 1]; a nuScenes file read with 16-byte records puts x, y, z,
/// intensity and ring in that column in turn.
void check_kitti_reflectance(const PointCloud& points, const fs::path& path) {
  const float* a = points.data();
  int64_t outside = 0;
  for (int64_t i = 0; i < points.size(); ++i) {
    if (a[4 * i + 3] < 0.0f || a[4 * i + 3] > 1.5f) ++outside;
  }
  if (points.size() > 0 &&
      static_cast<double>(outside) > 0.05 * static_cast<double>(points.size())) {
    throw FormatError(str(path.string(), ": ", outside, " of ", points.size(),
                          " points have a reflectance outside [0, 1], expected KITTI 16-byte "
                          "records (x, y, z, reflectance in [0, 1]); a nuScenes .pcd.bin "
                          "(20-byte records) reads like this: use --cloud-format nuscenes"));
  }
}
}  // namespace

CloudFormat parse_cloud_format(const std::string& name) {
  if (name == "auto") return CloudFormat::kAuto;
  if (name == "kitti") return CloudFormat::kKitti;
  if (name == "nuscenes") return CloudFormat::kNuscenes;
  if (name == "pcd") return CloudFormat::kPcd;
  if (name == "ply") return CloudFormat::kPly;
  throw ConfigError(str("--cloud-format ", name, ": expected auto, kitti, nuscenes, pcd or ply"));
}

std::string to_string(CloudFormat format) {
  switch (format) {
    case CloudFormat::kKitti:
      return "kitti";
    case CloudFormat::kNuscenes:
      return "nuscenes";
    case CloudFormat::kPcd:
      return "pcd";
    case CloudFormat::kPly:
      return "ply";
    case CloudFormat::kAuto:
      break;
  }
  return "auto";
}

CloudFormat resolve_cloud_format(CloudFormat format, const fs::path& path) {
  if (format != CloudFormat::kAuto) return format;
  if (has_nuscenes_suffix(path)) return CloudFormat::kNuscenes;
  const std::string ext = path.extension().string();
  if (ext == ".pcd" || ext == ".PCD") return CloudFormat::kPcd;
  if (ext == ".ply" || ext == ".PLY") return CloudFormat::kPly;
  return CloudFormat::kKitti;
}

PointCloud read_nuscenes_bin(const fs::path& path) {
  const int64_t num_bytes = scan_size(path);
  if (num_bytes % kNuscenesBytes != 0) {
    throw FormatError(str(path.string(), ": ", num_bytes,
                          " bytes is not a multiple of 20 "
                          "(nuScenes x, y, z, intensity, ring as float32)",
                          num_bytes % kBytesPerPoint == 0
                              ? "; it fits KITTI 16-byte records: use --cloud-format kitti"
                              : ""));
  }
  check_scan_points(num_bytes, kNuscenesBytes, path);
  const int64_t n = num_bytes / kNuscenesBytes;
  std::vector<float> raw(static_cast<size_t>(n * kNuscenesFloats));
  read_bytes(path, num_bytes, reinterpret_cast<char*>(raw.data()));
  PointCloud points;
  points.rows.resize(static_cast<size_t>(n * kFloatsPerPoint));
  points.ring.resize(static_cast<size_t>(n));
  float* a = points.data();
  for (int64_t i = 0; i < n; ++i) {
    const float* r = raw.data() + i * kNuscenesFloats;
    for (int k = 0; k < kNuscenesFloats; ++k) {
      if (!std::isfinite(r[k])) {
        static constexpr const char* kFields[] = {"x", "y", "z", "intensity", "ring"};
        throw FormatError(str(path.string(), ": point ", i, " has ", kFields[k], " = ", r[k],
                              ", expected finite values"));
      }
      if (k < 3 && std::fabs(r[k]) > kMaxCoordinateM) {
        throw FormatError(str(path.string(), ": point ", i, " has ", "xyz"[k], " = ", r[k],
                              ", expected coordinates within +-", kMaxCoordinateM,
                              " m (a scan in metres)"));
      }
    }
    if (r[3] < 0.0f || r[3] > 255.0f || r[4] < 0.0f || r[4] > 255.0f || r[4] != std::floor(r[4])) {
      throw FormatError(str(path.string(), ": point ", i, " has intensity ", r[3], " and ring ",
                            r[4],
                            ", expected nuScenes intensity in [0, 255] and an integer "
                            "ring in [0, 255]; a KITTI scan (16-byte records) reads like "
                            "this: use --cloud-format kitti"));
    }
    a[4 * i + 0] = r[0];
    a[4 * i + 1] = r[1];
    a[4 * i + 2] = r[2];
    a[4 * i + 3] = r[3] / 255.0f;
    points.ring[static_cast<size_t>(i)] = static_cast<int32_t>(r[4]);
  }
  return points;
}

PointCloud read_scan(const fs::path& path, CloudFormat format) {
  const CloudFormat resolved = resolve_cloud_format(format, path);
  if (resolved == CloudFormat::kNuscenes) return read_nuscenes_bin(path);
  if (resolved == CloudFormat::kPcd) return read_pcd(path);
  if (resolved == CloudFormat::kPly) return read_ply(path);
  auto points = read_velodyne_bin(path);
  check_kitti_reflectance(points, path);
  return points;
}

void raise_elevation(PointCloud& points, double offset_rad) {
  if (offset_rad == 0.0) return;
  const double c = std::cos(offset_rad), s = std::sin(offset_rad);
  float* p = points.data();
  for (int64_t i = 0; i < points.size(); ++i, p += kFloatsPerPoint) {
    // In the vertical plane through the point: (horizontal distance d, height z) turned by the
    // offset, then d spread back over x and y along the point's azimuth.
    const double x = p[0], y = p[1], z = p[2], d = std::hypot(x, y);
    if (d == 0.0) continue;
    const double d_new = d * c - z * s, z_new = d * s + z * c;
    p[0] = static_cast<float>(x * d_new / d);
    p[1] = static_cast<float>(y * d_new / d);
    p[2] = static_cast<float>(z_new);
  }
}

void write_velodyne_bin(const fs::path& path, const PointCloud& points) {
  const auto num_bytes = static_cast<std::streamsize>(points.rows.size() * sizeof(float));
  core::write_atomic_with(path, [&](const fs::path& tmp) {
    core::FileWriter out(tmp, path);
    out.write(points.data(), static_cast<size_t>(num_bytes));
    out.close();
  });
}

}  // namespace calibformer::io
