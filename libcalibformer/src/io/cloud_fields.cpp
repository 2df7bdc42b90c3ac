#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/point_cloud_file.h"

#include "cloud_fields_impl.h"

namespace calibformer::io {
namespace detail {
namespace fs = std::filesystem;
namespace {

/// The index of the first field named one of `names` (in that priority), or -1.
int find_field(const std::vector<FieldSpec>& fields, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    for (size_t f = 0; f < fields.size(); ++f) {
      if (fields[f].name == name) return static_cast<int>(f);
    }
  }
  return -1;
}

std::string field_list(const std::vector<FieldSpec>& fields) {
  std::string out;
  for (const auto& f : fields) out += (out.empty() ? "" : " ") + f.name;
  return out.empty() ? "none" : out;
}

/// Seconds per unit of a time field whose values span `span`: the unit that makes it 5 ms to
/// 0.5 s; 0 when none does.
double time_unit(double span) {
  for (const double unit : {1.0, 1e-3, 1e-6, 1e-9}) {
    const double s = span * unit;
    if (s >= 0.005 && s <= 0.5) return unit;
  }
  return 0.0;
}

/// The divisor that brings reflectance values into [0, 1] (point_cloud_file.h).
double reflectance_scale(double largest) {
  if (largest <= 1.0) return 1.0;
  if (largest <= 255.0) return 255.0;
  if (largest <= 65535.0) return 65535.0;
  return largest;
}

}  // namespace

std::string read_cloud_file(const fs::path& path) {
  constexpr uint64_t kMaxBytes = uint64_t{64} << 22;
  core::require_regular_file(path, "open point cloud");
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) throw IoError(str("cannot read point cloud '", path.string(), "': ", ec.message()));
  if (size > kMaxBytes) {
    throw FormatError(
        str(path.string(), ": ", size, " bytes, expected at most ", kMaxBytes, " for one scan"));
  }
  std::ifstream in(path, std::ios::binary);
  std::string data(size, '\0');
  if (!in.read(data.data(), static_cast<std::streamsize>(size))) {
    throw IoError(str("cannot read point cloud '", path.string(), "': short read"));
  }
  return data;
}

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool valid_type(char type, int size) {
  if (type == 'F') return size == 4 || size == 8;
  if (type == 'U' || type == 'I') return size == 1 || size == 2 || size == 4 || size == 8;
  return false;
}

FieldChoice choose_fields(const std::vector<FieldSpec>& fields, const fs::path& path) {
  FieldChoice c;
  c.x = find_field(fields, {"x"});
  c.y = find_field(fields, {"y"});
  c.z = find_field(fields, {"z"});
  if (c.x < 0 || c.y < 0 || c.z < 0) {
    throw FormatError(str(path.string(), ": fields ", field_list(fields),
                          ", expected x, y and z (a point cloud in metres)"));
  }
  for (const int f : {c.x, c.y, c.z}) {
    if (fields[static_cast<size_t>(f)].count != 1) {
      throw FormatError(str(path.string(), ": field ", fields[static_cast<size_t>(f)].name,
                            " has count ", fields[static_cast<size_t>(f)].count, ", expected 1"));
    }
  }
  c.intensity = find_field(fields, {"intensity", "reflectivity", "i"});
  c.ring = find_field(fields, {"ring"});
  c.time = find_field(fields, {"t", "time", "timestamp", "offset_time"});
  return c;
}

CloudBuilder::CloudBuilder(const fs::path& path,
                           const FieldChoice& choice,
                           const std::vector<FieldSpec>& fields,
                           int64_t expected_points)
    : path_(path), choice_(choice), fields_(fields) {
  const auto n = static_cast<size_t>(std::clamp<int64_t>(expected_points, 0, kMaxScanPoints));
  rows_.reserve(4 * n);
  intensity_.reserve(n);
}

void CloudBuilder::push(
    int64_t index, const double xyz[3], double intensity, double ring, double time) {
  if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) return;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(xyz[k]) > kMaxCoordinateM) {
      throw FormatError(str(path_.string(), ": point ", index, " has ", "xyz"[k], " = ", xyz[k],
                            ", expected coordinates within +-", kMaxCoordinateM,
                            " m (a scan in metres)"));
    }
  }
  const auto bad = [&](int field, double value, const char* expected) {
    throw FormatError(str(path_.string(), ": point ", index, " has ", field_name(field), " = ",
                          value, ", expected ", expected));
  };
  if (choice_.intensity >= 0 && !(std::isfinite(intensity) && intensity >= 0.0)) {
    bad(choice_.intensity, intensity, "a finite reflectance >= 0");
  }
  if (choice_.ring >= 0 && !(ring >= 0.0 && ring <= 65535.0 && ring == std::floor(ring))) {
    bad(choice_.ring, ring, "an integer ring in [0, 65535]");
  }
  if (choice_.time >= 0 && !std::isfinite(time)) bad(choice_.time, time, "a finite time");
  rows_.insert(rows_.end(), {static_cast<float>(xyz[0]), static_cast<float>(xyz[1]),
                             static_cast<float>(xyz[2]), 0.0F});
  intensity_.push_back(intensity);
  if (choice_.ring >= 0) ring_.push_back(static_cast<int32_t>(ring));
  if (choice_.time >= 0) time_.push_back(time);
}

PointCloud CloudBuilder::finish() {
  PointCloud cloud;
  const size_t n = intensity_.size();
  const double largest = n == 0 ? 0.0 : *std::max_element(intensity_.begin(), intensity_.end());
  const double scale = reflectance_scale(largest);
  for (size_t i = 0; i < n; ++i) rows_[4 * i + 3] = static_cast<float>(intensity_[i] / scale);
  cloud.rows = std::move(rows_);
  cloud.ring = std::move(ring_);
  if (!time_.empty()) {
    const auto [lo, hi] = std::minmax_element(time_.begin(), time_.end());
    const double span = *hi - *lo;
    if (span > 0.0) {
      const double unit = time_unit(span);
      if (unit == 0.0) {
        throw FormatError(str(path_.string(), ": field ", field_name(choice_.time), " spans ", span,
                              " in its own unit, expected a sweep of 5 ms to "
                              "0.5 s in seconds, milliseconds, microseconds or nanoseconds"));
      }
      cloud.time_s.resize(n);
      for (size_t i = 0; i < n; ++i) cloud.time_s[i] = (time_[i] - *lo) * unit;
    }
  }
  return cloud;
}

}  // namespace detail

std::string lzf_compress(const std::string& in) {
  constexpr int kHashBits = 14;
  constexpr size_t kMaxOffset = 8192, kMaxLiteral = 32, kMaxMatch = 264;
  std::vector<int64_t> table(size_t{1} << kHashBits, -1);
  std::string out;
  const size_t n = in.size();
  size_t literal_start = 0, i = 0;
  const auto flush = [&](size_t end) {
    while (literal_start < end) {
      const size_t run = std::min(kMaxLiteral, end - literal_start);
      out.push_back(static_cast<char>(run - 1));
      out.append(in, literal_start, run);
      literal_start += run;
    }
  };
  const auto byte = [&](size_t k) {
    return static_cast<uint32_t>(static_cast<unsigned char>(in[k]));
  };
  while (i + 2 < n) {
    const uint32_t key = (byte(i) << 16) | (byte(i + 1) << 8) | byte(i + 2);
    const size_t h = (key * 2654435761U) >> (32 - kHashBits);
    const int64_t ref = table[h];
    table[h] = static_cast<int64_t>(i);
    if (ref >= 0 && i - static_cast<size_t>(ref) - 1 < kMaxOffset &&
        in.compare(static_cast<size_t>(ref), 3, in, i, 3) == 0) {
      size_t len = 3;
      const size_t limit = std::min(kMaxMatch, n - i);
      while (len < limit && in[static_cast<size_t>(ref) + len] == in[i + len]) ++len;
      flush(i);
      const size_t offset = i - static_cast<size_t>(ref) - 1, l = len - 2;
      out.push_back(static_cast<char>((std::min<size_t>(l, 7) << 5) | (offset >> 8)));
      if (l >= 7) out.push_back(static_cast<char>(l - 7));
      out.push_back(static_cast<char>(offset & 0xff));
      i += len;
      literal_start = i;
      continue;
    }
    ++i;
  }
  flush(n);
  return out;
}

std::string lzf_decompress(const std::string& in, size_t size, const std::string& what) {
  std::string out;
  out.reserve(size);
  size_t ip = 0;
  const auto fail = [&](const char* why) {
    throw FormatError(str(what, ": LZF data ", why, " at byte ", ip, " of ", in.size(), " (",
                          out.size(), " of ", size, " bytes decoded)"));
  };
  while (ip < in.size()) {
    const auto ctrl = static_cast<unsigned char>(in[ip++]);
    if (ctrl < 32) {
      const size_t len = ctrl + 1U;
      if (ip + len > in.size()) fail("end inside a literal run");
      if (out.size() + len > size) fail("decode beyond the stated size");
      out.append(in, ip, len);
      ip += len;
      continue;
    }
    size_t len = ctrl >> 5;
    if (len == 7) {
      if (ip >= in.size()) fail("end inside a back reference");
      len += static_cast<unsigned char>(in[ip++]);
    }
    if (ip >= in.size()) fail("end inside a back reference");
    const size_t offset = ((ctrl & 0x1fU) << 8) + static_cast<unsigned char>(in[ip++]) + 1;
    len += 2;
    if (offset > out.size()) fail("refer before the start");
    if (out.size() + len > size) fail("decode beyond the stated size");
    const size_t from = out.size() - offset;
    for (size_t k = 0; k < len; ++k) out.push_back(out[from + k]);
  }
  if (out.size() != size) fail("end early");
  return out;
}

}  // namespace calibformer::io
