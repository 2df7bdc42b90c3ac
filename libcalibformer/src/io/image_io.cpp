#include "calibformer/io/image_io.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"

namespace calibformer::io {
namespace fs = std::filesystem;

namespace {
/// 8-byte signature, then the IHDR chunk: length (13), "IHDR", width, height (big-endian).
constexpr std::size_t kPngHeaderBytes = 24;
constexpr std::array<unsigned char, 8> kPngSignature = {0x89, 'P',  'N',  'G',
                                                        '\r', '\n', 0x1a, '\n'};

uint32_t big_endian_u32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

void check_exists(const fs::path& path) { core::require_regular_file(path, "open image"); }

/// Width and height from a PNG's first 24 bytes (signature already matched): the IHDR chunk
/// must come first. @throws FormatError naming `path`.
std::pair<uint32_t, uint32_t> png_ihdr_size(const unsigned char* header, const fs::path& path) {
  if (big_endian_u32(header + 8) != 13 || std::memcmp(header + 12, "IHDR", 4) != 0) {
    throw FormatError(str(path.string(),
                          ": bad PNG header (expected a 13-byte IHDR chunk "
                          "after the signature)"));
  }
  return {big_endian_u32(header + 16), big_endian_u32(header + 20)};
}

/// A JPEG's size from its first start-of-frame marker (SOF0..SOF15 but DHT, JPG and DAC);
/// {0, 0} when no complete one is found.
cv::Size jpeg_size(const std::string& bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  std::size_t pos = 2;  // after SOI (FF D8)
  while (pos + 4 <= bytes.size()) {
    if (b[pos] != 0xFF) return {0, 0};
    const unsigned char marker = b[pos + 1];
    if (marker == 0xFF) {  // fill byte
      ++pos;
      continue;
    }
    if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {
      pos += 2;  // markers without a length
      continue;
    }
    const std::size_t length = (std::size_t{b[pos + 2]} << 8) | b[pos + 3];
    if (length < 2) return {0, 0};
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (pos + 9 > bytes.size()) return {0, 0};
      const int height = (b[pos + 5] << 8) | b[pos + 6];
      const int width = (b[pos + 7] << 8) | b[pos + 8];
      return {width, height};
    }
    pos += 2 + length;
  }
  return {0, 0};
}

/// The size a PNG's IHDR or a JPEG's first start-of-frame claims ({0, 0} for a JPEG without a
/// complete one); nullopt for a file that is neither. @throws FormatError naming `path` for a
/// bad PNG header or a PNG side beyond kMaxImageSide.
std::optional<cv::Size> claimed_size(const std::string& bytes, const fs::path& path) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() >= kPngHeaderBytes &&
      std::equal(kPngSignature.begin(), kPngSignature.end(), b)) {
    const auto [width, height] = png_ihdr_size(b, path);
    if (width > kMaxImageSide || height > kMaxImageSide) {
      throw FormatError(str(path.string(), ": the PNG header claims ", width, "x", height,
                            " pixels, expected at most ", kMaxImageSide, " per side"));
    }
    return cv::Size{static_cast<int>(width), static_cast<int>(height)};
  }
  if (bytes.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return jpeg_size(bytes);
  return std::nullopt;
}

/// Refuses, before decoding, a file that is not a PNG or JPEG or whose header claims more than
/// kMaxImageSide per side or kMaxImagePixels in all, so a hostile header costs no memory.
void check_image_header(const std::string& bytes, const fs::path& path) {
  const std::optional<cv::Size> claimed = claimed_size(bytes, path);
  if (!claimed) {
    throw FormatError(str(path.string(), ": not a PNG or JPEG file (", bytes.size(),
                          " bytes, unknown signature)"));
  }
  const cv::Size size = *claimed;
  if (size.width > kMaxImageSide || size.height > kMaxImageSide ||
      static_cast<int64_t>(size.width) * size.height > kMaxImagePixels) {
    throw FormatError(str(path.string(), ": the header claims ", size.width, "x", size.height,
                          " pixels, expected at most ", kMaxImageSide, " per side and ",
                          kMaxImagePixels, " pixels in all"));
  }
}
}  // namespace

cv::Mat read_image_rgb(const fs::path& path) {
  check_exists(path);
  const std::string bytes = core::read_file(path, kMaxImageFileBytes, "image");
  check_image_header(bytes, path);
  cv::Mat bgr;
  if (!bytes.empty()) {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<char*>(bytes.data()));
    try {
      bgr = cv::imdecode(buffer, cv::IMREAD_COLOR);  // 8-bit, greyscale expanded to 3 channels
    } catch (const cv::Exception& e) {
      throw FormatError(str(path.string(), ": cannot decode image: ", e.what()));
    }
  }
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    throw FormatError(str(path.string(), ": cannot decode image (", bytes.size(),
                          " bytes), expected a PNG or JPEG file"));
  }
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void write_image_rgb(const fs::path& path, const cv::Mat& rgb) {
  CALIBFORMER_CHECK(!rgb.empty() && rgb.type() == CV_8UC3,
                    "write_image_rgb: expected a non-empty CV_8UC3 RGB image, got type ",
                    rgb.type(), " of size ", rgb.cols, "x", rgb.rows);
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> encoded;
  bool ok = false;
  try {
    ok = cv::imencode(path.extension().string(), bgr, encoded);
  } catch (const cv::Exception& e) {
    throw IoError(str("cannot encode image '", path.string(), "': ", e.what()));
  }
  if (!ok) throw IoError(str("cannot encode image '", path.string(), "'"));
  core::write_file_atomic(path, std::string(encoded.begin(), encoded.end()));
}

cv::Size read_image_size(const fs::path& path) {
  check_exists(path);
  const std::string bytes = core::read_file(path, kMaxImageFileBytes, "image");
  const std::optional<cv::Size> size = claimed_size(bytes, path);
  if (!size || size->width <= 0 || size->height <= 0) {
    throw FormatError(str(path.string(), ": no image size in its header (", bytes.size(),
                          " bytes), expected a PNG or JPEG file"));
  }
  return *size;
}

cv::Size read_png_size(const fs::path& path) {
  check_exists(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(str("cannot open image '", path.string(), "'"));
  std::array<unsigned char, kPngHeaderBytes> header{};
  in.read(reinterpret_cast<char*>(header.data()), kPngHeaderBytes);
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got < kPngHeaderBytes) {
    throw FormatError(str(path.string(), ": truncated PNG header (", got,
                          " bytes, expected at least ", kPngHeaderBytes, ")"));
  }
  if (!std::equal(kPngSignature.begin(), kPngSignature.end(), header.begin())) {
    throw FormatError(str(path.string(), ": not a PNG file (bad 8-byte signature)"));
  }
  const auto [width, height] = png_ihdr_size(header.data(), path);
  constexpr uint32_t kMax = std::numeric_limits<int>::max();
  if (width == 0 || height == 0 || width > kMax || height > kMax) {
    throw FormatError(str(path.string(), ": bad PNG size ", width, "x", height,
                          ", expected 1 to 2^31 - 1 pixels per side"));
  }
  return {static_cast<int>(width), static_cast<int>(height)};
}

}  // namespace calibformer::io
