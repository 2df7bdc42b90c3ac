#pragma once
/// @file Checkpoints: model, optimiser, lr and schedule state, step, sampler position, RNG state
/// and the effective config, in one file written atomically (temporary + rename).
#include <cstdint>
#include <filesystem>
#include <string>

#include <torch/optim/adam.h>
#include <torch/serialize/output-archive.h>

#include "calibformer/config/calib_config.h"
#include "calibformer/model/calib_net.h"

namespace calibformer::train {

struct TrainState {
  int64_t step = 0;            ///< optimiser steps done
  int64_t epoch = 0;           ///< current epoch
  int64_t batch_in_epoch = 0;  ///< batches of `epoch` already consumed (sampler position)
  double lr = 0.0;  ///< learning rate in effect (torch::load of Adam does not restore it)
  double loss_scale = 65536.0;  ///< dynamic loss scale (mixed precision)
  double best_score = 1e30;     ///< best validation score so far (lower is better)
  double elapsed_s = 0.0;       ///< training wall time so far
};

/// Writes model (+ optimiser when given) and state. The CPU RNG state is saved too, and a
/// non-empty `metadata` text (e.g. adapt's adapt.json) under model::kCheckpointMetadataKey.
/// @throws IoError when the file cannot be written; the old file stays intact.
void save_checkpoint(const std::filesystem::path& path,
                     model::CalibNet& net,
                     torch::optim::Adam* optimizer,
                     const TrainState& state,
                     const config::CalibConfig& cfg,
                     const std::string& metadata = "");

/// Writes an archive to `path` atomically (temporary + rename), naming `path` and the cause
/// (errno) when a write fails. @throws IoError; the old file stays intact.
void write_checkpoint_archive(const std::filesystem::path& path,
                              torch::serialize::OutputArchive& archive);

/// The state entry (model::kCheckpointStateKey) as save_checkpoint writes it.
torch::Tensor state_to_tensor(const TrainState& state);

/// A model rebuilt from a checkpoint's own config.
struct LoadedModel {
  model::CalibNet net{nullptr};
  config::CalibConfig config;
  std::string config_text;  ///< the embedded config's YAML as stored
  TrainState state;
};

/// Loads config + model weights onto `device`, in eval mode, and the training state (inference
/// needs only model::load_trained_model).
/// @throws IoError (missing), FormatError (not a calibformer checkpoint, naming the path).
LoadedModel load_model(const std::filesystem::path& path, const torch::Device& device);

/// Restores optimiser state, lr and the CPU RNG into an existing training setup.
void load_training_state(const std::filesystem::path& path,
                         model::CalibNet& net,
                         torch::optim::Adam& optimizer,
                         TrainState* state);

}  // namespace calibformer::train
