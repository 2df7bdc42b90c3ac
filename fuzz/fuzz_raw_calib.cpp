// libFuzzer entry: KITTI raw calib folder (calibformer::fuzz::raw_calib).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::raw_calib, data, size);
}
