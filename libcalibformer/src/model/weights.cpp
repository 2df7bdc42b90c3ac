#include "calibformer/model/weights.h"

#include <cstring>
#include <utility>
#include <vector>

#include <c10/util/StringUtil.h>
#include <torch/nn/module.h>

#include "calibformer/config/config_io.h"
#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/zip_check.h"

namespace calibformer::model {
namespace fs = std::filesystem;
namespace {
/// Largest pickle (the archive's object tree; the tensors' bytes are separate entries) [bytes].
constexpr std::uint64_t kMaxPickleBytes = std::uint64_t{64} << 20;

/// LibTorch's unpickler takes a tensor's offset, sizes and strides from the file without
/// checking them against its storage: true when every element lies inside the storage.
bool tensor_fits_storage(const torch::Tensor& t) {
  if (!t.has_storage() || t.storage_offset() < 0) return false;
  if (t.numel() == 0) return true;
  int64_t last = t.storage_offset();  // index of the last element
  for (int64_t d = 0; d < t.dim(); ++d) {
    int64_t span = 0;
    if (t.stride(d) < 0 || __builtin_mul_overflow(t.size(d) - 1, t.stride(d), &span) ||
        __builtin_add_overflow(last, span, &last)) {
      return false;
    }
  }
  int64_t bytes = 0;
  return !__builtin_mul_overflow(last + 1, static_cast<int64_t>(t.element_size()), &bytes) &&
         static_cast<uint64_t>(bytes) <= t.storage().nbytes();
}

/// @throws FormatError naming the path and `what` when t does not lie inside its storage.
void require_inside_storage(const torch::Tensor& t, const std::string& what, const fs::path& path) {
  if (tensor_fits_storage(t)) return;
  throw FormatError(c10::str(path.string(), ": ", what, " claims sizes ", t.sizes(), ", strides ",
                             t.strides(), " at offset ", t.storage_offset(), " in a storage of ",
                             t.has_storage() ? t.storage().nbytes() : 0,
                             " bytes, expected a tensor inside its storage"));
}

/// One tensor of a module (a parameter or a buffer) and what the file holds for it.
struct StoredTensor {
  std::string name;      ///< dotted, as named_parameters() names it
  torch::Tensor target;  ///< the module's tensor
  torch::Tensor stored;  ///< the file's; undefined when the entry is absent
};

/// Reads a module's entries as Module::save wrote them (its own parameters and buffers, then
/// each child in a nested archive of its name), without binding anything yet.
void read_module_entries(torch::nn::Module& module,
                         torch::serialize::InputArchive& archive,
                         const std::string& prefix,
                         const fs::path& path,
                         std::vector<StoredTensor>* out) {
  const auto read = [&](const std::string& key, const torch::Tensor& target, bool is_buffer) {
    StoredTensor e{prefix + key, target, {}};
    try {
      archive.try_read(key, e.stored, is_buffer);
    } catch (const c10::Error& err) {
      throw FormatError(c10::str(path.string(), ": entry '", e.name, "' is not a tensor (",
                                 err.what_without_backtrace(), ")"));
    }
    out->push_back(std::move(e));
  };
  for (const auto& p : module.named_parameters(/*recurse=*/false)) read(p.key(), p.value(), false);
  for (const auto& b : module.named_buffers(/*recurse=*/false)) read(b.key(), b.value(), true);
  for (const auto& child : module.named_children()) {
    if (!child.value()->is_serializable()) continue;
    torch::serialize::InputArchive child_archive;
    if (!archive.try_read(child.key(), child_archive)) {
      throw FormatError(c10::str(path.string(), ": the weights do not fit the embedded config ",
                                 "(entry '", prefix, child.key(), "' is absent)"));
    }
    read_module_entries(*child.value(), child_archive, prefix + child.key() + ".", path, out);
  }
}

/// The file's tensor for `e.target`, checked: inside its storage, the target's shape, its dtype
/// (float16 for a float32 target is cast: shipped models store half weights) and finite.
/// @throws FormatError naming the path and the entry.
torch::Tensor checked_weight(const StoredTensor& e, const fs::path& path) {
  const torch::Tensor& t = e.stored;
  if (t.defined()) require_inside_storage(t, c10::str("weight '", e.name, "'"), path);
  const bool half_for_float =
      t.defined() && t.scalar_type() == torch::kHalf && e.target.scalar_type() == torch::kFloat;
  if (!t.defined() || t.sizes() != e.target.sizes() ||
      (t.scalar_type() != e.target.scalar_type() && !half_for_float)) {
    throw FormatError(c10::str(
        path.string(), ": the weights do not fit the embedded config (entry '", e.name, "' is ",
        t.defined() ? c10::str(t.scalar_type(), " ", t.sizes()) : std::string("absent"),
        ", expected ", e.target.scalar_type(), " ", e.target.sizes(), ")"));
  }
  const torch::Tensor value = half_for_float ? t.to(torch::kFloat) : t;
  if (value.is_floating_point() && !torch::isfinite(value).all().item<bool>()) {
    throw FormatError(c10::str(path.string(), ": weight '", e.name,
                               "' holds NaN or infinite values, expected finite weights (a "
                               "training run that diverged?)"));
  }
  return value;
}
}  // namespace

void validate_checkpoint_file(const fs::path& path) {
  if (!fs::exists(path)) throw IoError(c10::str("checkpoint '", path.string(), "' not found"));
  if (!fs::is_regular_file(path)) {
    throw IoError(c10::str("checkpoint '", path.string(), "' is not a file"));
  }
  const auto entries = core::check_zip_archive(path);
  const std::string& first = entries.front().name;
  const auto slash = first.find('/');
  if (slash == std::string::npos || slash == 0) {
    throw FormatError(c10::str(path.string(), ": not a LibTorch archive (entry '", first,
                               "' is not inside a top folder)"));
  }
  const std::string top = first.substr(0, slash + 1);
  bool has_data = false, has_version = false;
  for (const auto& e : entries) {
    if (e.name.compare(0, top.size(), top) != 0) {
      throw FormatError(c10::str(path.string(), ": not a LibTorch archive (entries under both '",
                                 top, "' and '", e.name, "')"));
    }
    const std::string rest = e.name.substr(top.size());
    if (rest == "data.pkl") {
      has_data = true;
      if (e.size > kMaxPickleBytes) {
        throw FormatError(c10::str(path.string(), ": data.pkl is ", e.size,
                                   " bytes, expected at most ", kMaxPickleBytes));
      }
    }
    if (rest == "version") has_version = true;
  }
  if (!has_data || !has_version) {
    throw FormatError(c10::str(path.string(), ": not a LibTorch archive (no '", top,
                               has_data ? "version" : "data.pkl", "' entry)"));
  }
}

torch::serialize::InputArchive open_checkpoint(const fs::path& path) {
  validate_checkpoint_file(path);
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    throw FormatError(
        c10::str(path.string(), ": not a readable checkpoint (", e.what_without_backtrace(), ")"));
  } catch (const std::exception& e) {
    // TorchScript reports a corrupt code/ entry as torch::jit::ErrorReport, not as c10::Error.
    const std::string what = e.what();
    throw FormatError(c10::str(path.string(), ": not a readable checkpoint (",
                               what.substr(0, what.find('\n')), ")"));
  }
  return archive;
}

torch::Tensor read_checkpoint_tensor(torch::serialize::InputArchive& archive,
                                     const std::string& key,
                                     const fs::path& path) {
  torch::Tensor t;
  bool found = false;
  try {
    found = archive.try_read(key, t);
  } catch (const c10::Error& e) {
    throw FormatError(c10::str(path.string(), ": entry '", key, "' is not a tensor (",
                               e.what_without_backtrace(), ")"));
  }
  if (!found || !t.defined()) {
    throw FormatError(c10::str(path.string(), ": not a calibformer checkpoint (no '", key, "')"));
  }
  require_inside_storage(t, c10::str("entry '", key, "'"), path);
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

std::string read_checkpoint_config_text(torch::serialize::InputArchive& archive,
                                        const fs::path& path) {
  const auto t = read_checkpoint_tensor(archive, kCheckpointConfigKey, path);
  if (t.scalar_type() != torch::kUInt8 || t.dim() != 1 || !t.device().is_cpu()) {
    throw FormatError(c10::str(path.string(), ": the embedded config is not a uint8 text tensor"));
  }
  if (static_cast<std::uintmax_t>(t.numel()) > core::kMaxSmallTextBytes) {
    throw FormatError(c10::str(path.string(), ": the embedded config is ", t.numel(),
                               " bytes, expected at most ", core::kMaxSmallTextBytes));
  }
  return tensor_to_text(t);
}

config::CalibConfig parse_checkpoint_config(const std::string& text, const fs::path& path) {
  const std::string origin = path.string() + " (embedded config)";
  auto cfg = config::config_from_yaml(text, origin);
  try {
    cfg.validate();
  } catch (const ConfigError& e) {
    throw FormatError(c10::str(origin, ": ", e.what()));
  }
  return cfg;
}

config::CalibConfig read_checkpoint_config(torch::serialize::InputArchive& archive,
                                           const fs::path& path) {
  return parse_checkpoint_config(read_checkpoint_config_text(archive, path), path);
}

void load_checkpoint_weights(CalibNet& net,
                             torch::serialize::InputArchive& model_archive,
                             const fs::path& path) {
  std::vector<StoredTensor> entries;
  read_module_entries(*net, model_archive, "", path, &entries);
  torch::NoGradGuard no_grad;
  for (const auto& e : entries) e.target.copy_(checked_weight(e, path));
}

TrainedModel load_trained_model(const fs::path& path, const torch::Device& device) {
  auto archive = open_checkpoint(path);
  TrainedModel out;
  out.path = path;
  out.config_text = read_checkpoint_config_text(archive, path);
  out.config = parse_checkpoint_config(out.config_text, path);
  out.net = CalibNet(out.config.model);
  torch::serialize::InputArchive model_archive;
  if (!archive.try_read(kCheckpointModelKey, model_archive)) {
    throw FormatError(c10::str(path.string(), ": checkpoint has no model"));
  }
  load_checkpoint_weights(out.net, model_archive, path);
  out.net->to(device);
  out.net->eval();
  return out;
}

}  // namespace calibformer::model
