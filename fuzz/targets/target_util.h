#pragma once
/// @file Helpers of the fuzz targets: scratch files, input splitting and the exception check.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "calibformer/core/error.h"

#include "fuzz_targets.h"

namespace calibformer::fuzz {

/// A folder `name` in this process's scratch folder, created on first use. The scratch folder is
/// $CALIBFORMER_FUZZ_TMP, else /dev/shm, else the system temp folder, plus
/// "calibformer_fuzz.<pid>"; it is removed when the process exits normally.
std::filesystem::path scratch_dir(const std::string& name);

/// Replaces `path` by exactly these bytes. @throws std::runtime_error (a broken harness).
void write_bytes(const std::filesystem::path& path, std::string_view bytes);
/// Removes `path` if it exists.
void remove_file(const std::filesystem::path& path);

/// The input as text.
inline std::string_view as_text(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}
/// Splits `text` at kFileSeparator into at most `max_parts` parts (the last keeps the rest).
std::vector<std::string_view> split_files(std::string_view text, size_t max_parts);

/// @throws UnexpectedException "<call> accepted the input but <what>" unless `ok`: a reader
/// returned a result that breaks its own contract.
void expect_result(bool ok, const char* call, const std::string& what);

/// "<call> threw <type>: <what>" for the exception being handled.
std::string describe_exception(const char* call, const std::exception* e);

/// Runs `body` (one reader call, and checks of what it returned that throw UnexpectedException).
/// @returns true when it succeeded, false when it threw a calibformer::Error.
/// @throws UnexpectedException for any other exception.
template <typename Body>
bool expect_calibformer_errors(const char* call, Body&& body) {
  try {
    body();
    return true;
  } catch (const Error&) {
    return false;  // the reader rejected the input the way it should
  } catch (const UnexpectedException&) {
    throw;  // a check of the result in `body` failed
  } catch (const std::exception& e) {
    throw UnexpectedException(describe_exception(call, &e));
  } catch (...) {
    throw UnexpectedException(describe_exception(call, nullptr));
  }
}

}  // namespace calibformer::fuzz
