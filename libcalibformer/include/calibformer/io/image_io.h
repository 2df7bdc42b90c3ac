#pragma once
/// @file PNG/JPEG images through OpenCV, always 8-bit RGB (never BGR) in calibformer.
#include <cstdint>
#include <filesystem>

#include <opencv2/core.hpp>

namespace calibformer::io {

/// Limits read_image_rgb checks on the file and its header before decoding: at most 16384
/// pixels per side and 8192 x 8192 pixels in all (a decoded image then takes at most 192 MiB,
/// twice that while converted to RGB), in a file of at most 256 MiB.
constexpr int kMaxImageSide = 16384;
constexpr int64_t kMaxImagePixels = int64_t{8192} * 8192;
constexpr std::uintmax_t kMaxImageFileBytes = std::uintmax_t{256} << 20;

/// Reads a PNG or JPEG image as CV_8UC3 RGB. Greyscale images are expanded to three channels.
/// @throws IoError when the file is missing; FormatError when it is not a PNG or JPEG, is
///         larger than the limits above (from its header, before decoding) or cannot be decoded.
cv::Mat read_image_rgb(const std::filesystem::path& path);

/// Writes a CV_8UC3 RGB image (PNG by the extension) atomically. @throws IoError.
void write_image_rgb(const std::filesystem::path& path, const cv::Mat& rgb);

/// The size of a PNG or JPEG image from its header, without decoding.
/// @throws IoError / FormatError naming the path.
cv::Size read_image_size(const std::filesystem::path& path);

/// Reads only the header of a PNG to get its size without decoding (for dataset indexing).
/// @throws IoError / FormatError naming the path.
cv::Size read_png_size(const std::filesystem::path& path);

}  // namespace calibformer::io
