#include "calibformer/core/device.h"

#include <algorithm>
#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/version.h>

#include "calibformer/core/error.h"

namespace calibformer::core {

torch::Device parse_device(const std::string& name) {
  if (name == "cpu") return torch::Device(torch::kCPU);
  if (name.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available()) {
      throw ConfigError("--device " + name + ": CUDA is not available in this build or machine");
    }
    try {
      return torch::Device(name);
    } catch (const c10::Error&) {
      throw ConfigError("--device " + name + ": expected cuda or cuda:N");
    }
  }
  throw ConfigError("--device " + name + ": expected cpu, cuda or cuda:N");
}

int set_num_threads(std::optional<int> threads) {
  const int hardware = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  int n = hardware;
  if (threads) {
    // More threads than cores only adds switching; thousands exhaust the process' thread limit
    // (LibTorch then stalls creating its pool), so the count is capped.
    const int max = std::max(kMaxThreads, hardware);
    if (*threads <= 0 || *threads > max) {
      throw ConfigError("--threads " + std::to_string(*threads) + ": expected 1 to " +
                        std::to_string(max) + " (this machine has " + std::to_string(hardware) +
                        " hardware threads)");
    }
    n = *threads;
  }
  at::set_num_threads(n);
  return n;
}

void tune_allocator() {
#if defined(__GLIBC__)
  // A fixed threshold also stops glibc's dynamic threshold from sending big blocks back to mmap.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

OneDnn parse_onednn(const std::string& value) {
  if (value == "auto") return OneDnn::kAuto;
  if (value == "on") return OneDnn::kOn;
  if (value == "off") return OneDnn::kOff;
  throw ConfigError("--onednn " + value + ": expected auto, on or off");
}

bool set_onednn(OneDnn choice) {
  bool on = choice == OneDnn::kOn;
  if (choice == OneDnn::kAuto) on = TORCH_VERSION_MAJOR < 2;
  at::globalContext().setUserEnabledMkldnn(on);
  return on;
}

}  // namespace calibformer::core
