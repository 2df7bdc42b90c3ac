#include "calibformer/data/velodyne_io.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "calibformer/core/error.h"
#include "data/thrown_message.h"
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
  const auto points = torch::tensor({1.5f, -2.0f, 0.25f, 0.5f, 10.f, 20.f, -3.f, 1.f}).view({2, 4});
  const auto path = testutil::temp_dir() / "sub" / "scan.bin";
  data::write_velodyne_bin(path, points);
  const auto read = data::read_velodyne_bin(path);
  EXPECT_EQ(read.sizes(), (std::vector<int64_t>{2, 4}));
  EXPECT_TRUE(torch::equal(read, points));
}

TEST(VelodyneIoTest, ReadsRecordsInFileOrder) {
  const auto path = testutil::write_temp_file("order.bin", bytes_of({1, 2, 3, 4, 5, 6, 7, 8}));
  const auto read = data::read_velodyne_bin(path);
  ASSERT_EQ(read.size(0), 2);
  EXPECT_FLOAT_EQ(read[1][0].item<float>(), 5.f);
  EXPECT_FLOAT_EQ(read[0][3].item<float>(), 4.f);
}

TEST(VelodyneIoTest, RejectsMissingFile) {
  const auto path = testutil::temp_dir() / "missing.bin";
  const auto msg = thrown_message<IoError>([&] { data::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
}

TEST(VelodyneIoTest, RejectsSizeNotMultipleOf16) {
  const auto path = testutil::write_temp_file("truncated.bin", std::string(17, '\0'));
  const auto msg = thrown_message<FormatError>([&] { data::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("multiple of 16"));
}

TEST(VelodyneIoTest, RejectsNanPointWithItsIndex) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto path =
      testutil::write_temp_file("nan.bin", bytes_of({0, 0, 0, 0, 1, 1, 1, 1, 2, nan, 2, 2}));
  const auto msg = thrown_message<FormatError>([&] { data::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("point 2 "));
  EXPECT_THAT(msg, HasSubstr("y = nan"));
}

TEST(VelodyneIoTest, RejectsInfPointWithItsIndex) {
  const float inf = std::numeric_limits<float>::infinity();
  const auto path = testutil::write_temp_file("inf.bin", bytes_of({0, 0, 0, 0, 1, 1, -inf, 1}));
  const auto msg = thrown_message<FormatError>([&] { data::read_velodyne_bin(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("point 1 "));
  EXPECT_THAT(msg, HasSubstr("z = -inf"));
}

TEST(VelodyneIoTest, WriteRejectsWrongShape) {
  EXPECT_THROW(data::write_velodyne_bin(testutil::temp_dir() / "bad.bin", torch::zeros({3, 3})),
               c10::Error);
}

}  // namespace
}  // namespace calibformer
