// libFuzzer entry: pose JSON (calibformer::fuzz::pose_json).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::pose_json, data, size);
}
