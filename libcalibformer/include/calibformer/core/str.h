#pragma once
/// @file Message building without LibTorch: str(a, b, ...) streams its arguments into one
/// string, as c10::str does (default stream formatting: 6 significant digits for doubles).
#include <sstream>
#include <string>

namespace calibformer {

template <typename... Args>
std::string str(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}

}  // namespace calibformer
