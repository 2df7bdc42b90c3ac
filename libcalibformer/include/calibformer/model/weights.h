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
/// Optional text about the run (adapt writes its adapt.json here); absent in most checkpoints.
inline constexpr const char* kCheckpointMetadataKey = "calibformer_metadata";

/// A network rebuilt from a checkpoint's own config, in eval mode on its device.
struct TrainedModel {
  CalibNet net{nullptr};
  config::CalibConfig config;
  std::string config_text;  ///< the embedded config's YAML as stored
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
                                     const std::string& key,
                                     const std::filesystem::path& path);
/// The config YAML a checkpoint carries as a uint8 tensor, and back.
torch::Tensor text_to_tensor(const std::string& text);
std::string tensor_to_text(const torch::Tensor& t);
/// The YAML text of the config embedded in a checkpoint (at most core::kMaxSmallTextBytes), as
/// stored. @throws FormatError.
std::string read_checkpoint_config_text(torch::serialize::InputArchive& archive,
                                        const std::filesystem::path& path);
/// Parses and validates an embedded config's text; errors name `path` (embedded config).
/// @throws FormatError.
config::CalibConfig parse_checkpoint_config(const std::string& text,
                                            const std::filesystem::path& path);
/// The effective config embedded in a checkpoint, parsed and validated before any network is
/// built. @throws FormatError.
config::CalibConfig read_checkpoint_config(torch::serialize::InputArchive& archive,
                                           const std::filesystem::path& path);
/// Loads `net`'s parameters and buffers from a checkpoint's model archive (the layout
/// Module::save writes). Every file tensor is checked before it is read (it must lie inside its
/// storage, LibTorch's unpickler does not check that), must have its parameter's name and
/// shape, and its dtype: a float16 tensor for a float32 parameter (a shipped model,
/// docs/models.md) is accepted and cast to float32, any other dtype mismatch is refused. Values
/// are copied into the existing tensors, so an optimiser holding them stays bound.
/// @throws FormatError naming the path and the entry (absent, other shape or dtype, NaN/Inf).
void load_checkpoint_weights(CalibNet& net,
                             torch::serialize::InputArchive& model_archive,
                             const std::filesystem::path& path);

}  // namespace calibformer::model
