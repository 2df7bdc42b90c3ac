#pragma once
/// @file Temporary files and the shared test-data folder for tests.
#include <filesystem>
#include <string>

namespace calibformer::testutil {

/// A fresh folder under the system temp dir, unique per test process.
std::filesystem::path temp_dir();
/// At the end of a test process: removes temp_dir()'s folder, if one was made, unless `keep`
/// (then it names the folder on stderr).
void finish_temp_dir(bool keep);
/// Writes `contents` to temp_dir() / name and returns the path.
std::filesystem::path write_temp_file(const std::string& name, const std::string& contents);
/// A fresh folder of its own under temp_dir(), for one test's files (removed with temp_dir()).
class ScratchDir {
 public:
  ScratchDir();
  /// Writes `text` to path() / name (making its folders) and returns the path.
  std::filesystem::path write(const std::string& name, const std::string& text) const;
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// ../shared (CMake setting CALIBFORMER_SHARED_DIR).
std::filesystem::path shared_dir();
/// shared_dir() / "realdata" / name. A test that needs the shared data fails without it:
/// @throws std::runtime_error naming the path and the setting CALIBFORMER_SHARED_DIR.
std::filesystem::path realdata(const std::string& name);
/// The real KITTI-360 drive in the KITTI odometry layout: realdata(...) / "sequences" / "00".
std::filesystem::path kitti360_sequence();
/// The repository root (for tests/fixtures and configs).
std::filesystem::path source_dir();
/// source_dir() / "tests/fixtures/calib" / name: the calibration files of the common tools.
std::filesystem::path calib_fixture(const std::string& name);
/// `text` with its first `from` replaced by `to`; a test failure (and `text` unchanged) when
/// `from` is absent.
std::string replaced(std::string text, const std::string& from, const std::string& to);
/// The calibformer command of this build folder (bin/calibformer).
std::string calibformer_binary();

}  // namespace calibformer::testutil
