#include "calibformer/train/checkpoint.h"

#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>

#include <ATen/CPUGeneratorImpl.h>
#include <c10/util/StringUtil.h>
#include <torch/serialize.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/model/weights.h"

namespace calibformer::train {
namespace fs = std::filesystem;
namespace {
constexpr int64_t kFormatVersion = 1;
}  // namespace

torch::Tensor state_to_tensor(const TrainState& s) {
  return torch::tensor({static_cast<double>(s.step), static_cast<double>(s.epoch),
                        static_cast<double>(s.batch_in_epoch), s.lr, s.loss_scale, s.best_score,
                        s.elapsed_s, static_cast<double>(kFormatVersion)},
                       torch::kFloat64);
}

namespace {
TrainState state_from(const torch::Tensor& t, const fs::path& path) {
  if (t.numel() != 8 || t[7].item<double>() != static_cast<double>(kFormatVersion)) {
    throw FormatError(c10::str(path.string(), ": unsupported checkpoint state (format version)"));
  }
  TrainState s;
  s.step = static_cast<int64_t>(t[0].item<double>());
  s.epoch = static_cast<int64_t>(t[1].item<double>());
  s.batch_in_epoch = static_cast<int64_t>(t[2].item<double>());
  s.lr = t[3].item<double>();
  s.loss_scale = t[4].item<double>();
  s.best_score = t[5].item<double>();
  s.elapsed_s = t[6].item<double>();
  return s;
}

/// The key of `p` in an optimizer's state map: LibTorch 1.x keys it by the address of p's
/// TensorImpl written as text, 2.x by the address itself; both are served.
template <typename Map>
typename Map::key_type state_key(const torch::Tensor& p) {
  using Key = typename Map::key_type;
  if constexpr (std::is_same_v<Key, std::string>) {
    std::ostringstream text;  // as c10::guts::to_string writes a pointer
    text << p.unsafeGetTensorImpl();
    return text.str();
  } else {
    return static_cast<Key>(p.unsafeGetTensorImpl());
  }
}

/// Refuses Adam moments whose shapes differ from their parameters': Optimizer::load takes the
/// file's tensors as they are, and a mismatch would only surface at the first step, unnamed.
void check_adam_state(torch::optim::Adam& optimizer, const fs::path& path) {
  auto& states = optimizer.state();
  int64_t index = 0;
  for (const auto& group : optimizer.param_groups()) {
    for (const auto& p : group.params()) {
      const auto found = states.find(state_key<std::decay_t<decltype(states)>>(p));
      if (found != states.end()) {
        const auto& s = static_cast<const torch::optim::AdamParamState&>(*found->second);
        for (const auto& moment : {s.exp_avg(), s.exp_avg_sq(), s.max_exp_avg_sq()}) {
          if (moment.defined() && moment.sizes() != p.sizes()) {
            throw FormatError(c10::str(path.string(), ": optimizer state of parameter ", index,
                                       " has shape ", moment.sizes(), ", expected ", p.sizes(),
                                       " (the checkpoint's optimizer does not fit its model)"));
          }
        }
      }
      ++index;
    }
  }
}

}  // namespace

void write_checkpoint_archive(const fs::path& path, torch::serialize::OutputArchive& archive) {
  core::write_atomic_with(path, [&](const fs::path& tmp) {
    // Written through core::FileWriter, so a full disk or a size limit is reported with its
    // cause and the checkpoint's name (LibTorch's own file writer only says "write failed").
    // A failed write is remembered and the rest of the archive discarded, but reported to
    // LibTorch as written: its writer throws from its destructor (std::terminate) when a write
    // comes up short.
    core::FileWriter out(tmp, path);
    std::optional<IoError> failure;
    const auto write = [&](const void* data, size_t n) -> size_t {
      if (failure) return n;
      try {
        out.write(data, n);
      } catch (const IoError& e) {
        failure = e;
      }
      return n;
    };
    try {
      archive.save_to(write);
    } catch (const c10::Error& e) {
      if (failure) throw *failure;
      throw IoError(
          c10::str("cannot write checkpoint '", path.string(), "': ", e.what_without_backtrace()));
    }
    if (failure) throw *failure;
    out.close();
  });
}

void save_checkpoint(const fs::path& path,
                     model::CalibNet& net,
                     torch::optim::Adam* optimizer,
                     const TrainState& state,
                     const config::CalibConfig& cfg,
                     const std::string& metadata) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model_archive;
  net->save(model_archive);
  archive.write(model::kCheckpointModelKey, model_archive);
  if (optimizer) {
    torch::serialize::OutputArchive optim_archive;
    optimizer->save(optim_archive);
    archive.write("optimizer", optim_archive);
  }
  archive.write(model::kCheckpointStateKey, state_to_tensor(state));
  archive.write(model::kCheckpointConfigKey, model::text_to_tensor(config::config_to_yaml(cfg)));
  if (!metadata.empty()) {
    archive.write(model::kCheckpointMetadataKey, model::text_to_tensor(metadata));
  }
  archive.write("cpu_rng_state", at::detail::getDefaultCPUGenerator().get_state());
  write_checkpoint_archive(path, archive);
}

LoadedModel load_model(const fs::path& path, const torch::Device& device) {
  auto trained = model::load_trained_model(path, device);
  auto archive = model::open_checkpoint(path);
  LoadedModel out;
  out.net = trained.net;
  out.config = std::move(trained.config);
  out.config_text = std::move(trained.config_text);
  out.state =
      state_from(model::read_checkpoint_tensor(archive, model::kCheckpointStateKey, path), path);
  return out;
}

void load_training_state(const fs::path& path,
                         model::CalibNet& net,
                         torch::optim::Adam& optimizer,
                         TrainState* state) {
  auto archive = model::open_checkpoint(path);
  torch::serialize::InputArchive model_archive, optim_archive;
  if (!archive.try_read(model::kCheckpointModelKey, model_archive) ||
      !archive.try_read("optimizer", optim_archive)) {
    throw FormatError(c10::str(path.string(), ": checkpoint lacks model or optimizer state"));
  }
  model::load_checkpoint_weights(net, model_archive, path);
  optimizer.load(optim_archive);
  check_adam_state(optimizer, path);
  *state =
      state_from(model::read_checkpoint_tensor(archive, model::kCheckpointStateKey, path), path);
  for (auto& group : optimizer.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(state->lr);
  }
  at::Generator generator = at::detail::getDefaultCPUGenerator();  // shares the global state
  std::lock_guard<std::mutex> lock(generator.mutex());
  generator.set_state(model::read_checkpoint_tensor(archive, "cpu_rng_state", path));
}

}  // namespace calibformer::train
