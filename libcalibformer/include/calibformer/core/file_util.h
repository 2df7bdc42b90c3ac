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

/// An output folder written as a whole: files go into a temporary sibling folder, and commit()
/// renames it onto the final path (replacing an old folder only when `overwrite`), so the final
/// path holds either the previous output or a complete new one. Without commit() the
/// temporary folder is removed.
class OutputFolder {
 public:
  /// @throws ConfigError when `path` exists and !overwrite (checked again at commit()),
  ///         IoError when the temporary folder cannot be made.
  OutputFolder(std::filesystem::path path, bool overwrite);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Where to write the files now.
  const std::filesystem::path& staging() const { return staging_; }
  /// Publishes the folder. @throws IoError.
  void commit();

 private:
  std::filesystem::path path_, staging_;
  bool overwrite_;
  bool committed_ = false;
};

/// Peak resident memory of this process [MiB] (VmHWM of /proc/self/status; 0 when unknown).
double peak_rss_mb();

/// Reads a whole file. @throws IoError naming the path when it cannot be opened.
std::string read_file(const std::filesystem::path& path);

}  // namespace calibformer::core
