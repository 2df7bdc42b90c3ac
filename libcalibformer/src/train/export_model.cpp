#include "calibformer/train/export_model.h"

#include <utility>
#include <vector>

#include <c10/util/StringUtil.h>
#include <nlohmann/json.hpp>
#include <torch/serialize/output-archive.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/sha256.h"
#include "calibformer/train/checkpoint.h"

namespace calibformer::train {
namespace fs = std::filesystem;
namespace {

/// The network's floating-point weights and buffers as float16 (Module::to(kHalf) would also
/// convert the integer step counters of batch norm); each must stay finite (|w| <= 65504).
/// @throws FormatError naming the checkpoint and the first tensor that does not.
void to_half(model::CalibNet& net, const fs::path& checkpoint) {
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  for (const auto& p : net->named_parameters()) tensors.emplace_back(p.key(), p.value());
  for (const auto& b : net->named_buffers()) tensors.emplace_back(b.key(), b.value());
  torch::NoGradGuard no_grad;
  for (auto& [name, t] : tensors) {
    if (!t.is_floating_point()) continue;
    const torch::Tensor half = t.to(torch::kHalf);
    if (!torch::isfinite(half.to(torch::kFloat)).all().item<bool>()) {
      throw FormatError(c10::str(checkpoint.string(), ": weight '", name,
                                 "' exceeds float16's range (|w| > 65504), expected weights that "
                                 "fit; export with --no-half"));
    }
    t.set_data(half);
  }
}

/// The figures file's text, checked to be JSON. @throws IoError, FormatError naming the file.
std::string read_figures(const fs::path& path) {
  if (path.empty()) return "";
  const std::string text = core::read_file(path, core::kMaxSmallTextBytes, "figures");
  try {
    [[maybe_unused]] const auto parsed = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw FormatError(c10::str("--figures ", path.string(), ": not JSON (", e.what(), ")"));
  }
  return text;
}

/// @throws ConfigError for an output name that is not NAME.pt or is the checkpoint itself.
void check_output_name(const fs::path& checkpoint, const fs::path& out) {
  if (out.extension() != ".pt" || out.stem().empty()) {
    throw ConfigError(c10::str("--out ", out.string(), ": expected a file name NAME.pt"));
  }
  std::error_code ec;
  if (fs::exists(out) && fs::equivalent(out, checkpoint, ec)) {
    throw ConfigError(c10::str("--out ", out.string(),
                               ": is the checkpoint itself, expected "
                               "another file"));
  }
}
}  // namespace

ExportedModel export_model(const fs::path& checkpoint,
                           const fs::path& out,
                           const ExportModelOptions& options) {
  check_output_name(checkpoint, out);
  const std::string figures = read_figures(options.figures);
  LoadedModel src = load_model(checkpoint, torch::kCPU);
  if (options.half) to_half(src.net, checkpoint);

  ExportedModel done{out, model::shipped_config_path(out), model::shipped_manifest_path(out), {}};
  torch::serialize::OutputArchive archive, model_archive;
  src.net->save(model_archive);
  archive.write(model::kCheckpointModelKey, model_archive);
  archive.write(model::kCheckpointStateKey, state_to_tensor(src.state));
  archive.write(model::kCheckpointConfigKey, model::text_to_tensor(src.config_text));
  write_checkpoint_archive(out, archive);
  core::write_file_atomic(done.config, src.config_text);

  model::ShippedManifest& m = done.info;
  m.sha256 = core::sha256_file_hex(out);
  m.bytes = static_cast<std::uint64_t>(fs::file_size(out));
  m.dtype = options.half ? "float16" : "float32";
  m.source_checkpoint = checkpoint.string();
  m.step = src.state.step;
  m.command = options.command;
  m.figures_json = figures;
  model::write_shipped_manifest(done.manifest, m);
  return done;
}

}  // namespace calibformer::train
