// libFuzzer entry: camera calib (calibformer::fuzz::camera_calib).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::camera_calib, data, size);
}
