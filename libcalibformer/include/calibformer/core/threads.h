#pragma once
/// @file Thread count and allocator settings that need no LibTorch.
#include <optional>

namespace calibformer::core {

/// Most threads accepted where the hardware has fewer.
inline constexpr int kMaxThreads = 256;

/// The thread count a command uses: `threads` when given, else the hardware's core count.
/// @throws ConfigError naming --threads when threads <= 0 or above max(kMaxThreads, hardware
/// threads).
int resolve_num_threads(std::optional<int> threads);

/// Keeps freed CPU memory in the process for reuse (glibc: allocations up to 32 MiB come from the
/// heap instead of fresh mmap pages, and up to 1 GiB of free heap is kept), so tensors of a forward
/// pass reuse the pages of the last one instead of page-faulting every allocation. Measured on
/// the paper's network at batch 1, 2 threads: 464 ms -> 312 ms. Call once at program start; a
/// no-op on other C libraries.
void tune_allocator();

}  // namespace calibformer::core
