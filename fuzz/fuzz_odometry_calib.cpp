// libFuzzer entry: KITTI odometry calib.txt (calibformer::fuzz::odometry_calib).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::odometry_calib, data, size);
}
