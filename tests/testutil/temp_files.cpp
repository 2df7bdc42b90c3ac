#include "testutil/temp_files.h"

#include <cstdio>
#include <fstream>
#include <random>
#include <stdexcept>
#include <system_error>

#include <gtest/gtest.h>
#include <unistd.h>

namespace calibformer::testutil {
namespace fs = std::filesystem;

namespace {

/// The folder temp_dir() made, empty until it is first called.
fs::path& made_dir() {
  static fs::path dir;
  return dir;
}

}  // namespace

fs::path temp_dir() {
  static const fs::path dir = [] {
    std::random_device rd;
    fs::path d = fs::temp_directory_path() /
                 ("calibformer_test_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
    fs::create_directories(d);
    made_dir() = d;
    return d;
  }();
  return dir;
}

void finish_temp_dir(bool keep) {
  const fs::path& dir = made_dir();
  if (dir.empty()) return;
  if (keep) {
    std::fprintf(stderr, "test files kept in %s\n", dir.c_str());
    return;
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
  if (ec) std::fprintf(stderr, "cannot remove %s: %s\n", dir.c_str(), ec.message().c_str());
}

fs::path write_temp_file(const std::string& name, const std::string& contents) {
  const fs::path p = temp_dir() / name;
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  if (!out) throw std::runtime_error("cannot write test file " + p.string());
  return p;
}

ScratchDir::ScratchDir() {
  static int count = 0;
  path_ = temp_dir() / ("scratch_" + std::to_string(count++));
  fs::create_directories(path_);
}

fs::path ScratchDir::write(const std::string& name, const std::string& text) const {
  const fs::path p = path_ / name;
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out) throw std::runtime_error("cannot write test file " + p.string());
  return p;
}

fs::path shared_dir() { return fs::path(CALIBFORMER_SHARED_DIR); }
fs::path realdata(const std::string& name) {
  const fs::path path = shared_dir() / "realdata" / name;
  if (!fs::exists(path)) {
    throw std::runtime_error(
        "the real data '" + path.string() +
        "' is missing: the tests need the shared data; set the CMake "
        "setting CALIBFORMER_SHARED_DIR (make test SHARED_DIR=/path/to/shared)");
  }
  return path;
}
fs::path kitti360_sequence() { return realdata("kitti360_seq_3030-3049") / "sequences" / "00"; }

fs::path source_dir() { return fs::path(CALIBFORMER_SOURCE_DIR); }

fs::path calib_fixture(const std::string& name) {
  return source_dir() / "tests/fixtures/calib" / name;
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return pos == std::string::npos ? text : text.replace(pos, from.size(), to);
}

std::string calibformer_binary() {
  return (fs::path(CALIBFORMER_BUILD_DIR) / "bin" / "calibformer").string();
}

}  // namespace calibformer::testutil
