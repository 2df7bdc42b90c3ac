// PCD (ascii, binary, binary_compressed) and PLY (ascii, binary_little_endian): fields in any
// order and type, reflectance scales, time units, and bad files.
#include "calibformer/io/point_cloud_file.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

#include "io/thrown_message.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;
using testutil::thrown_message;

/// A small sweep: 300 points on a circle, rings 0-2, times over 0.1 s.
io::PointCloud sample_cloud() {
  io::PointCloud c;
  for (int i = 0; i < 300; ++i) {
    const double a = 0.02 * i;
    c.rows.insert(c.rows.end(),
                  {static_cast<float>(10 * std::cos(a)), static_cast<float>(10 * std::sin(a)),
                   static_cast<float>(-1.0 + 0.01 * (i % 3)), static_cast<float>((i % 7) / 7.0)});
    c.ring.push_back(i % 3);
    c.time_s.push_back(0.1 * i / 299.0);
  }
  return c;
}

void expect_same(const io::PointCloud& a, const io::PointCloud& b) {
  EXPECT_EQ(a.rows, b.rows);
  EXPECT_EQ(a.ring, b.ring);
  ASSERT_EQ(a.time_s.size(), b.time_s.size());
  for (size_t i = 0; i < a.time_s.size(); ++i) EXPECT_NEAR(a.time_s[i], b.time_s[i], 1e-12);
}

TEST(PointCloudFileTest, EveryPcdEncodingRoundTrips) {
  const io::PointCloud c = sample_cloud();
  for (const char* name : {"ascii", "binary", "binary_compressed"}) {
    const auto path = testutil::temp_dir() / (std::string("round_") + name + ".pcd");
    io::write_pcd(path, c, io::parse_pcd_encoding(name));
    expect_same(io::read_pcd(path), c);
    expect_same(io::read_scan(path), c);  // chosen by the suffix
  }
}

TEST(PointCloudFileTest, EveryPlyEncodingRoundTrips) {
  const io::PointCloud c = sample_cloud();
  for (const bool binary : {false, true}) {
    const auto path = testutil::temp_dir() / (binary ? "round_b.ply" : "round_a.ply");
    io::write_ply(path, c, binary);
    expect_same(io::read_scan(path), c);
  }
}

TEST(PointCloudFileTest, FieldsInAnyOrderAndTypeWithNanosecondTimes) {
  // An Ouster-like ascii PCD: 16-bit reflectivity, uint16 ring, uint32 t in ns, a padding field
  // of count 2, an organised cloud's empty cell (NaN).
  const auto path = testutil::write_temp_file(
      "ouster.pcd",
      "# .PCD v0.7\nVERSION 0.7\nFIELDS t reflectivity _ ring z y x\nSIZE 4 2 1 2 4 4 4\n"
      "TYPE U U U U F F F\nCOUNT 1 1 2 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
      "POINTS 3\nDATA ascii\n"
      "0 65535 0 0 5 -1 2 3\n"
      "50000000 1000 0 0 6 nan nan nan\n"
      "100000000 0 0 0 7 1 -2 -3\n");
  const io::PointCloud c = io::read_pcd(path);
  ASSERT_EQ(c.size(), 2);             // the NaN point is dropped
  EXPECT_FLOAT_EQ(c.rows[0], 3.0F);   // x
  EXPECT_FLOAT_EQ(c.rows[1], 2.0F);   // y
  EXPECT_FLOAT_EQ(c.rows[2], -1.0F);  // z
  EXPECT_FLOAT_EQ(c.rows[3], 1.0F);   // 65535 / 65535
  EXPECT_FLOAT_EQ(c.rows[7], 0.0F);
  EXPECT_EQ(c.ring, (std::vector<int32_t>{5, 7}));
  ASSERT_EQ(c.time_s.size(), 2u);
  EXPECT_NEAR(c.time_s[1], 0.1, 1e-12);  // nanoseconds, from the first return
}

TEST(PointCloudFileTest, TimeUnitsAndReflectanceScalesAreDetected) {
  auto cloud_with = [](const std::string& time_values, const std::string& intensity) {
    std::string body;
    std::istringstream t(time_values), i(intensity);
    std::string tv, iv;
    int k = 0;
    while (t >> tv && i >> iv) body += std::to_string(k++) + " 1 0 " + iv + " " + tv + "\n";
    return "FIELDS x y z intensity time\nSIZE 4 4 4 4 8\nTYPE F F F F F\nWIDTH " +
           std::to_string(k) + "\nPOINTS " + std::to_string(k) + "\nDATA ascii\n" + body;
  };
  const auto s =
      io::read_pcd(testutil::write_temp_file("s.pcd", cloud_with("-0.1 -0.05 0", "0 128 255")));
  EXPECT_NEAR(s.time_s[2], 0.1, 1e-12);      // seconds (Velodyne's driver: relative, negative)
  EXPECT_FLOAT_EQ(s.rows[4 * 2 + 3], 1.0F);  // 255 / 255
  const auto us =
      io::read_pcd(testutil::write_temp_file("us.pcd", cloud_with("0 25000 50000", "0 0.5 1")));
  EXPECT_NEAR(us.time_s[2], 0.05, 1e-12);     // microseconds
  EXPECT_FLOAT_EQ(us.rows[4 * 1 + 3], 0.5F);  // kept in [0, 1]
  const auto flat =
      io::read_pcd(testutil::write_temp_file("flat.pcd", cloud_with("7 7 7", "0 0 0")));
  EXPECT_TRUE(flat.time_s.empty());  // all equal: no time
  const auto path = testutil::write_temp_file("unit.pcd", cloud_with("0 1.5 3", "0 0 0"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_pcd(path); }),
              HasSubstr("field time spans 3 in its own unit"));
}

TEST(PointCloudFileTest, APcdWithoutXIsRefused) {
  const auto path = testutil::write_temp_file(
      "nox.pcd",
      "FIELDS y z intensity\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_pcd(path); }),
              HasSubstr("fields y z intensity, expected x, y and z"));
}

TEST(PointCloudFileTest, TruncatedBinaryBodiesAreRefused) {
  const io::PointCloud c = sample_cloud();
  for (const char* name : {"binary", "binary_compressed"}) {
    const auto path = testutil::temp_dir() / (std::string("cut_") + name + ".pcd");
    io::write_pcd(path, c, io::parse_pcd_encoding(name));
    std::filesystem::resize_file(path, std::filesystem::file_size(path) - 40);
    EXPECT_THAT(thrown_message<FormatError>([&] { io::read_pcd(path); }), HasSubstr("truncated"))
        << name;
  }
}

TEST(PointCloudFileTest, APlyWhoseCountsAreWrongIsRefused) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  const auto few = testutil::write_temp_file("few.ply", header + "1 2 3\n4 5 6\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_ply(few); }),
              HasSubstr("the header's counts are wrong"));
  const auto many = testutil::write_temp_file("many.ply", header + "1 2 3\n4 5 6\n7 8 9\n1 1 1\n");
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_ply(many); }),
              HasSubstr("the header's counts are wrong"));
}

TEST(PointCloudFileTest, LzfRoundTripsAndRefusesCorruptStreams) {
  std::mt19937 rng(3);
  std::string data;
  for (int i = 0; i < 20000; ++i)
    data.push_back(static_cast<char>(i % 97 < 50 ? 'a' : rng() % 256));
  const std::string packed = io::lzf_compress(data);
  EXPECT_LT(packed.size(), data.size());
  EXPECT_EQ(io::lzf_decompress(packed, data.size(), "test"), data);
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::lzf_decompress(packed, data.size() + 1, "x"); }),
      HasSubstr("end early"));
  std::string bad = packed;
  bad[0] = static_cast<char>(0xE0);  // a back reference before the start
  EXPECT_THAT(thrown_message<FormatError>([&] { io::lzf_decompress(bad, data.size(), "x"); }),
              HasSubstr("LZF data"));
}

}  // namespace
}  // namespace calibformer

namespace calibformer {
namespace {

TEST(PointCloudFileTest, FixturesOfEveryEncodingReadAlike) {
  const std::filesystem::path dir = testutil::source_dir() / "tests/fixtures/clouds";
  const io::PointCloud reference = io::read_scan(dir / "binary.pcd");
  ASSERT_EQ(reference.size(), 24);
  EXPECT_EQ(reference.ring[5], 1);
  ASSERT_EQ(reference.time_s.size(), 24u);
  EXPECT_NEAR(reference.time_s[23], 0.092, 1e-12);  // 23 x 4 ms, in nanoseconds
  EXPECT_FLOAT_EQ(reference.rows[4 * 1 + 3], 37.0F / 255.0F);
  for (const char* name :
       {"binary_compressed.pcd", "ascii_reordered.pcd", "binary.ply", "ascii.ply"}) {
    const io::PointCloud c = io::read_scan(dir / name);
    EXPECT_EQ(c.rows, reference.rows) << name;
    EXPECT_EQ(c.ring, reference.ring) << name;
    EXPECT_EQ(c.time_s, reference.time_s) << name;
  }
}

}  // namespace
}  // namespace calibformer
