#include "calibformer/data/velodyne_io.h"

#include <cmath>
#include <fstream>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"

namespace calibformer::data {
namespace fs = std::filesystem;

// KITTI scans are little-endian float32; we read them by memcpy.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "velodyne_io assumes a little-endian host");

namespace {
constexpr int64_t kFloatsPerPoint = 4;
constexpr int64_t kBytesPerPoint = kFloatsPerPoint * static_cast<int64_t>(sizeof(float));

/// @throws FormatError naming the first point with a NaN or Inf value.
void check_finite(const torch::Tensor& points, const fs::path& path) {
  const float* v = points.data_ptr<float>();
  const int64_t n = points.numel();
  for (int64_t i = 0; i < n; ++i) {
    if (std::isfinite(v[i])) continue;
    static constexpr const char* kFields[] = {"x", "y", "z", "reflectance"};
    throw FormatError(c10::str(path.string(), ": point ", i / kFloatsPerPoint, " has ",
                               kFields[i % kFloatsPerPoint], " = ", v[i],
                               ", expected finite x, y, z, reflectance"));
  }
}
}  // namespace

torch::Tensor read_velodyne_bin(const fs::path& path) {
  if (!fs::is_regular_file(path)) {
    throw IoError(c10::str("cannot open velodyne scan '", path.string(), "': no such file"));
  }
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(c10::str("cannot open velodyne scan '", path.string(), "'"));
  const auto num_bytes = static_cast<int64_t>(in.tellg());
  if (num_bytes < 0) throw IoError(c10::str("cannot read velodyne scan '", path.string(), "'"));
  if (num_bytes % kBytesPerPoint != 0) {
    throw FormatError(c10::str(path.string(), ": ", num_bytes,
                               " bytes is not a multiple of 16 (x, y, z, r as float32)"));
  }
  auto points = torch::empty({num_bytes / kBytesPerPoint, kFloatsPerPoint}, torch::kFloat32);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(points.data_ptr<float>()), num_bytes);
  if (!in) throw IoError(c10::str(path.string(), ": short read"));
  check_finite(points, path);
  return points;
}

void write_velodyne_bin(const fs::path& path, const torch::Tensor& points) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == kFloatsPerPoint &&
                  points.scalar_type() == torch::kFloat32,
              "write_velodyne_bin: expected [N, 4] float32 points, got ", points.sizes(), " ",
              points.scalar_type());
  const torch::Tensor data = points.cpu().contiguous();
  const auto num_bytes = static_cast<std::streamsize>(data.numel() * sizeof(float));
  core::write_atomic_with(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw IoError(c10::str("cannot write velodyne scan '", tmp.string(), "'"));
    out.write(reinterpret_cast<const char*>(data.data_ptr<float>()), num_bytes);
    out.flush();
    if (!out) throw IoError(c10::str("short write to '", tmp.string(), "'"));
  });
}

}  // namespace calibformer::data
