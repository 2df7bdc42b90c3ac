// libFuzzer entry: KITTI object calib (calibformer::fuzz::object_calib).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::object_calib, data, size);
}
