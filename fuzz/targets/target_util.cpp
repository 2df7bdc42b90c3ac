#include "target_util.h"

#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <system_error>
#include <typeinfo>

#include <cxxabi.h>
#include <unistd.h>

namespace calibformer::fuzz {
namespace fs = std::filesystem;

namespace {
/// This process's scratch folder; removed by the destructor (at normal exit).
class ScratchRoot {
 public:
  ScratchRoot() {
    const char* env = std::getenv("CALIBFORMER_FUZZ_TMP");
    fs::path base;
    if (env != nullptr && *env != '\0') {
      base = env;
    } else if (fs::is_directory("/dev/shm")) {
      base = "/dev/shm";
    } else {
      base = fs::temp_directory_path();
    }
    path_ = base / ("calibformer_fuzz." + std::to_string(::getpid()));
    fs::create_directories(path_);
  }
  ~ScratchRoot() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ScratchRoot(const ScratchRoot&) = delete;
  ScratchRoot& operator=(const ScratchRoot&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string demangled_name(const std::type_info& type) {
  int status = 0;
  std::unique_ptr<char, void (*)(void*)> name(
      abi::__cxa_demangle(type.name(), nullptr, nullptr, &status), std::free);
  return status == 0 && name ? std::string(name.get()) : std::string(type.name());
}
}  // namespace

fs::path scratch_dir(const std::string& name) {
  static const ScratchRoot root;
  const fs::path dir = root.path() / name;
  fs::create_directories(dir);
  return dir;
}

void write_bytes(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("fuzz harness: cannot write '" + path.string() + "'");
}

void remove_file(const fs::path& path) {
  std::error_code ec;
  fs::remove(path, ec);
}

std::vector<std::string_view> split_files(std::string_view text, size_t max_parts) {
  const std::string_view separator = kFileSeparator;
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max_parts) {
    const size_t at = text.find(separator);
    if (at == std::string_view::npos) break;
    parts.push_back(text.substr(0, at));
    text.remove_prefix(at + separator.size());
  }
  parts.push_back(text);
  return parts;
}

void expect_result(bool ok, const char* call, const std::string& what) {
  if (!ok) throw UnexpectedException(std::string(call) + " accepted the input but " + what);
}

std::string describe_exception(const char* call, const std::exception* e) {
  if (e == nullptr) {
    return std::string(call) +
           " threw a non-std::exception, expected success or a calibformer::Error";
  }
  return std::string(call) + " threw " + demangled_name(typeid(*e)) +
         " (expected success or a calibformer::Error): " + e->what();
}

}  // namespace calibformer::fuzz
