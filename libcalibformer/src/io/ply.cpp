// PLY files: the vertex element of an ascii or binary_little_endian body (point_cloud_file.h).
#include <sstream>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/io/point_cloud_file.h"

#include "cloud_fields_impl.h"

namespace calibformer::io {
namespace fs = std::filesystem;
using detail::FieldSpec;

namespace {

/// A property: a scalar (FieldSpec) or a list (count type, then item type).
struct Property {
  FieldSpec scalar;
  bool list = false;
  FieldSpec count;  ///< of a list
};

struct Element {
  std::string name;
  int64_t count = 0;
  std::vector<Property> properties;
};

struct PlyHeader {
  bool binary = false;
  std::vector<Element> elements;
  size_t body = 0;
};

/// (type, size) of a PLY type name; type 0 when unknown.
std::pair<char, int> ply_type(const std::string& name) {
  static const std::pair<const char*, std::pair<char, int>> kTypes[] = {
      {"char", {'I', 1}},  {"int8", {'I', 1}},    {"uchar", {'U', 1}},  {"uint8", {'U', 1}},
      {"short", {'I', 2}}, {"int16", {'I', 2}},   {"ushort", {'U', 2}}, {"uint16", {'U', 2}},
      {"int", {'I', 4}},   {"int32", {'I', 4}},   {"uint", {'U', 4}},   {"uint32", {'U', 4}},
      {"float", {'F', 4}}, {"float32", {'F', 4}}, {"double", {'F', 8}}, {"float64", {'F', 8}}};
  for (const auto& [n, t] : kTypes) {
    if (name == n) return t;
  }
  return {0, 0};
}

FieldSpec spec_of(const std::string& type, const std::string& name, const std::string& where) {
  const auto [t, size] = ply_type(type);
  if (t == 0) {
    throw FormatError(str(where, ": property type '", type,
                          "', expected char, uchar, short, "
                          "ushort, int, uint, float or double (or their sized names)"));
  }
  return {name, t, size, 1, 0};
}

/// Adds one header line to h; true at end_header.
bool header_line(PlyHeader& h, const std::vector<std::string>& w, const std::string& where) {
  if (w[0] == "comment" || w[0] == "obj_info") return false;
  if (w[0] == "format" && w.size() == 3) {
    if (w[1] != "ascii" && w[1] != "binary_little_endian") {
      throw FormatError(str(where, ": format ", w[1], ", expected ascii or binary_little_endian"));
    }
    h.binary = w[1] == "binary_little_endian";
  } else if (w[0] == "element" && w.size() == 3) {
    long long n = -1;
    try {
      n = std::stoll(w[2]);
    } catch (const std::exception&) {
      n = -1;
    }
    if (n < 0 || n > kMaxScanPoints) {
      throw FormatError(
          str(where, ": element ", w[1], " count '", w[2], "', expected 0 to ", kMaxScanPoints));
    }
    h.elements.push_back({w[1], n, {}});
  } else if (w[0] == "property" && !h.elements.empty()) {
    Property p;
    if (w.size() == 5 && w[1] == "list") {
      p.list = true;
      p.count = spec_of(w[2], w[4], where);
      p.scalar = spec_of(w[3], w[4], where);
    } else if (w.size() == 3) {
      p.scalar = spec_of(w[1], w[2], where);
    } else {
      throw FormatError(str(where, ": malformed property line"));
    }
    h.elements.back().properties.push_back(p);
  } else if (w[0] == "end_header") {
    return true;
  } else {
    throw FormatError(str(where, ": unexpected header line '", w[0], "'"));
  }
  return false;
}

PlyHeader parse_ply_header(const std::string& file, const fs::path& path) {
  if (file.compare(0, 4, "ply\n") != 0 && file.compare(0, 5, "ply\r\n") != 0) {
    throw FormatError(str(path.string(), ": does not start with 'ply', expected a PLY file"));
  }
  PlyHeader h;
  size_t pos = file.find('\n') + 1;
  for (int line = 2; pos < file.size(); ++line) {
    const size_t end = std::min(file.find('\n', pos), file.size());
    const auto w = detail::words(file.substr(pos, end - pos));
    pos = end + 1;
    if (w.empty()) continue;
    if (header_line(h, w, str(path.string(), ":", line))) {
      h.body = std::min(pos, file.size());
      return h;
    }
  }
  throw FormatError(str(path.string(), ": no end_header line"));
}

/// Reads a binary body element by element; the vertex element's scalars are handed to builder.
class BinaryReader {
 public:
  BinaryReader(const std::string& file, size_t pos, const fs::path& path)
      : file_(file), pos_(pos), path_(path) {}
  double value(const FieldSpec& s, const std::string& element, int64_t row) {
    if (pos_ + static_cast<size_t>(s.size) > file_.size()) {
      throw FormatError(str(path_.string(), ": the body ends in ", element, " ", row,
                            ": truncated, or the header's counts are wrong"));
    }
    const double v = detail::read_value(file_.data() + pos_, s.type, s.size);
    pos_ += static_cast<size_t>(s.size);
    return v;
  }
  /// The values of one row; lists are read and dropped.
  void row(const Element& e, int64_t r, std::vector<double>* scalars) {
    scalars->clear();
    for (const Property& p : e.properties) {
      if (!p.list) {
        scalars->push_back(value(p.scalar, e.name, r));
        continue;
      }
      const double n = value(p.count, e.name, r);
      if (!(n >= 0 && n <= 1e6)) throw FormatError(str(path_.string(), ": list of ", n, " items"));
      for (int64_t k = 0; k < static_cast<int64_t>(n); ++k) value(p.scalar, e.name, r);
      scalars->push_back(0.0);
    }
  }
  bool at_end() const { return pos_ >= file_.size(); }

 private:
  const std::string& file_;
  size_t pos_;
  const fs::path& path_;
};

/// Reads an ascii body's rows: one line each, lists as their count then items.
class AsciiReader {
 public:
  AsciiReader(const std::string& file, size_t pos, const fs::path& path)
      : in_(file.substr(pos)), path_(path) {}
  void row(const Element& e, int64_t r, std::vector<double>* scalars) {
    std::string line;
    do {
      if (!std::getline(in_, line)) {
        throw FormatError(str(path_.string(), ": the body ends before ", e.name, " ", r, " of ",
                              e.count, ": truncated, or the header's counts are wrong"));
      }
    } while (detail::words(line).empty());
    std::istringstream row(line);
    scalars->clear();
    for (const Property& p : e.properties) {
      double v = 0.0;
      if (!(row >> v)) throw bad(e, r);
      if (!p.list) {
        scalars->push_back(v);
        continue;
      }
      for (int64_t k = 0; k < static_cast<int64_t>(v); ++k) {
        double item = 0.0;
        if (!(row >> item)) throw bad(e, r);
      }
      scalars->push_back(0.0);
    }
    std::string extra;
    if (row >> extra) throw bad(e, r);
  }
  bool at_end() {
    std::string line;
    while (std::getline(in_, line)) {
      if (!detail::words(line).empty()) return false;
    }
    return true;
  }

 private:
  FormatError bad(const Element& e, int64_t r) const {
    return FormatError(
        str(path_.string(), ": ", e.name, " ", r, " does not hold the values its properties name"));
  }
  std::istringstream in_;
  const fs::path& path_;
};

template <typename Reader>
PointCloud read_body(Reader& reader, const PlyHeader& h, const fs::path& path) {
  const Element* vertex = nullptr;
  for (const auto& e : h.elements) {
    if (e.name == "vertex") vertex = &e;
  }
  if (vertex == nullptr) throw FormatError(str(path.string(), ": no 'element vertex'"));
  std::vector<FieldSpec> fields;
  for (const auto& p : vertex->properties) fields.push_back(p.scalar);
  const detail::FieldChoice choice = detail::choose_fields(fields, path);
  detail::CloudBuilder builder(path, choice, fields, vertex->count);
  std::vector<double> values;
  for (const auto& e : h.elements) {
    for (int64_t r = 0; r < e.count; ++r) {
      reader.row(e, r, &values);
      if (&e == vertex) builder.add(r, [&](int f) { return values[static_cast<size_t>(f)]; });
    }
    if (&e == vertex) break;  // later elements (faces) are not needed
  }
  if (vertex == &h.elements.back() && !reader.at_end()) {
    throw FormatError(str(path.string(), ": data after the ", vertex->count,
                          " vertices the header names: the header's counts are wrong"));
  }
  return builder.finish();
}

}  // namespace

PointCloud read_ply(const fs::path& path) {
  const std::string file = detail::read_cloud_file(path);
  const PlyHeader h = parse_ply_header(file, path);
  if (h.binary) {
    BinaryReader reader(file, h.body, path);
    return read_body(reader, h, path);
  }
  AsciiReader reader(file, h.body, path);
  return read_body(reader, h, path);
}

}  // namespace calibformer::io
