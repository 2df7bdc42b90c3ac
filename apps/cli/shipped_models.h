#pragma once
/// @file Where the commands find shipped models (docs/models.md): the folder named by the
/// environment variable CALIBFORMER_MODELS_DIR, else the source tree's models/ (fixed when the
/// command is built). Only the command reads the environment; the library takes paths.
#include <filesystem>
#include <string>

#include <torch/types.h>

#include "calibformer/model/shipped.h"

namespace calibformer::cli {

/// The shipped models' folder and where that choice came from, in words.
struct ModelsDir {
  std::filesystem::path path;
  std::string origin;  ///< "CALIBFORMER_MODELS_DIR" or "the source tree's models/ folder"
};
ModelsDir models_dir();

/// Verifies and loads MODELS_DIR/generalist.pt (model::load_shipped_model) and says on stderr
/// which model `command` uses.
/// @throws ConfigError when there is none (naming the path, where the folder came from, and
///         what to pass instead) or when it fails its verification (the reason).
model::ShippedModel load_default_model(const torch::Device& device, const std::string& command);

}  // namespace calibformer::cli
