#pragma once
/// @file Exception types thrown at the library's boundaries (STYLE.md section 5).
#include <stdexcept>
#include <string>

namespace calibformer {

/// Base of every error calibformer throws for bad user input.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// A file is missing, unreadable or unwritable.
class IoError : public Error {
 public:
  explicit IoError(const std::string& message) : Error(message) {}
};

/// A file exists but its contents do not have the expected format.
class FormatError : public Error {
 public:
  explicit FormatError(const std::string& message) : Error(message) {}
};

/// A configuration value or command-line flag violates a constraint.
class ConfigError : public Error {
 public:
  explicit ConfigError(const std::string& message) : Error(message) {}
};

}  // namespace calibformer
