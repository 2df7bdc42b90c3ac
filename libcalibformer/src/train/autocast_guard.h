#pragma once
// Private: CUDA autocast on/off for a scope. The C++ autocast API changed in LibTorch 2.4
// (set_enabled(bool) -> set_autocast_enabled(device, bool)); this is the only place that knows.
#include <ATen/autocast_mode.h>
#include <torch/version.h>

namespace calibformer::train::detail {

class AutocastGuard {
 public:
  explicit AutocastGuard(bool enabled) : enabled_(enabled) {
    if (enabled_) set(true);
  }
  ~AutocastGuard() {
    if (enabled_) {
      set(false);
      at::autocast::clear_cache();
    }
  }
  AutocastGuard(const AutocastGuard&) = delete;
  AutocastGuard& operator=(const AutocastGuard&) = delete;

 private:
  static void set(bool on) {
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
    at::autocast::set_autocast_enabled(at::kCUDA, on);
#else
    at::autocast::set_enabled(on);
#endif
  }
  bool enabled_;
};

}  // namespace calibformer::train::detail
