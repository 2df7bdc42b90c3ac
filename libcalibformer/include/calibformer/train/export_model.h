#pragma once
/// @file Exporting a training checkpoint as a shipped model (model/shipped.h, docs/models.md):
/// NAME.pt with the weights (float16 by default), the step and the embedded config only,
/// NAME.yaml with that config's text exactly, and the manifest NAME.json, each written
/// atomically, NAME.json last (so a reader never sees a manifest whose file is not there yet).
#include <filesystem>
#include <string>

#include "calibformer/model/shipped.h"

namespace calibformer::train {

struct ExportModelOptions {
  bool half = true;               ///< store floating-point weights as float16 (half the size)
  std::string command;            ///< free text for the manifest (e.g. the training command)
  std::filesystem::path figures;  ///< optional JSON file embedded as the manifest's "figures"
};

/// What export_model wrote.
struct ExportedModel {
  std::filesystem::path model, config, manifest;  ///< NAME.pt, NAME.yaml, NAME.json
  model::ShippedManifest info;
};

/// Exports `checkpoint` (written by save_checkpoint: last.pt, best.pt) to `out` (NAME.pt).
/// The exported file loads with model::load_trained_model and train::load_model, and
/// verified with model::load_shipped_model.
/// @throws ConfigError when `out` does not end in ".pt" or names the checkpoint itself;
///         IoError / FormatError for an unreadable checkpoint or figures file (naming it), or,
///         with `half`, a weight beyond float16's range (naming it).
ExportedModel export_model(const std::filesystem::path& checkpoint,
                           const std::filesystem::path& out,
                           const ExportModelOptions& options);

}  // namespace calibformer::train
