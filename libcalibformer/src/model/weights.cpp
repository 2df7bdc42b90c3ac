#include "calibformer/model/weights.h"

#include <c10/util/StringUtil.h>
#include <cstring>
#include <utility>
#include <vector>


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
    throw FormatError(c10::str(path.string(), ": not a readable checkpoint (",
                               e.what_without_backtrace(), ")"));
  } catch (const std::exception& e) {
    // TorchScript reports a corrupt code/ entry as torch::jit::ErrorReport, not as c10::Error.
    const std::string what = e.what();
    throw FormatError(c10::str(path.string(), ": not a readable checkpoint (",
                               what.substr(0, what.find('\n')), ")"));
  }
  return archive;
}

torch::Tensor read_checkpoint_tensor(torch::serialize::InputArchive& archive,
                                     const std::string& key, const fs::path& path) {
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

config::CalibConfig read_checkpoint_config(torch::serialize::InputArchive& archive,
                                           const fs::path& path) {
  const auto t = read_checkpoint_tensor(archive, kCheckpointConfigKey, path);
  if (t.scalar_type() != torch::kUInt8 || t.dim() != 1 || !t.device().is_cpu()) {
    throw FormatError(c10::str(path.string(), ": the embedded config is not a uint8 text tensor"));
  }
  if (static_cast<std::uintmax_t>(t.numel()) > core::kMaxSmallTextBytes) {
    throw FormatError(c10::str(path.string(), ": the embedded config is ", t.numel(),
                               " bytes, expected at most ", core::kMaxSmallTextBytes));
  }
  const std::string origin = path.string() + " (embedded config)";
  auto cfg = config::config_from_yaml(tensor_to_text(t), origin);
  try {
    cfg.validate();
  } catch (const ConfigError& e) {
    throw FormatError(c10::str(origin, ": ", e.what()));
  }
  return cfg;
}

void load_checkpoint_weights(CalibNet& net, torch::serialize::InputArchive& model_archive,
                             const fs::path& path) {
  // Module::load rebinds each tensor in place, so the expected shapes are copied, not kept.
  const auto named_tensors = [&net] {
    std::vector<std::pair<std::string, torch::Tensor>> out;
    for (const auto& p : net->named_parameters()) out.emplace_back(p.key(), p.value());
    for (const auto& b : net->named_buffers()) out.emplace_back(b.key(), b.value());
    return out;
  };
  struct Expected {
    std::string name;
    std::vector<int64_t> sizes;
    torch::Dtype dtype;
  };
  std::vector<Expected> expected;
  for (const auto& [name, t] : named_tensors()) {
    expected.push_back({name, t.sizes().vec(), t.scalar_type()});
  }
  try {
    net->load(model_archive);
  } catch (const c10::Error& e) {
    throw FormatError(c10::str(path.string(), ": the weights do not fit the embedded config (",
                               e.what_without_backtrace(), ")"));
  }
  const auto loaded = named_tensors();
  if (loaded.size() != expected.size()) {
    throw FormatError(c10::str(path.string(), ": ", loaded.size(), " weight tensors, expected ",
                               expected.size()));
  }
  for (size_t i = 0; i < loaded.size(); ++i) {
    const auto& [name, t] = loaded[i];
    const auto& want = expected[i];
    if (name != want.name || !t.defined() || t.sizes().vec() != want.sizes ||
        t.scalar_type() != want.dtype) {
      throw FormatError(c10::str(
          path.string(), ": the weights do not fit the embedded config (entry '", want.name,
          "' is ", t.defined() ? c10::str(t.scalar_type(), " ", t.sizes()) : std::string("absent"),
          ", expected ", want.dtype, " ", c10::IntArrayRef(want.sizes), ")"));
    }
    require_inside_storage(t, c10::str("weight '", name, "'"), path);
    if (t.is_floating_point() && !torch::isfinite(t).all().item<bool>()) {
      throw FormatError(c10::str(path.string(), ": weight '", name,
                                 "' holds NaN or infinite values, expected finite weights (a "
                                 "training run that diverged?)"));
    }
  }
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
  load_checkpoint_weights(out.net, model_archive, path);
  out.net->to(device);
  out.net->eval();
  return out;
}

}  // namespace calibformer::model
