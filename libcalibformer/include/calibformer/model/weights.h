#pragma once
/// @file Loading a trained network for inference from a calibformer checkpoint (written by
/// train::save_checkpoint): the embedded config, the step and the weights. No optimiser state is
/// read, so inference (eval, calibrate) never links the trainer. The archive helpers are shared
/// with train's checkpoint code, which reads the same file.
#include <cstdint>
#include <filesystem>
#include <string>

#include <torch/serialize/input-archive.h>

#include "calibformer/config/calib_config.h"
#include "calibformer/model/calib_net.h"

namespace calibformer::model {

/// Archive entries of a calibformer checkpoint.
inline constexpr const char* kCheckpointModelKey = "model";
inline constexpr const char* kCheckpointConfigKey = "calibformer_config";
inline constexpr const char* kCheckpointStateKey = "calibformer_state";

/// A network rebuilt from a checkpoint's own config, in eval mode on its device.
struct TrainedModel {
  CalibNet net{nullptr};
  config::CalibConfig config;
  std::filesystem::path path;
};

/// Loads config + weights onto `device`, in eval mode.
/// @throws IoError (missing), FormatError (not a calibformer checkpoint, naming the path).
TrainedModel load_trained_model(const std::filesystem::path& path, const torch::Device& device);

/// Checks a checkpoint file before LibTorch reads it (docs/reliability.md): the ZIP structure
/// (core::check_zip_archive), one top folder holding data.pkl (at most 64 MiB) and version.
/// Builds nothing. @throws IoError (missing), FormatError naming the path and what is wrong.
void validate_checkpoint_file(const std::filesystem::path& path);

/// Opens a checkpoint archive after validate_checkpoint_file.
/// @throws IoError (missing), FormatError (unreadable).
torch::serialize::InputArchive open_checkpoint(const std::filesystem::path& path);
/// Reads one tensor entry. @throws FormatError naming the path and the missing key.
torch::Tensor read_checkpoint_tensor(torch::serialize::InputArchive& archive,
                                     const std::string& key, const std::filesystem::path& path);
/// The config YAML a checkpoint carries as a uint8 tensor, and back.
torch::Tensor text_to_tensor(const std::string& text);
std::string tensor_to_text(const torch::Tensor& t);
/// The effective config embedded in a checkpoint (at most core::kMaxSmallTextBytes of YAML),
/// parsed and validated before any network is built. @throws FormatError.
config::CalibConfig read_checkpoint_config(torch::serialize::InputArchive& archive,
                                           const std::filesystem::path& path);
/// Loads `net`'s parameters and buffers from a checkpoint's model archive. LibTorch's
/// Module::load takes each tensor's shape from the file (it rebinds the parameter), so this
/// checks afterwards that every parameter and buffer kept the name, shape and dtype the config
/// built, and lies inside its storage. @throws FormatError naming the path and the entry.
void load_checkpoint_weights(CalibNet& net, torch::serialize::InputArchive& model_archive,
                             const std::filesystem::path& path);

}  // namespace calibformer::model
