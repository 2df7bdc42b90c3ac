#pragma once
/// @file Atomic file output: write to a temporary next to the target, then rename.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace calibformer::core {

/// Writes `contents` to `path` atomically (temporary file + rename), creating parent folders.
/// @throws IoError when the folder or file cannot be written.
void write_file_atomic(const std::filesystem::path& path, const std::string& contents);

/// Calls `writer(tmp_path)` to produce a temporary file, then renames it onto `path`.
/// The temporary is removed when `writer` throws, so `path` is either old or complete.
void write_atomic_with(const std::filesystem::path& path,
                       const std::function<void(const std::filesystem::path&)>& writer);

/// Reads a whole file. @throws IoError naming the path when it cannot be opened.
std::string read_file(const std::filesystem::path& path);

}  // namespace calibformer::core
