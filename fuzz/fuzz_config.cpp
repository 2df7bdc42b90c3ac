// libFuzzer entry: YAML configs with a base: chain (calibformer::fuzz::config).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::config, data, size);
}
