// libFuzzer entry: KITTI poses/NN.txt and times.txt (calibformer::fuzz::poses_times).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::poses_times, data, size);
}
