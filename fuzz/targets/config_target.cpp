// Fuzz target of the YAML config reader (fuzz_targets.h).
#include <array>
#include <filesystem>
#include <string>

#include "calibformer/config/config_io.h"

#include "fuzz_targets.h"
#include "target_util.h"

namespace calibformer::fuzz {
namespace fs = std::filesystem;

void config(const uint8_t* data, size_t size) {
  static const fs::path folder = scratch_dir("config");
  static const std::array<const char*, 3> kNames = {"a.yaml", "b.yaml", "c.yaml"};
  const std::string_view text = as_text(data, size);
  const auto files = split_files(text, kNames.size());
  for (size_t i = 0; i < kNames.size(); ++i) {
    if (i < files.size()) {
      write_bytes(folder / kNames[i], files[i]);
    } else {
      remove_file(folder / kNames[i]);
    }
  }
  expect_calibformer_errors("load_config(a.yaml)", [&] {
    // A loaded config is saved into every checkpoint and read back: it must round-trip.
    const std::string saved = config::config_to_yaml(config::load_config(folder / "a.yaml"));
    const std::string again = config::config_to_yaml(config::config_from_yaml(saved, "saved"));
    expect_result(saved == again, "load_config(a.yaml)",
                  "config_to_yaml does not round-trip:\n" + saved + "---\n" + again);
  });
  expect_calibformer_errors("config_from_yaml",
                            [&] { config::config_from_yaml(std::string(text), "fuzz input"); });
}

}  // namespace calibformer::fuzz
