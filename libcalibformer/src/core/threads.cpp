#include "calibformer/core/threads.h"

#include <algorithm>
#include <string>
#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "calibformer/core/error.h"

namespace calibformer::core {

int resolve_num_threads(std::optional<int> threads) {
  const int hardware = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  if (!threads) return hardware;
  // More threads than cores only adds switching; thousands exhaust the process' thread limit
  // (LibTorch then stalls creating its pool), so the count is capped.
  const int max = std::max(kMaxThreads, hardware);
  if (*threads <= 0 || *threads > max) {
    throw ConfigError("--threads " + std::to_string(*threads) + ": expected 1 to " +
                      std::to_string(max) + " (this machine has " + std::to_string(hardware) +
                      " hardware threads)");
  }
  return *threads;
}

void tune_allocator() {
#if defined(__GLIBC__)
  // A fixed threshold also stops glibc's dynamic threshold from sending big blocks back to mmap.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

}  // namespace calibformer::core
