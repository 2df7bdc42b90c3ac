// libFuzzer entry: PCD and PLY scans (calibformer::fuzz::point_cloud).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::point_cloud, data, size);
}
