#pragma once
/// @file Atomic file output: write to a temporary next to the target, then rename.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace calibformer::core {

/// Writes `contents` to `path` atomically (temporary file + fsync + rename), creating parent
/// folders. @throws IoError naming `path` and the cause (e.g. "File too large" under a size
/// limit, "No space left on device") when the folder or file cannot be written; `path` then
/// keeps its previous contents and no temporary is left.
void write_file_atomic(const std::filesystem::path& path, const std::string& contents);

/// Calls `writer(tmp_path)` to produce a temporary file, then renames it onto `path`.
/// The temporary is removed when `writer` throws, so `path` is either old or complete.
///
/// Test hook (docs/reliability.md): with CALIBFORMER_TEST_PAUSE_BEFORE_RENAME="N:MARKER" in the
/// environment, the N-th call (1-based, per process) writes MARKER, holding the temporary's and
/// the target's paths, and then waits forever between the write and the rename, so a test can
/// kill the process exactly there. CALIBFORMER_TEST_PAUSE_SUFFIX=".pt" counts only the targets
/// whose name ends so.
void write_atomic_with(const std::filesystem::path& path,
                       const std::function<void(const std::filesystem::path&)>& writer);

/// A file written through POSIX calls, so that a failed write reports its cause (errno) and the
/// name of the file it stands for. Used inside write_atomic_with's writer.
class FileWriter {
 public:
  /// Creates (truncates) `tmp`; errors name `target`. @throws IoError.
  FileWriter(const std::filesystem::path& tmp, std::filesystem::path target);
  ~FileWriter();
  FileWriter(const FileWriter&) = delete;
  FileWriter& operator=(const FileWriter&) = delete;

  /// Writes all `n` bytes (retrying short writes). @throws IoError naming the target and errno.
  void write(const void* data, std::size_t n);
  /// fsync and close. @throws IoError.
  void close();

 private:
  [[noreturn]] void fail(const char* what, int error);
  int fd_ = -1;
  std::filesystem::path target_;
};

/// Largest text file the readers take (calibrations, pose JSON, configs) [bytes]: 1 MiB.
constexpr std::uintmax_t kMaxSmallTextBytes = std::uintmax_t{1} << 20;

/// An output folder written as a whole: files go into a temporary sibling folder, and commit()
/// renames it onto the final path (replacing an old folder only when `overwrite`), so the final
/// path holds either the previous output or a complete new one. Without commit() the
/// temporary folder is removed, and so are the temporary folders of earlier writers of the same
/// path that were killed. Only a folder that is empty or holds `marker` (a file that every
/// output of the command has) is ever replaced, so that `--force` cannot remove a folder of
/// inputs, a file, or the working folder.
class OutputFolder {
 public:
  /// @throws ConfigError when `path` exists and !overwrite, or cannot be replaced (above;
  ///         checked again at commit()), names the working folder or a folder above it, or is
  ///         a symbolic link; IoError when the temporary folder cannot be made.
  OutputFolder(std::filesystem::path path, bool overwrite, std::string marker = "result.json");
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Where to write the files now.
  const std::filesystem::path& staging() const { return staging_; }
  /// Publishes the folder. @throws IoError.
  void commit();

 private:
  /// @throws ConfigError when the existing path_ may not be replaced.
  void check_replaceable() const;

  std::filesystem::path path_, staging_;
  bool overwrite_;
  std::string marker_;
  bool committed_ = false;
};

/// Removes the temporaries that a killed writer left in `folder` (names containing ".tmp.",
/// as write_atomic_with makes them; not recursive). Returns how many were removed.
int remove_stale_temporaries(const std::filesystem::path& folder);

/// Peak resident memory of this process [MiB] (VmHWM of /proc/self/status; 0 when unknown).
double peak_rss_mb();

/// Checks that `path` names a regular file. @throws IoError "cannot <action> '<path>': no such
/// file" (or "it is a folder", "not a regular file", the system's reason).
/// Example: require_regular_file(cloud, "open scan").
void require_regular_file(const std::filesystem::path& path, const std::string& action);

/// Reads a whole file. @throws IoError naming the path when it cannot be opened.
std::string read_file(const std::filesystem::path& path);

/// Reads a whole file of at most `max_bytes`, checking the size before reading anything (so a
/// huge or sparse file costs no memory). @throws IoError when it cannot be opened or read,
/// FormatError "<what> '<path>' is N bytes, expected at most M" when it is larger.
std::string read_file(const std::filesystem::path& path,
                      std::uintmax_t max_bytes,
                      const std::string& what);

}  // namespace calibformer::core
