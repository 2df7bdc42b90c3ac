#include "calibformer/model/weights.h"

#include <cstring>

#include <c10/util/StringUtil.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"

namespace calibformer::model {
namespace fs = std::filesystem;

torch::serialize::InputArchive open_checkpoint(const fs::path& path) {
  if (!fs::exists(path)) throw IoError(c10::str("checkpoint '", path.string(), "' not found"));
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    throw FormatError(c10::str(path.string(), ": not a readable checkpoint (",
                               e.what_without_backtrace(), ")"));
  }
  return archive;
}

torch::Tensor read_checkpoint_tensor(torch::serialize::InputArchive& archive,
                                     const std::string& key, const fs::path& path) {
  torch::Tensor t;
  if (!archive.try_read(key, t)) {
    throw FormatError(c10::str(path.string(), ": not a calibformer checkpoint (no '", key, "')"));
  }
  return t;
}

torch::Tensor text_to_tensor(const std::string& text) {
  auto t = torch::empty({static_cast<int64_t>(text.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr<uint8_t>(), text.data(), text.size());
  return t;
}

std::string tensor_to_text(const torch::Tensor& t) {
  const auto c = t.contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()),
                     static_cast<size_t>(c.numel()));
}

config::CalibConfig read_checkpoint_config(torch::serialize::InputArchive& archive,
                                           const fs::path& path) {
  const auto t = read_checkpoint_tensor(archive, kCheckpointConfigKey, path);
  if (t.scalar_type() != torch::kUInt8 || t.dim() != 1) {
    throw FormatError(c10::str(path.string(), ": the embedded config is not a uint8 text tensor"));
  }
  return config::config_from_yaml(tensor_to_text(t), path.string() + " (embedded config)");
}

TrainedModel load_trained_model(const fs::path& path, const torch::Device& device) {
  auto archive = open_checkpoint(path);
  TrainedModel out;
  out.path = path;
  out.config = read_checkpoint_config(archive, path);
  out.net = CalibNet(out.config.model);
  torch::serialize::InputArchive model_archive;
  if (!archive.try_read(kCheckpointModelKey, model_archive)) {
    throw FormatError(c10::str(path.string(), ": checkpoint has no model"));
  }
  try {
    out.net->load(model_archive);
  } catch (const c10::Error& e) {
    throw FormatError(c10::str(path.string(), ": the weights do not fit the embedded config (",
                               e.what_without_backtrace(), ")"));
  }
  out.net->to(device);
  out.net->eval();
  return out;
}

}  // namespace calibformer::model
