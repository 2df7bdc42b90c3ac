#include "calibformer/core/file_util.h"

#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <unistd.h>

#include "calibformer/core/error.h"

namespace calibformer::core {
namespace fs = std::filesystem;

namespace {
fs::path temp_path_for(const fs::path& path) {
  std::random_device rd;
  return path.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(rd());
}
}  // namespace

void write_atomic_with(const fs::path& path, const std::function<void(const fs::path&)>& writer) {
  std::error_code ec;
  if (path.has_parent_path()) {
    fs::create_directories(path.parent_path(), ec);
    if (ec) {
      throw IoError("cannot create folder '" + path.parent_path().string() + "': " + ec.message());
    }
  }
  const fs::path tmp = temp_path_for(path);
  try {
    writer(tmp);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError("cannot rename temporary file onto '" + path.string() + "'");
  }
}

void write_file_atomic(const fs::path& path, const std::string& contents) {
  write_atomic_with(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw IoError("cannot write '" + tmp.string() + "'");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) throw IoError("short write to '" + tmp.string() + "'");
  });
}

OutputFolder::OutputFolder(fs::path path, bool overwrite)
    : path_(std::move(path)), overwrite_(overwrite) {
  if (fs::exists(path_) && !overwrite_) {
    throw ConfigError("--out '" + path_.string() +
                      "' exists; pass --force to replace it, or choose another folder");
  }
  staging_ = temp_path_for(path_);
  std::error_code ec;
  fs::create_directories(staging_, ec);
  if (ec) throw IoError("cannot create folder '" + staging_.string() + "': " + ec.message());
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void OutputFolder::commit() {
  std::error_code ec;
  if (fs::exists(path_)) {
    if (!overwrite_) {
      throw ConfigError("--out '" + path_.string() + "' appeared while running; not replaced");
    }
    const fs::path old = temp_path_for(path_);
    fs::rename(path_, old, ec);
    if (ec) throw IoError("cannot move the old '" + path_.string() + "' aside: " + ec.message());
    fs::rename(staging_, path_, ec);
    if (ec) {
      fs::rename(old, path_, ec);
      throw IoError("cannot rename '" + staging_.string() + "' onto '" + path_.string() + "'");
    }
    fs::remove_all(old, ec);
  } else {
    if (path_.has_parent_path()) fs::create_directories(path_.parent_path(), ec);
    fs::rename(staging_, path_, ec);
    if (ec) {
      throw IoError("cannot rename '" + staging_.string() + "' onto '" + path_.string() +
                    "': " + ec.message());
    }
  }
  committed_ = true;
}

double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return 0.0;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace calibformer::core
