#include "calibformer/io/image_io.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"

#include "io/thrown_message.h"
#include "testutil/temp_files.h"

namespace calibformer {
namespace {
using ::testing::HasSubstr;
using testutil::thrown_message;

/// 5x3 image whose channels differ, so an RGB/BGR swap shows.
cv::Mat test_image() {
  cv::Mat rgb(3, 5, CV_8UC3);
  for (int y = 0; y < rgb.rows; ++y) {
    for (int x = 0; x < rgb.cols; ++x) {
      rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(200 + x), static_cast<uchar>(10 * y),
                                          static_cast<uchar>(x + y));
    }
  }
  return rgb;
}

TEST(ImageIoTest, PngRoundTripKeepsRgbOrder) {
  const cv::Mat rgb = test_image();
  const auto path = testutil::temp_dir() / "images" / "rgb.png";
  io::write_image_rgb(path, rgb);
  const cv::Mat read = io::read_image_rgb(path);
  ASSERT_EQ(read.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(read, rgb, cv::NORM_INF), 0.0);
  // OpenCV itself stores BGR: the red channel (200 + x) must be the last one in its view.
  const cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 1)[2], 201);
}

TEST(ImageIoTest, ExpandsGreyscaleToThreeChannels) {
  const cv::Mat grey(4, 6, CV_8UC1, cv::Scalar(77));
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", grey, png));
  const auto path = testutil::write_temp_file("grey.png", std::string(png.begin(), png.end()));
  const cv::Mat read = io::read_image_rgb(path);
  EXPECT_EQ(read.type(), CV_8UC3);
  EXPECT_EQ(read.at<cv::Vec3b>(2, 3), cv::Vec3b(77, 77, 77));
}

TEST(ImageIoTest, ReadsJpeg) {
  const auto path = testutil::temp_dir() / "img.jpg";
  io::write_image_rgb(path, cv::Mat(16, 16, CV_8UC3, cv::Scalar(250, 0, 0)));
  const cv::Mat read = io::read_image_rgb(path);
  EXPECT_EQ(read.size(), cv::Size(16, 16));
  EXPECT_GT(read.at<cv::Vec3b>(8, 8)[0], 200);  // red stays first in RGB
  EXPECT_LT(read.at<cv::Vec3b>(8, 8)[2], 50);
}

TEST(ImageIoTest, PngSizeFromHeaderOnly) {
  const auto path = testutil::temp_dir() / "size.png";
  io::write_image_rgb(path, test_image());
  EXPECT_EQ(io::read_png_size(path), cv::Size(5, 3));
}

TEST(ImageIoTest, PngAndJpegSizesFromTheirHeaders) {
  const auto png = testutil::temp_dir() / "size2.png";
  const auto jpg = testutil::temp_dir() / "size2.jpg";
  const cv::Mat image(37, 61, CV_8UC3, cv::Scalar(10, 200, 30));
  io::write_image_rgb(png, image);
  io::write_image_rgb(jpg, image);
  EXPECT_EQ(io::read_image_size(png), cv::Size(61, 37));
  EXPECT_EQ(io::read_image_size(jpg), cv::Size(61, 37));
  const auto text = testutil::write_temp_file("size2.txt", "not an image");
  const auto msg = thrown_message<FormatError>([&] { io::read_image_size(text); });
  EXPECT_THAT(msg, HasSubstr(text.string() + ": no image size in its header"));
}

TEST(ImageIoTest, RejectsMissingFile) {
  const auto path = testutil::temp_dir() / "missing.png";
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_image_rgb(path); }), HasSubstr(path.string()));
  EXPECT_THAT(thrown_message<IoError>([&] { io::read_png_size(path); }), HasSubstr(path.string()));
}

TEST(ImageIoTest, RejectsCorruptImage) {
  const auto path = testutil::write_temp_file("corrupt.png", "\x89PNG\r\n\x1a\nnot really a png");
  const auto msg = thrown_message<FormatError>([&] { io::read_image_rgb(path); });
  EXPECT_THAT(msg, HasSubstr(path.string()));
  EXPECT_THAT(msg, HasSubstr("bad PNG header"));
  // A good header followed by nothing decodable.
  io::write_image_rgb(testutil::temp_dir() / "whole.png", test_image());
  const std::string header = core::read_file(testutil::temp_dir() / "whole.png").substr(0, 40);
  const auto cut = testutil::write_temp_file("cut.png", header);
  EXPECT_THAT(thrown_message<FormatError>([&] { io::read_image_rgb(cut); }),
              HasSubstr("cannot decode image"));
}

TEST(ImageIoTest, RejectsBadPngHeader) {
  const auto bad_signature = testutil::write_temp_file("fake.png", std::string(32, 'x'));
  auto msg = thrown_message<FormatError>([&] { io::read_png_size(bad_signature); });
  EXPECT_THAT(msg, HasSubstr(bad_signature.string()));
  EXPECT_THAT(msg, HasSubstr("signature"));
  const auto truncated = testutil::write_temp_file("short.png", "\x89PNG\r\n\x1a\n");
  msg = thrown_message<FormatError>([&] { io::read_png_size(truncated); });
  EXPECT_THAT(msg, HasSubstr(truncated.string()));
  EXPECT_THAT(msg, HasSubstr("truncated"));
}

TEST(ImageIoTest, WriteRejectsNonRgbImage) {
  EXPECT_THROW(io::write_image_rgb(testutil::temp_dir() / "x.png", cv::Mat(2, 2, CV_32FC1)),
               InvalidArgument);
}

}  // namespace
}  // namespace calibformer
