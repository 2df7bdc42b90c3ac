#include "calibformer/model/shipped.h"

#include <sstream>

#include <c10/util/StringUtil.h>
#include <nlohmann/json.hpp>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/sha256.h"

namespace calibformer::model {
namespace fs = std::filesystem;
namespace {
using nlohmann::ordered_json;
constexpr const char* kManifestFormat = "calibformer shipped model";
constexpr int64_t kManifestVersion = 1;

/// A manifest field of the expected JSON type. @throws FormatError naming the file and field.
const ordered_json& field(const ordered_json& j,
                          const char* key,
                          ordered_json::value_t type,
                          const fs::path& path) {
  const auto it = j.find(key);
  const bool number = type == ordered_json::value_t::number_unsigned;
  if (it == j.end() ||
      !(it->type() == type || (number && it->is_number_integer() && it->get<int64_t>() >= 0))) {
    throw FormatError(c10::str(path.string(), ": field '", key, "' is ",
                               it == j.end() ? std::string("missing") : it->dump(), ", expected ",
                               number ? "an integer >= 0" : "a string"));
  }
  return *it;
}

/// "line N: 'text'" of the first line where a and b differ, for a config mismatch message.
std::string first_difference(const std::string& a, const std::string& b) {
  std::istringstream in_a(a), in_b(b);
  std::string line_a, line_b;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(in_a, line_a));
    const bool more_b = static_cast<bool>(std::getline(in_b, line_b));
    if (!more_a && !more_b) return "they differ in line endings";
    if (!more_a || !more_b || line_a != line_b) {
      return c10::str("line ", line, ": '", more_a ? line_a : "<end>", "' in the network, '",
                      more_b ? line_b : "<end>", "' in the file");
    }
  }
}
}  // namespace

fs::path shipped_config_path(const fs::path& model) {
  return fs::path(model).replace_extension(".yaml");
}

fs::path shipped_manifest_path(const fs::path& model) {
  return fs::path(model).replace_extension(".json");
}

void write_shipped_manifest(const fs::path& path, const ShippedManifest& m) {
  ordered_json j;
  j["format"] = kManifestFormat;
  j["format_version"] = kManifestVersion;
  j["file"] = fs::path(path).replace_extension(".pt").filename().string();
  j["sha256"] = m.sha256;
  j["bytes"] = m.bytes;
  j["dtype"] = m.dtype;
  j["config"] = shipped_config_path(j["file"].get<std::string>()).string();
  j["source_checkpoint"] = m.source_checkpoint;
  j["step"] = m.step;
  j["command"] = m.command;
  if (m.figures_json.empty()) {
    j["figures"] = nullptr;
  } else {
    try {
      j["figures"] = ordered_json::parse(m.figures_json);
    } catch (const ordered_json::parse_error& e) {
      throw FormatError(c10::str("figures for '", path.string(), "': not JSON (", e.what(), ")"));
    }
  }
  core::write_file_atomic(path, j.dump(2) + "\n");
}

ShippedManifest read_shipped_manifest(const fs::path& path) {
  if (!fs::exists(path)) {
    throw IoError(c10::str("shipped model manifest '", path.string(),
                           "' not found (a shipped "
                           "model NAME.pt needs NAME.json beside it, written by export-model)"));
  }
  ordered_json j;
  try {
    j = ordered_json::parse(core::read_file(path, core::kMaxSmallTextBytes, "model manifest"));
  } catch (const ordered_json::parse_error& e) {
    throw FormatError(c10::str(path.string(), ": not JSON (", e.what(), ")"));
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != kManifestFormat) {
    throw FormatError(c10::str(
        path.string(), ": field 'format' is ",
        j.is_object() && j.contains("format") ? j["format"].dump() : std::string("missing"),
        ", expected \"", kManifestFormat, "\""));
  }
  using T = ordered_json::value_t;
  const auto version = field(j, "format_version", T::number_unsigned, path).get<int64_t>();
  if (version > kManifestVersion) {
    throw FormatError(c10::str(path.string(), ": field 'format_version' is ", version,
                               ", expected at most ", kManifestVersion));
  }
  const auto text = [&](const char* key) {
    return j.contains(key) ? field(j, key, T::string, path).get<std::string>() : std::string();
  };
  ShippedManifest m;
  m.sha256 = field(j, "sha256", T::string, path).get<std::string>();
  if (!core::is_sha256_hex(m.sha256)) {
    throw FormatError(c10::str(path.string(), ": field 'sha256' is '", m.sha256,
                               "', expected 64 lowercase hex digits"));
  }
  m.bytes = field(j, "bytes", T::number_unsigned, path).get<std::uint64_t>();
  m.dtype = field(j, "dtype", T::string, path).get<std::string>();
  m.source_checkpoint = text("source_checkpoint");
  if (j.contains("step")) m.step = field(j, "step", T::number_unsigned, path).get<int64_t>();
  m.command = text("command");
  if (j.contains("figures") && !j["figures"].is_null()) m.figures_json = j["figures"].dump();
  return m;
}

ShippedManifest verify_shipped_files(const fs::path& model) {
  const fs::path manifest_path = shipped_manifest_path(model);
  const ShippedManifest m = read_shipped_manifest(manifest_path);
  core::require_regular_file(model, "open shipped model");
  const auto bytes = static_cast<std::uint64_t>(fs::file_size(model));
  if (bytes != m.bytes) {
    throw FormatError(c10::str(model.string(), ": ", bytes, " bytes, expected ", m.bytes, " (",
                               manifest_path.string(), "): a damaged or replaced copy"));
  }
  const std::string found = core::sha256_file_hex(model);
  if (found != m.sha256) {
    throw FormatError(c10::str(model.string(), ": sha256 is ", found, ", expected ", m.sha256, " (",
                               manifest_path.string(), "): a damaged or replaced copy"));
  }
  return m;
}

ShippedModel load_shipped_model(const fs::path& model, const torch::Device& device) {
  ShippedModel out;
  out.manifest = verify_shipped_files(model);
  const fs::path yaml = shipped_config_path(model);
  core::require_regular_file(yaml, "open the config of shipped model");
  const std::string text = core::read_file(yaml, core::kMaxSmallTextBytes, "config");
  out.model = load_trained_model(model, device);
  if (out.model.config_text != text) {
    throw FormatError(c10::str(yaml.string(), ": differs from the config embedded in ",
                               model.string(), " (", first_difference(out.model.config_text, text),
                               "), expected the config the network was trained with"));
  }
  return out;
}

}  // namespace calibformer::model
