// libFuzzer entry: KITTI and nuScenes scans (calibformer::fuzz::velodyne).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::velodyne, data, size);
}
