#pragma once
/// @file Run-time device selection and thread count.
#include <optional>
#include <string>

#include <torch/types.h>

namespace calibformer::core {

/// Parses "cpu", "cuda" or "cuda:N".
/// @throws ConfigError for any other name, or "cuda" when no CUDA device is available.
torch::Device parse_device(const std::string& name);

/// Sets LibTorch's intra-op thread count: `threads` when given, else the hardware's core count.
/// @throws ConfigError when threads <= 0.
/// @return the thread count in effect.
int set_num_threads(std::optional<int> threads);

}  // namespace calibformer::core
