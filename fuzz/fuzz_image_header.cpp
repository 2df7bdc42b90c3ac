// libFuzzer entry: PNG header and image decoding (calibformer::fuzz::image_header).
#include "fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return calibformer::fuzz::run_or_trap(&calibformer::fuzz::image_header, data, size);
}
