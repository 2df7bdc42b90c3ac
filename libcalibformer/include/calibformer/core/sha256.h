#pragma once
/// @file SHA-256 (FIPS 180-4) of bytes and of files, as lowercase hex: the checksum of shipped
/// models (docs/models.md). Torch-free and dependency-free; checked against the FIPS test vectors.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace calibformer::core {

/// An incremental SHA-256: update() any number of times, then hex_digest() once.
class Sha256 {
 public:
  Sha256();
  /// Adds `n` bytes to the message.
  void update(const void* data, std::size_t n);
  /// The digest of everything added, as 64 lowercase hex digits. Ends the message: a later
  /// update() starts no new one (make a new Sha256 instead).
  std::string hex_digest();

 private:
  void compress(const std::uint8_t* block);
  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;       ///< bytes in buffer_
  std::uint64_t total_bytes_ = 0;  ///< message length so far
};

/// SHA-256 of `bytes` as 64 lowercase hex digits.
std::string sha256_hex(const std::string& bytes);

/// SHA-256 of a file's contents, read in blocks (any size).
/// @throws IoError naming the path when it cannot be opened or read.
std::string sha256_file_hex(const std::filesystem::path& path);

/// True for 64 lowercase hex digits (the form sha256_hex writes).
bool is_sha256_hex(const std::string& text);

}  // namespace calibformer::core
