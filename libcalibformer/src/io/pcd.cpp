// PCD files (PCL's point cloud data format, v0.5-0.7): header, then an ascii, binary or
// binary_compressed body (point_cloud_file.h).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"
#include "calibformer/io/point_cloud_file.h"

#include "cloud_fields_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;
using detail::FieldSpec;

namespace {

struct PcdHeader {
  std::vector<FieldSpec> fields;
  size_t record_bytes = 0;
  int64_t points = -1;
  PcdEncoding encoding = PcdEncoding::kAscii;
  size_t body = 0;  ///< offset of the body in the file
};

int64_t parse_count(const std::string& text, const std::string& what) {
  size_t used = 0;
  long long v = -1;
  try {
    v = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || v < 0) {
    throw FormatError(str(what, " = '", text, "', expected a non-negative integer"));
  }
  return v;
}

/// The per-field values of `key` (SIZE, TYPE, COUNT), one per field.
void set_field_values(PcdHeader& h,
                      const std::string& key,
                      const std::vector<std::string>& w,
                      const std::string& where) {
  if (w.size() - 1 != h.fields.size()) {
    throw FormatError(str(where, ": ", key, " has ", w.size() - 1, " values for ", h.fields.size(),
                          " FIELDS, expected one per field"));
  }
  for (size_t f = 0; f < h.fields.size(); ++f) {
    const std::string& v = w[f + 1];
    if (key == "TYPE") {
      if (v.size() != 1 || std::string("FUI").find(v[0]) == std::string::npos) {
        throw FormatError(
            str(where, ": TYPE of ", h.fields[f].name, " is '", v, "', expected F, U or I"));
      }
      h.fields[f].type = v[0];
    } else {
      const int64_t n = parse_count(v, str(where, ": ", key, " of ", h.fields[f].name));
      if (n < 1 || n > 4096) {
        throw FormatError(
            str(where, ": ", key, " of ", h.fields[f].name, " = ", n, ", expected 1 to 4096"));
      }
      (key == "SIZE" ? h.fields[f].size : h.fields[f].count) = static_cast<int>(n);
    }
  }
}

PcdEncoding encoding_of(const std::string& name, const std::string& where) {
  if (name == "ascii") return PcdEncoding::kAscii;
  if (name == "binary") return PcdEncoding::kBinary;
  if (name == "binary_compressed") return PcdEncoding::kBinaryCompressed;
  throw FormatError(str(where, ": DATA ", name, ", expected ascii, binary or binary_compressed"));
}

/// Checks the field types and sets the offsets and record size.
void finish_fields(PcdHeader& h, const fs::path& path) {
  if (h.fields.empty()) throw FormatError(str(path.string(), ": no FIELDS line before DATA"));
  size_t offset = 0;
  for (auto& f : h.fields) {
    if (!detail::valid_type(f.type, f.size)) {
      throw FormatError(str(path.string(), ": field ", f.name, " has TYPE ", f.type, " and SIZE ",
                            f.size, ", expected F 4/8 or U/I 1/2/4/8"));
    }
    f.offset = offset;
    offset += static_cast<size_t>(f.size) * static_cast<size_t>(f.count);
  }
  constexpr size_t kMaxRecordBytes = size_t{1} << 16;
  if (offset > kMaxRecordBytes) {
    throw FormatError(str(path.string(), ": ", offset, " bytes a point (SIZE x COUNT over ",
                          h.fields.size(), " FIELDS), expected at most ", kMaxRecordBytes));
  }
  h.record_bytes = offset;
}

/// Reads one header line's key into h; true at DATA.
bool header_line(PcdHeader& h,
                 const std::vector<std::string>& w,
                 int64_t* width,
                 int64_t* height,
                 const std::string& where) {
  const std::string& key = w[0];
  if (key == "FIELDS") {
    h.fields.clear();
    for (size_t k = 1; k < w.size(); ++k) h.fields.push_back({w[k], 'F', 4, 1, 0});
  } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
    set_field_values(h, key, w, where);
  } else if (key == "WIDTH" && w.size() == 2) {
    *width = parse_count(w[1], where + ": WIDTH");
  } else if (key == "HEIGHT" && w.size() == 2) {
    *height = parse_count(w[1], where + ": HEIGHT");
  } else if (key == "POINTS" && w.size() == 2) {
    h.points = parse_count(w[1], where + ": POINTS");
  } else if (key == "DATA" && w.size() == 2) {
    h.encoding = encoding_of(w[1], where);
    return true;
  } else if (key != "VERSION" && key != "VIEWPOINT") {
    throw FormatError(str(where, ": unknown header line '", key,
                          "', expected VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, "
                          "VIEWPOINT, POINTS or DATA"));
  }
  return false;
}

PcdHeader parse_pcd_header(const std::string& file, const fs::path& path) {
  PcdHeader h;
  int64_t width = -1, height = 1;
  size_t pos = 0;
  for (int line = 1; pos < file.size(); ++line) {
    const size_t end = std::min(file.find('\n', pos), file.size());
    const std::string text = file.substr(pos, end - pos);
    pos = end + 1;
    const auto w = detail::words(text);
    if (w.empty() || w[0][0] == '#') continue;
    if (header_line(h, w, &width, &height, str(path.string(), ":", line))) {
      h.body = std::min(pos, file.size());
      finish_fields(h, path);
      for (const int64_t v : {width, height, h.points}) {
        if (v > kMaxScanPoints) {
          throw FormatError(str(path.string(), ": WIDTH ", width, ", HEIGHT ", height, ", POINTS ",
                                h.points, ": expected at most ", kMaxScanPoints,
                                " points in one scan"));
        }
      }
      if (h.points < 0) h.points = width * height;
      if (width >= 0 && width * height != h.points) {
        throw FormatError(str(path.string(), ": WIDTH x HEIGHT = ", width, " x ", height,
                              " but POINTS ", h.points, ", expected them to agree"));
      }
      if (h.points > kMaxScanPoints) {
        throw FormatError(str(path.string(), ": POINTS ", h.points, ", expected at most ",
                              kMaxScanPoints, " in one scan"));
      }
      return h;
    }
  }
  throw FormatError(str(path.string(),
                        ": no DATA line, expected a PCD header ending in "
                        "'DATA ascii|binary|binary_compressed'"));
}

PointCloud read_ascii(const std::string& file, const PcdHeader& h, const fs::path& path) {
  const detail::FieldChoice choice = detail::choose_fields(h.fields, path);
  std::vector<size_t> first_token;  // of each field
  size_t tokens = 0;
  for (const auto& f : h.fields) {
    first_token.push_back(tokens);
    tokens += static_cast<size_t>(f.count);
  }
  detail::CloudBuilder builder(path, choice, h.fields, h.points);
  std::istringstream in(file.substr(h.body));
  std::string line;
  std::vector<double> v(tokens);
  int64_t point = 0;
  while (point < h.points && std::getline(in, line)) {
    std::istringstream row(line);
    size_t k = 0;
    std::string token;
    for (; k < tokens && row >> token; ++k) {
      char* end = nullptr;
      v[k] = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        throw FormatError(str(path.string(), ": point ", point, ": '", token, "' is not a number"));
      }
    }
    if (k == 0 && !(row >> token)) continue;  // a blank line
    if (k != tokens || row >> token) {
      throw FormatError(str(path.string(), ": point ", point, " has ",
                            k == tokens ? "more" : str(k), " values, expected ", tokens,
                            " (FIELDS x COUNT)"));
    }
    builder.add(point, [&](int f) { return v[first_token[static_cast<size_t>(f)]]; });
    ++point;
  }
  if (point != h.points) {
    throw FormatError(str(path.string(), ": ", point, " of POINTS ", h.points,
                          " points in the ascii body: truncated"));
  }
  return builder.finish();
}

/// Binary bodies: `at(point, field)` is the byte offset of the field's first value.
template <typename At>
PointCloud read_records(const std::string& body, const PcdHeader& h, const fs::path& path, At at) {
  const detail::FieldChoice choice = detail::choose_fields(h.fields, path);
  detail::CloudBuilder builder(path, choice, h.fields, h.points);
  for (int64_t i = 0; i < h.points; ++i) {
    builder.add(i, [&](int f) {
      const FieldSpec& s = h.fields[static_cast<size_t>(f)];
      return detail::read_value(body.data() + at(i, s), s.type, s.size);
    });
  }
  return builder.finish();
}

PointCloud read_binary(const std::string& file, const PcdHeader& h, const fs::path& path) {
  const uint64_t needed = static_cast<uint64_t>(h.points) * h.record_bytes;
  if (file.size() - h.body < needed) {
    throw FormatError(str(path.string(), ": binary body of ", file.size() - h.body, " bytes, ",
                          "expected ", needed, " (POINTS ", h.points, " x ", h.record_bytes,
                          " bytes): truncated"));
  }
  const std::string body = file.substr(h.body, needed);
  return read_records(body, h, path, [&](int64_t i, const FieldSpec& s) {
    return static_cast<size_t>(i) * h.record_bytes + s.offset;
  });
}

PointCloud read_compressed(const std::string& file, const PcdHeader& h, const fs::path& path) {
  if (file.size() - h.body < 8) {
    throw FormatError(str(path.string(), ": binary_compressed body of ", file.size() - h.body,
                          " bytes, expected at least the 8 bytes of its two sizes: truncated"));
  }
  uint32_t sizes[2];
  std::memcpy(sizes, file.data() + h.body, 8);
  const uint64_t needed = static_cast<uint64_t>(h.points) * h.record_bytes;
  if (sizes[1] != needed) {
    throw FormatError(str(path.string(), ": binary_compressed body decodes to ", sizes[1],
                          " bytes, expected ", needed, " (POINTS ", h.points, " x ", h.record_bytes,
                          " bytes)"));
  }
  if (file.size() - h.body - 8 < sizes[0]) {
    throw FormatError(str(path.string(), ": binary_compressed body holds ",
                          file.size() - h.body - 8, " of its ", sizes[0],
                          " compressed bytes: truncated"));
  }
  const std::string body =
      lzf_decompress(file.substr(h.body + 8, sizes[0]), sizes[1], path.string());
  // Column by column: each field's values of every point together.
  return read_records(body, h, path, [&](int64_t i, const FieldSpec& s) {
    return static_cast<size_t>(h.points) * s.offset +
           static_cast<size_t>(i) * static_cast<size_t>(s.size * s.count);
  });
}

}  // namespace

PcdEncoding parse_pcd_encoding(const std::string& name) {
  if (name == "ascii") return PcdEncoding::kAscii;
  if (name == "binary") return PcdEncoding::kBinary;
  if (name == "binary_compressed") return PcdEncoding::kBinaryCompressed;
  throw ConfigError(str("PCD encoding ", name, ": expected ascii, binary or binary_compressed"));
}

PointCloud read_pcd(const fs::path& path) {
  const std::string file = detail::read_cloud_file(path);
  const PcdHeader h = parse_pcd_header(file, path);
  switch (h.encoding) {
    case PcdEncoding::kAscii:
      return read_ascii(file, h, path);
    case PcdEncoding::kBinary:
      return read_binary(file, h, path);
    case PcdEncoding::kBinaryCompressed:
      return read_compressed(file, h, path);
  }
  return {};
}

}  // namespace calibformer::io
