#include "calibformer/tensor/device.h"

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/version.h>

#include "calibformer/core/error.h"
#include "calibformer/core/threads.h"

namespace calibformer::tensor {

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
  const int n = core::resolve_num_threads(threads);
  at::set_num_threads(n);
  return n;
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

}  // namespace calibformer::tensor
