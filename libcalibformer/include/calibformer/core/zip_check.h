#pragma once
/// @file A structural check of a ZIP archive (the container of LibTorch checkpoints), made
/// before any deserialiser reads it: every offset and size lies inside the file, entries are
/// stored or deflated (at most 64 MiB once unpacked), stored entries match their CRC-32, and
/// local headers match the central directory. Nothing is decompressed; the stored bytes are read
/// once, 1 MiB at a time, and memory stays bounded by the central directory (at most 64 MiB).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace calibformer::core {

struct ZipEntry {
  std::string name;
  std::uint64_t size = 0;         ///< bytes once unpacked
  std::uint64_t stored_size = 0;  ///< bytes in the file (less than `size` when deflated)
  std::uint64_t data_offset = 0;  ///< where the bytes start in the file
};

struct ZipLimits {
  std::uint64_t max_file_bytes = std::uint64_t{16} << 30;  ///< 16 GiB
  std::uint64_t max_entries = 100000;
  std::uint64_t max_directory_bytes = std::uint64_t{64} << 20;
  std::uint64_t max_deflated_entry_bytes = std::uint64_t{64} << 20;  ///< unpacked
};

/// Reads and checks the archive's directory. @throws IoError (cannot read), FormatError naming
/// `path`, what was found and what was expected (not a ZIP file, an offset or size past the end,
/// an unknown compression, a deflated entry that unpacks too large, a local header that disagrees
/// with the directory, too many entries).
std::vector<ZipEntry> check_zip_archive(const std::filesystem::path& path,
                                        const ZipLimits& limits = {});

}  // namespace calibformer::core
