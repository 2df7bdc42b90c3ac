#include "shipped_models.h"

#include <cstdio>
#include <cstdlib>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

#ifndef CALIBFORMER_SOURCE_MODELS_DIR
#error "CALIBFORMER_SOURCE_MODELS_DIR is set by apps/cli/CMakeLists.txt"
#endif

namespace calibformer::cli {
namespace fs = std::filesystem;

ModelsDir models_dir() {
  const char* env = std::getenv("CALIBFORMER_MODELS_DIR");
  if (env != nullptr && *env != '\0') return {env, "CALIBFORMER_MODELS_DIR"};
  return {CALIBFORMER_SOURCE_MODELS_DIR, "the source tree's models/ folder"};
}

model::ShippedModel load_default_model(const torch::Device& device, const std::string& command) {
  const ModelsDir dir = models_dir();
  const fs::path path = dir.path / (std::string(model::kDefaultShippedModel) + ".pt");
  if (!fs::exists(path)) {
    throw ConfigError(
        str("no --checkpoint given and no shipped model at '", path.string(),
            "' (the models folder is ", dir.origin,
            "): pass --checkpoint CKPT, set CALIBFORMER_MODELS_DIR to a folder holding ",
            model::kDefaultShippedModel,
            ".pt, or export one there with `calibformer export-model` "
            "(docs/models.md)",
            command == "calibrate" ? "; `calibformer refine` calibrates without a network" : ""));
  }
  model::ShippedModel shipped;
  try {
    shipped = model::load_shipped_model(path, device);
  } catch (const Error& e) {
    throw ConfigError(str("shipped model: ", e.what()));
  }
  std::fprintf(stderr,
               "calibformer %s: network: shipped model %s (sha256 %s, verified; step %lld; from "
               "%s)\n",
               command.c_str(), path.c_str(), shipped.manifest.sha256.c_str(),
               static_cast<long long>(shipped.manifest.step), dir.origin.c_str());
  return shipped;
}

}  // namespace calibformer::cli
