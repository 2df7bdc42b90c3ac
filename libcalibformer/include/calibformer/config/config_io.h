#pragma once
/// @file YAML loading and saving of CalibConfig. The only code that parses configs.
#include <filesystem>
#include <string>

#include "calibformer/config/calib_config.h"

namespace calibformer::config {

/// Loads a YAML config. A top-level `base: FILE` (relative to this file) is loaded first and the
/// remaining keys override it. The result is validated.
/// @throws ConfigError on unknown keys (naming the dotted key and the file), bad values or a
///         constraint violation; IoError when a file cannot be read.
CalibConfig load_config(const std::filesystem::path& path);

/// Parses YAML text (no `base:` resolution relative to a file; `origin` names it in errors).
/// Not validated.
CalibConfig config_from_yaml(const std::string& yaml, const std::string& origin = "<string>");

/// Applies one "--set" override "model.swin.depth=4" (value parsed as YAML). Not validated.
/// @throws ConfigError on a malformed override, an unknown key or a bad value.
void apply_override(CalibConfig& cfg, const std::string& assignment);

/// The whole config as YAML text (every field, so it reproduces the run).
std::string config_to_yaml(const CalibConfig& cfg);
/// Writes config_to_yaml to a file. @throws IoError
void save_config(const CalibConfig& cfg, const std::filesystem::path& path);

}  // namespace calibformer::config
