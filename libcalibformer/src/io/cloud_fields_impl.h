#pragma once
// The fields of PCD and PLY records, and the PointCloud they make (point_cloud_file.h).
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "calibformer/io/velodyne_io.h"

namespace calibformer::io::detail {

/// One field of a record: its name, type ('F' float, 'U' unsigned, 'I' signed), size in bytes,
/// count of values and byte offset in the record.
struct FieldSpec {
  std::string name;
  char type = 'F';
  int size = 4;
  int count = 1;
  size_t offset = 0;
};

/// The fields a PointCloud takes (-1: absent).
struct FieldChoice {
  int x = -1, y = -1, z = -1, intensity = -1, ring = -1, time = -1;
};

/// The whole file (at most 256 MiB: kMaxScanPoints points of 64-byte records).
/// @throws IoError; FormatError when larger.
std::string read_cloud_file(const std::filesystem::path& path);

/// The whitespace-separated words of a header line.
std::vector<std::string> words(const std::string& line);

/// Whether (type, size) is a numeric type of PCD/PLY.
bool valid_type(char type, int size);

/// x, y and z are required (count 1); the others are taken by the priority of
/// point_cloud_file.h. @throws FormatError naming the file and the fields it found.
FieldChoice choose_fields(const std::vector<FieldSpec>& fields, const std::filesystem::path& path);

/// A little-endian value of (type, size) at p.
inline double read_value(const char* p, char type, int size) {
  switch (type) {
    case 'F': {
      if (size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    case 'U': {
      uint64_t v = 0;
      std::memcpy(&v, p, static_cast<size_t>(size));
      return static_cast<double>(v);
    }
    default: {
      int64_t v = 0;
      std::memcpy(&v, p, static_cast<size_t>(size));
      const int shift = 64 - 8 * size;  // sign-extend
      return static_cast<double>(shift > 0 ? (v << shift) >> shift : v);
    }
  }
}

/// Collects the chosen values point by point and makes the PointCloud (the checks, scales and
/// units of point_cloud_file.h).
class CloudBuilder {
 public:
  CloudBuilder(const std::filesystem::path& path,
               const FieldChoice& choice,
               const std::vector<FieldSpec>& fields,
               int64_t expected_points);
  /// The point whose chosen values `value(field index)` gives.
  template <typename Value>
  void add(int64_t index, Value value) {
    const double xyz[3] = {value(choice_.x), value(choice_.y), value(choice_.z)};
    const double intensity = choice_.intensity >= 0 ? value(choice_.intensity) : 0.0;
    const double ring = choice_.ring >= 0 ? value(choice_.ring) : 0.0;
    const double time = choice_.time >= 0 ? value(choice_.time) : 0.0;
    push(index, xyz, intensity, ring, time);
  }
  PointCloud finish();

 private:
  void push(int64_t index, const double xyz[3], double intensity, double ring, double time);
  std::string field_name(int f) const { return fields_[static_cast<size_t>(f)].name; }

  std::filesystem::path path_;
  FieldChoice choice_;
  std::vector<FieldSpec> fields_;
  std::vector<float> rows_;
  std::vector<double> intensity_, time_;
  std::vector<int32_t> ring_;
};

}  // namespace calibformer::io::detail
