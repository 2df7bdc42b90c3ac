#pragma once
/// @file Run-time device selection and LibTorch's thread count and oneDNN use.
#include <optional>
#include <string>

#include <torch/types.h>

namespace calibformer::tensor {

/// Parses "cpu", "cuda" or "cuda:N".
/// @throws ConfigError for any other name, or "cuda" when no CUDA device is available.
torch::Device parse_device(const std::string& name);

/// core::resolve_num_threads, then sets LibTorch's intra-op thread count to it.
/// @throws ConfigError as resolve_num_threads does. @return the thread count in effect.
int set_num_threads(std::optional<int> threads);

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

}  // namespace calibformer::tensor
