// Fuzz target of the checkpoint reader (fuzz_targets.h); links calibformer::model.
#include <filesystem>

#include "calibformer/model/weights.h"

#include "fuzz_targets.h"
#include "target_util.h"

namespace calibformer::fuzz {
namespace fs = std::filesystem;

void checkpoint(const uint8_t* data, size_t size) {
  static const fs::path path = scratch_dir("checkpoint") / "x.pt";
  write_bytes(path, as_text(data, size));
  const bool valid = expect_calibformer_errors("validate_checkpoint_file",
                                               [&] { model::validate_checkpoint_file(path); });
  if (!valid) return;  // LibTorch never sees an archive that failed the check
  expect_calibformer_errors("open_checkpoint + read_checkpoint_config", [&] {
    auto archive = model::open_checkpoint(path);
    model::read_checkpoint_config(archive, path);
  });
}

}  // namespace calibformer::fuzz
