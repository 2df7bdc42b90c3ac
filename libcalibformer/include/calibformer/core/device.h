#pragma once
/// @file Run-time device selection, thread count and allocator settings.
#include <optional>
#include <string>

#include <torch/types.h>

namespace calibformer::core {

/// Parses "cpu", "cuda" or "cuda:N".
/// @throws ConfigError for any other name, or "cuda" when no CUDA device is available.
torch::Device parse_device(const std::string& name);

/// Most threads accepted where the hardware has fewer.
inline constexpr int kMaxThreads = 256;

/// Sets LibTorch's intra-op thread count: `threads` when given, else the hardware's core count.
/// @throws ConfigError when threads <= 0 or above max(kMaxThreads, hardware threads).
/// @return the thread count in effect.
int set_num_threads(std::optional<int> threads);

/// Keeps freed CPU memory in the process for reuse (glibc: allocations up to 32 MiB come from the
/// heap instead of fresh mmap pages, and up to 1 GiB of free heap is kept), so tensors of a forward
/// pass reuse the pages of the last one instead of page-faulting every allocation. Measured on
/// the paper's network at batch 1, 2 threads: 464 ms -> 312 ms. Call once at program start; a
/// no-op on other C libraries.
void tune_allocator();

/// Whether LibTorch runs CPU convolutions through oneDNN (`--onednn on|off|auto`).
enum class OneDnn { kAuto, kOn, kOff };

/// Parses "auto", "on" or "off". @throws ConfigError naming --onednn for any other value.
OneDnn parse_onednn(const std::string& value);

/// Applies the choice and returns whether oneDNN is now in use. `kAuto` keeps it on LibTorch 1.x
/// and turns it off on 2.x: Debian's LibTorch 2.6 with its oneDNN 3.7.2 returns NaN from a CPU
/// convolution of the dense block in ~2 % of forward passes on an AVX-512 CPU (0 of 1200 with
/// oneDNN off; docs/architecture.md "LibTorch 2.x"). Only CPU convolutions are affected; CUDA
/// does not use oneDNN.
bool set_onednn(OneDnn choice);

}  // namespace calibformer::core
