#pragma once
/// @file PNG/JPEG images through OpenCV, always 8-bit RGB (never BGR) in calibformer.
#include <filesystem>

#include <opencv2/core.hpp>

namespace calibformer::data {

/// Reads an image as CV_8UC3 RGB. Greyscale images are expanded to three channels.
/// @throws IoError when the file is missing; FormatError when it cannot be decoded.
cv::Mat read_image_rgb(const std::filesystem::path& path);

/// Writes a CV_8UC3 RGB image (PNG by the extension) atomically. @throws IoError.
void write_image_rgb(const std::filesystem::path& path, const cv::Mat& rgb);

/// Reads only the header of a PNG to get its size without decoding (for dataset indexing).
/// @throws IoError / FormatError naming the path.
cv::Size read_png_size(const std::filesystem::path& path);

}  // namespace calibformer::data
