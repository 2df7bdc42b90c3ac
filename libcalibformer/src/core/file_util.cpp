#include "calibformer/core/file_util.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include "calibformer/core/error.h"

namespace calibformer::core {
namespace fs = std::filesystem;

namespace {
fs::path temp_path_for(const fs::path& path) {
  std::random_device rd;
  return path.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(rd());
}

/// The test hook of write_atomic_with (file_util.h): pauses the N-th atomic write before its
/// rename, after writing a marker, so a test can kill the process there.
void test_pause_before_rename(const fs::path& tmp, const fs::path& path) {
  static const char* const spec = std::getenv("CALIBFORMER_TEST_PAUSE_BEFORE_RENAME");
  if (spec == nullptr) return;
  static const char* const suffix = std::getenv("CALIBFORMER_TEST_PAUSE_SUFFIX");
  const std::string name = path.filename().string();
  if (suffix != nullptr &&
      (name.size() < std::strlen(suffix) ||
       name.compare(name.size() - std::strlen(suffix), std::string::npos, suffix) != 0)) {
    return;
  }
  static int calls = 0;
  const std::string s = spec;
  const auto colon = s.find(':');
  if (colon == std::string::npos) return;
  if (++calls != std::atoi(s.substr(0, colon).c_str())) return;
  const std::string marker = s.substr(colon + 1);
  const std::string text = tmp.string() + "\n" + path.string() + "\n";
  const std::string partial = marker + ".part";
  if (FILE* f = std::fopen(partial.c_str(), "w")) {
    std::fputs(text.c_str(), f);
    std::fclose(f);
    std::rename(partial.c_str(), marker.c_str());
  }
  for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
}
}  // namespace

FileWriter::FileWriter(const fs::path& tmp, fs::path target) : target_(std::move(target)) {
  fd_ = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) fail("cannot create a temporary file for", errno);
}

FileWriter::~FileWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void FileWriter::fail(const char* what, int error) {
  throw IoError(std::string(what) + " '" + target_.string() + "': " + std::strerror(error));
}

void FileWriter::write(const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t done = ::write(fd_, p, n);
    if (done < 0) {
      if (errno == EINTR) continue;
      fail("cannot write", errno);
    }
    if (done == 0) fail("cannot write", EIO);
    p += done;
    n -= static_cast<std::size_t>(done);
  }
}

void FileWriter::close() {
  if (fd_ < 0) return;
  const int fd = fd_;
  fd_ = -1;
  if (::fsync(fd) != 0 && errno != EINVAL) {
    const int error = errno;
    ::close(fd);
    fail("cannot write", error);
  }
  if (::close(fd) != 0) fail("cannot write", errno);
}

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
  test_pause_before_rename(tmp, path);
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError("cannot rename temporary file onto '" + path.string() + "'");
  }
}

void write_file_atomic(const fs::path& path, const std::string& contents) {
  write_atomic_with(path, [&](const fs::path& tmp) {
    FileWriter out(tmp, path);
    out.write(contents.data(), contents.size());
    out.close();
  });
}

namespace {
/// `path` without a trailing separator ("out/" is "out"). @throws ConfigError for a path that
/// names the working folder or a folder above it ("", ".", "..", "/"), which a replacement
/// would move away from under the process.
fs::path output_folder_path(const fs::path& path) {
  const std::string given = path.string();
  if (given.empty()) throw ConfigError("--out '': expected a folder path");
  const auto normal = [](const fs::path& x) {
    fs::path n = x.lexically_normal();
    if (n.filename().empty() && n != n.root_path()) n = n.parent_path();
    return n;
  };
  const fs::path p = normal(path);
  std::error_code ec;
  const fs::path full = normal(fs::absolute(p, ec));
  const fs::path here = normal(fs::current_path(ec));
  if (!ec &&
      std::mismatch(full.begin(), full.end(), here.begin(), here.end()).first == full.end()) {
    throw ConfigError("--out '" + given +
                      "' is the working folder or a folder above it; "
                      "expected a folder of its own, e.g. '" +
                      (p / "out").string() + "'");
  }
  return p;
}

/// Removes the staging folders `<name>.tmp.<pid>.<n>` beside `path` whose process has ended
/// (killed before it could remove its own).
void remove_abandoned_staging(const fs::path& path) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const std::string prefix = path.filename().string() + ".tmp.";
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    const auto dot = rest.find('.');
    if (dot == 0 || dot == std::string::npos || rest.find_first_not_of("0123456789") != dot) {
      continue;
    }
    const long pid = std::strtol(rest.substr(0, dot).c_str(), nullptr, 10);
    std::error_code is_dir_ec;
    if (pid <= 0 || !it->is_directory(is_dir_ec)) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // still running
    std::error_code remove_ec;
    fs::remove_all(it->path(), remove_ec);
  }
}
}  // namespace

OutputFolder::OutputFolder(fs::path path, bool overwrite, std::string marker)
    : path_(output_folder_path(path)), overwrite_(overwrite), marker_(std::move(marker)) {
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(path_, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) {
    throw IoError("cannot inspect --out '" + path_.string() + "': " + ec.message());
  }
  const bool exists = fs::exists(status);
  if (fs::is_symlink(status)) {
    throw ConfigError("--out '" + path_.string() +
                      "' is a symbolic link; name the folder itself, or choose another one");
  }
  if (exists && !overwrite_) {
    throw ConfigError("--out '" + path_.string() +
                      "' exists; pass --force to replace it, or choose another folder");
  }
  if (exists) check_replaceable();
  remove_abandoned_staging(path_);
  staging_ = temp_path_for(path_);
  fs::create_directories(staging_, ec);
  if (ec) throw IoError("cannot create folder '" + staging_.string() + "': " + ec.message());
}

void OutputFolder::check_replaceable() const {
  std::error_code ec;
  if (!fs::is_directory(fs::symlink_status(path_, ec))) {
    throw ConfigError("--out '" + path_.string() +
                      "' exists and is not a folder; --force replaces only an earlier output "
                      "folder. Choose another path");
  }
  if (marker_.empty() || fs::is_empty(path_, ec) || fs::exists(path_ / marker_, ec)) return;
  throw ConfigError("--out '" + path_.string() + "' is a folder without " + marker_ +
                    ", so not an earlier output; --force replaces only an empty folder or an "
                    "earlier output. Choose another folder");
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void OutputFolder::commit() {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(path_, ec))) {
    if (!overwrite_) {
      throw ConfigError("--out '" + path_.string() + "' appeared while running; not replaced");
    }
    check_replaceable();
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

int remove_stale_temporaries(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return 0;
  int removed = 0;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.path().filename().string().find(".tmp.") == std::string::npos) continue;
    if (fs::remove_all(entry.path(), ec) > 0) ++removed;
  }
  return removed;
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

void require_regular_file(const fs::path& path, const std::string& action) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  std::string reason;
  if (status.type() == fs::file_type::not_found) {
    reason = "no such file";
  } else if (ec) {
    reason = ec.message();
  } else if (status.type() == fs::file_type::directory) {
    reason = "it is a folder";
  } else if (status.type() != fs::file_type::regular) {
    reason = "not a regular file";
  } else {
    return;
  }
  throw IoError("cannot " + action + " '" + path.string() + "': " + reason);
}

std::string read_file(const fs::path& path, std::uintmax_t max_bytes, const std::string& what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw IoError("cannot open " + what + " '" + path.string() + "': " + std::strerror(errno));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    throw IoError("cannot read " + what + " '" + path.string() + "': " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) {
    throw IoError("cannot read " + what + " '" + path.string() + "': it is a folder");
  }
  const auto too_big = [&](std::uintmax_t found) {
    return FormatError(what + " '" + path.string() + "' is " + std::to_string(found) +
                       " bytes, expected at most " + std::to_string(max_bytes));
  };
  if (S_ISREG(st.st_mode) && static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    throw too_big(static_cast<std::uintmax_t>(st.st_size));
  }
  // Read up to max_bytes + 1, so a file that grows (or a pipe) cannot exceed the bound either.
  std::string out;
  char buffer[65536];
  for (;;) {
    const ssize_t got = ::read(fd, buffer, sizeof(buffer));
    if (got < 0) {
      if (errno == EINTR) continue;
      throw IoError("cannot read " + what + " '" + path.string() + "': " + std::strerror(errno));
    }
    if (got == 0) break;
    out.append(buffer, static_cast<std::size_t>(got));
    if (out.size() > max_bytes) throw too_big(out.size());
  }
  return out;
}

}  // namespace calibformer::core
