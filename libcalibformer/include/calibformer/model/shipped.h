#pragma once
/// @file Shipped models (docs/models.md). A shipped model NAME.pt is a calibformer checkpoint
/// that holds the network's weights (float16 or float32), the step and the embedded config, and
/// nothing to resume training from. Beside it lie NAME.yaml, the embedded config's text exactly,
/// and NAME.json, its manifest: the sha256 and size of NAME.pt and where it came from. Loading
/// one verifies both before the network is built: a damaged or replaced copy, or a NAME.yaml
/// that is not what the network was trained with, is refused.
#include <cstdint>
#include <filesystem>
#include <string>

#include <torch/types.h>

#include "calibformer/model/weights.h"

namespace calibformer::model {

/// The name of the default shipped model: `calibrate` and `adapt` use MODELS_DIR/generalist.pt
/// when no --checkpoint is given.
inline constexpr const char* kDefaultShippedModel = "generalist";

/// NAME.yaml beside NAME.pt.
std::filesystem::path shipped_config_path(const std::filesystem::path& model);
/// NAME.json beside NAME.pt.
std::filesystem::path shipped_manifest_path(const std::filesystem::path& model);

/// A shipped model's manifest, NAME.json.
struct ShippedManifest {
  std::string sha256;             ///< of NAME.pt: 64 lowercase hex digits
  std::uint64_t bytes = 0;        ///< size of NAME.pt
  std::string dtype = "float16";  ///< how the weights are stored: "float16" or "float32"
  std::string source_checkpoint;  ///< the training checkpoint it was exported from
  int64_t step = 0;               ///< optimiser steps of that checkpoint
  std::string command;            ///< free text (e.g. the training command); may be empty
  std::string figures_json;       ///< a JSON value (e.g. measured errors); empty: null
};

/// Writes NAME.json atomically. @throws FormatError when figures_json is not JSON, IoError.
void write_shipped_manifest(const std::filesystem::path& path, const ShippedManifest& manifest);

/// Reads NAME.json. @throws IoError (missing), FormatError naming the file and the field.
ShippedManifest read_shipped_manifest(const std::filesystem::path& path);

/// A shipped model, verified and loaded.
struct ShippedModel {
  TrainedModel model;
  ShippedManifest manifest;
};

/// Checks a shipped model's files without building the network: NAME.pt's size and sha256
/// equal the manifest's. Returns the manifest.
/// @throws IoError when NAME.pt or NAME.json is missing; FormatError naming NAME.pt, the
///         expected (the manifest's) and the found size or hash.
ShippedManifest verify_shipped_files(const std::filesystem::path& model);

/// verify_shipped_files, then loads the network (model::load_trained_model: float16 weights
/// become float32) and checks that its embedded config equals NAME.yaml byte for byte.
/// @throws IoError (a file missing), FormatError (a hash, size or config that differs, naming
///         the files and what differs; or what load_trained_model refuses).
ShippedModel load_shipped_model(const std::filesystem::path& model, const torch::Device& device);

}  // namespace calibformer::model
