#include "calibformer/io/velodyne_io.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"

#include "io/thrown_message.h"
#include "testutil/matchers.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;
using testutil::thrown_message;

std::string bytes_of(const std::vector<float>& values) {
  std::string bytes(values.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), values.data(), bytes.size());
  return bytes;
}

TEST(VelodyneIoTest, WriteReadRoundTrip) {
  io::PointCloud points;
  points.rows = {1.5f, -2.0f, 0.25f, 0.5f, 10.f, 20.f, -3.f, 1.f};
  const auto path = testutil::temp_dir() / "sub" / "scan.bin";
  io::write_velodyne_bin(path, points);
  const auto read = io::read_velodyne_bin(path);
  EXPECT_EQ(read.size(), 2);
  EXPECT_EQ(read.rows, points.rows);
}

TEST(VelodyneIoTest, ReadsRecordsInFileOrder) {
  const auto path = testutil::write_temp_file("order.bin", bytes_of({1, 2, 3, 4, 5, 6, 7, 8}));
  const auto read = io::read_velodyne_bin(path);
  ASSERT_EQ(read.size(), 2);
  EXPECT_FLOAT_EQ(read.data()[4 * 1 + 0], 5.f);
  EXPECT_FLOAT_EQ(read.data()[3], 4.f);
}

TEST(VelodyneIoTest, RejectsMissingFile) {
  const auto path = testutil::temp_dir() / "missing.bin";
  const auto msg = thrown_message<IoError>([&] { io::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
}

TEST(VelodyneIoTest, RejectsSizeNotMultipleOf16) {
  const auto path = testutil::write_temp_file("truncated.bin", std::string(17, '\0'));
  const auto msg = thrown_message<FormatError>([&] { io::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("multiple of 16"));
}

TEST(VelodyneIoTest, RejectsNanPointWithItsIndex) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto path =
      testutil::write_temp_file("nan.bin", bytes_of({0, 0, 0, 0, 1, 1, 1, 1, 2, nan, 2, 2}));
  const auto msg = thrown_message<FormatError>([&] { io::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("point 2 "));
  EXPECT_THAT(msg, HasSubstr("y = nan"));
}

TEST(VelodyneIoTest, RejectsACoordinateBeyondAKilometreButNotAFarReflectance) {
  // A reflectance of 2000 is the reflectance check's business (check_kitti_reflectance), not
  // this one's; x = -1e30 is no scan in metres.
  const auto far =
      testutil::write_temp_file("far.bin", bytes_of({999.0f, -999.0f, 0, 2000.0f, 1, 1, 1, 1}));
  EXPECT_EQ(io::read_velodyne_bin(far).size(), 2);
  const auto path =
      testutil::write_temp_file("huge.bin", bytes_of({0, 0, 0, 0, 1, 1, 1, 1, -1e30f, 2, 2, 0.5f}));
  const auto msg = thrown_message<FormatError>([&] { io::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string() + ": point 2 has x = -1e+30"));
  EXPECT_THAT(msg, HasSubstr("expected coordinates within +-1000 m (a scan in metres)"));
}

TEST(VelodyneIoTest, RejectsInfPointWithItsIndex) {
  const float inf = std::numeric_limits<float>::infinity();
  const auto path = testutil::write_temp_file("inf.bin", bytes_of({0, 0, 0, 0, 1, 1, -inf, 1}));
  const auto msg = thrown_message<FormatError>([&] { io::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("point 1 "));
  EXPECT_THAT(msg, HasSubstr("z = -inf"));
}

/// n nuScenes records (x, y, z, intensity 0-255, integer ring).
std::vector<float> nuscenes_records(int n) {
  std::vector<float> v;
  for (int i = 0; i < n; ++i) {
    v.insert(v.end(), {1.5f + i, -2.0f * i, 0.25f, static_cast<float>(10 * i % 256),
                       static_cast<float>(i % 32)});
  }
  return v;
}

TEST(VelodyneIoTest, RaisingTheElevationKeepsRangeAzimuthAndReflectance) {
  // Points ahead, to the side, behind, below and above the sensor, and one on its z axis.
  const std::vector<std::array<float, 4>> rows = {{10.f, 0.f, -1.7f, 0.1f},
                                                  {0.f, -8.f, 0.5f, 0.2f},
                                                  {-20.f, 3.f, -1.7f, 0.3f},
                                                  {4.f, 4.f, -4.f, 0.4f},
                                                  {0.f, 0.f, 2.f, 0.5f}};
  io::PointCloud points;
  for (const auto& r : rows) points.rows.insert(points.rows.end(), r.begin(), r.end());
  const io::PointCloud before = points;
  const double offset = 0.205 * M_PI / 180.0;
  io::raise_elevation(points, offset);
  for (int64_t i = 0; i < points.size(); ++i) {
    const float* a = before.data() + 4 * i;
    const float* b = points.data() + 4 * i;
    const double xa = a[0], ya = a[1], za = a[2];
    const double xb = b[0], yb = b[1], zb = b[2];
    EXPECT_NEAR(std::sqrt(xb * xb + yb * yb + zb * zb), std::sqrt(xa * xa + ya * ya + za * za),
                1e-5);
    EXPECT_FLOAT_EQ(b[3], a[3]);
    if (xa == 0.0 && ya == 0.0) {  // on the z axis: no azimuth, kept as it is
      EXPECT_TRUE(std::equal(a, a + 4, b));
      continue;
    }
    EXPECT_NEAR(std::atan2(yb, xb), std::atan2(ya, xa), 1e-6) << "point " << i;
    EXPECT_NEAR(std::atan2(zb, std::hypot(xb, yb)) - std::atan2(za, std::hypot(xa, ya)), offset,
                1e-6)
        << "point " << i;
  }
  io::raise_elevation(points, -offset);  // a negative offset lowers by as much
  for (size_t k = 0; k < points.rows.size(); ++k) EXPECT_NEAR(points.rows[k], before.rows[k], 1e-5);
}

TEST(ScanFormatTest, NuscenesRecordsReadWithIntensityScaledToOne) {
  const auto path = testutil::write_temp_file("n.pcd.bin", bytes_of(nuscenes_records(8)));
  const auto points = io::read_scan(path);  // chosen by the suffix
  ASSERT_EQ(points.size(), 8);
  EXPECT_FLOAT_EQ(points.data()[4 * 3 + 0], 4.5f);
  EXPECT_FLOAT_EQ(points.data()[4 * 3 + 1], -6.0f);
  EXPECT_FLOAT_EQ(points.data()[4 * 3 + 3], 30.0f / 255.0f);
  EXPECT_EQ(points.rows, io::read_scan(path, io::CloudFormat::kNuscenes).rows);
  EXPECT_EQ(io::resolve_cloud_format(io::CloudFormat::kAuto, "a/b.bin"), io::CloudFormat::kKitti);
  EXPECT_EQ(io::parse_cloud_format("nuscenes"), io::CloudFormat::kNuscenes);
  EXPECT_THROW(io::parse_cloud_format("las"), ConfigError);
}

TEST(ScanFormatTest, NeitherFormatIsEverReadAsTheOther) {
  // 8 nuScenes records = 160 bytes = 10 KITTI records: the size fits both, the values do not.
  const auto nuscenes = testutil::write_temp_file("n8.pcd.bin", bytes_of(nuscenes_records(8)));
  EXPECT_THAT(
      thrown_message<FormatError>([&] { io::read_scan(nuscenes, io::CloudFormat::kKitti); }),
      HasSubstr("--cloud-format nuscenes"));
  // A KITTI scan of 5 points (80 bytes, also 4 nuScenes records) read as nuScenes.
  std::vector<float> kitti;
  for (int i = 0; i < 5; ++i) kitti.insert(kitti.end(), {10.3f + i, 2.7f, -1.1f, 0.4f});
  const auto scan = testutil::write_temp_file("k5.bin", bytes_of(kitti));
  EXPECT_EQ(io::read_scan(scan).size(), 5);
  const auto message =
      thrown_message<FormatError>([&] { io::read_scan(scan, io::CloudFormat::kNuscenes); });
  EXPECT_THAT(message, HasSubstr("--cloud-format kitti"));
  EXPECT_THAT(message, HasSubstr(scan.string()));
  // A size that fits neither record length.
  const auto odd = testutil::write_temp_file("odd.pcd.bin", std::string(36, '\0'));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_scan(odd); }),
              HasSubstr("not a multiple of 20"));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_scan(odd, io::CloudFormat::kKitti); }),
              HasSubstr("not a multiple of 16"));
  // 60 bytes: three nuScenes records, not KITTI's; the KITTI message says so.
  const auto three = testutil::write_temp_file("three.bin", bytes_of(nuscenes_records(3)));
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_scan(three); }),
              HasSubstr("fits nuScenes 20-byte records"));
}

}  // namespace
}  // namespace calibformer
