#pragma once
/// @file YAML loading and saving of CalibConfig. The only code that parses configs.
#include <filesystem>
#include <string>
#include <vector>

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

/// Applies the keys of a YAML file over `cfg` (an overlay: e.g. configs/adapt.yaml over a
/// checkpoint's config). Not validated.
/// @throws IoError when it cannot be read; ConfigError for a `base:` key, an unknown key or a
///         bad value (naming the file and the dotted key).
void apply_config_file(CalibConfig& cfg, const std::filesystem::path& path);

/// The dotted keys ("model.d_model") whose values differ between `a` and `b`, in config order.
std::vector<std::string> differing_keys(const CalibConfig& a, const CalibConfig& b);

/// The whole config as YAML text (every field, so it reproduces the run).
std::string config_to_yaml(const CalibConfig& cfg);
/// Writes config_to_yaml to a file. @throws IoError
void save_config(const CalibConfig& cfg, const std::filesystem::path& path);

}  // namespace calibformer::config
