// Writers of PCD and PLY files (point_cloud_file.h).
#include <cstring>
#include <iomanip>
#include <sstream>

#include "calibformer/core/file_util.h"
#include "calibformer/io/point_cloud_file.h"

namespace calibformer::io {
namespace fs = std::filesystem;
namespace {

/// The fields written: x y z intensity (float32), ring (uint16), t (float64 seconds).
struct Layout {
  bool ring = false, time = false;
  size_t record() const { return 16 + (ring ? 2 : 0) + (time ? 8 : 0); }
};

Layout layout_of(const PointCloud& c) {
  return {c.ring.size() == static_cast<size_t>(c.size()) && c.size() > 0,
          c.time_s.size() == static_cast<size_t>(c.size()) && c.size() > 0};
}

template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

/// One point's fields, little-endian, in record order.
void put_point(std::string& out, const PointCloud& c, const Layout& l, size_t i) {
  for (int k = 0; k < 4; ++k) put(out, c.rows[4 * i + static_cast<size_t>(k)]);
  if (l.ring) put(out, static_cast<uint16_t>(c.ring[i]));
  if (l.time) put(out, c.time_s[i]);
}

std::string ascii_point(const PointCloud& c, const Layout& l, size_t i) {
  std::ostringstream s;
  s << std::setprecision(9);
  for (int k = 0; k < 4; ++k) s << (k ? " " : "") << c.rows[4 * i + static_cast<size_t>(k)];
  if (l.ring) s << ' ' << c.ring[i];
  if (l.time) s << ' ' << std::setprecision(17) << c.time_s[i];
  s << '\n';
  return s.str();
}

/// Column-major body of binary_compressed: each field's values of every point together.
std::string columns(const PointCloud& c, const Layout& l) {
  std::string out;
  const auto n = static_cast<size_t>(c.size());
  for (int k = 0; k < 4; ++k) {
    for (size_t i = 0; i < n; ++i) put(out, c.rows[4 * i + static_cast<size_t>(k)]);
  }
  if (l.ring)
    for (size_t i = 0; i < n; ++i) put(out, static_cast<uint16_t>(c.ring[i]));
  if (l.time)
    for (size_t i = 0; i < n; ++i) put(out, c.time_s[i]);
  return out;
}

std::string pcd_header(const PointCloud& c, const Layout& l, const char* data) {
  std::ostringstream h;
  h << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity"
    << (l.ring ? " ring" : "") << (l.time ? " t" : "") << "\nSIZE 4 4 4 4" << (l.ring ? " 2" : "")
    << (l.time ? " 8" : "") << "\nTYPE F F F F" << (l.ring ? " U" : "") << (l.time ? " F" : "")
    << "\nCOUNT 1 1 1 1" << (l.ring ? " 1" : "") << (l.time ? " 1" : "") << "\nWIDTH " << c.size()
    << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << c.size() << "\nDATA " << data << "\n";
  return h.str();
}

void write_string(const fs::path& path, const std::string& data) {
  core::write_atomic_with(path, [&](const fs::path& tmp) {
    core::FileWriter out(tmp, path);
    out.write(data.data(), data.size());
    out.close();
  });
}

}  // namespace

void write_pcd(const fs::path& path, const PointCloud& cloud, PcdEncoding encoding) {
  const Layout l = layout_of(cloud);
  const auto n = static_cast<size_t>(cloud.size());
  std::string out;
  if (encoding == PcdEncoding::kAscii) {
    out = pcd_header(cloud, l, "ascii");
    for (size_t i = 0; i < n; ++i) out += ascii_point(cloud, l, i);
  } else if (encoding == PcdEncoding::kBinary) {
    out = pcd_header(cloud, l, "binary");
    for (size_t i = 0; i < n; ++i) put_point(out, cloud, l, i);
  } else {
    out = pcd_header(cloud, l, "binary_compressed");
    const std::string raw = columns(cloud, l);
    const std::string packed = lzf_compress(raw);
    put(out, static_cast<uint32_t>(packed.size()));
    put(out, static_cast<uint32_t>(raw.size()));
    out += packed;
  }
  write_string(path, out);
}

void write_ply(const fs::path& path, const PointCloud& cloud, bool binary) {
  const Layout l = layout_of(cloud);
  const auto n = static_cast<size_t>(cloud.size());
  std::ostringstream h;
  h << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\nelement vertex " << n
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
    << (l.ring ? "property ushort ring\n" : "") << (l.time ? "property double t\n" : "")
    << "end_header\n";
  std::string out = h.str();
  for (size_t i = 0; i < n; ++i) {
    if (binary) {
      put_point(out, cloud, l, i);
    } else {
      out += ascii_point(cloud, l, i);
    }
  }
  write_string(path, out);
}

}  // namespace calibformer::io
