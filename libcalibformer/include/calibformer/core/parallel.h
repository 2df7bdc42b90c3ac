#pragma once
/// @file A minimal parallel-for over [0, n) with std::thread. Work items are independent and each
/// writes only its own output, so results never depend on the thread count or on scheduling.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace calibformer::core {

/// Calls fn(i) for every i in [0, n) on `threads` threads (items handed out in chunks).
/// The first exception thrown by fn is rethrown on the calling thread. Where no further thread
/// can be started, the ones started and the calling thread do the work.
template <typename Fn>
void parallel_for(int64_t n, int threads, int64_t chunk, const Fn& fn) {
  chunk = std::max<int64_t>(1, chunk);
  const int64_t workers = std::max<int64_t>(1, std::min<int64_t>(threads, (n + chunk - 1) / chunk));
  if (workers <= 1) {
    for (int64_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int64_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&]() {
    try {
      for (;;) {
        const int64_t begin = next.fetch_add(chunk);
        if (begin >= n) return;
        for (int64_t i = begin; i < std::min(n, begin + chunk); ++i) fn(i);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next.store(n);
    }
  };
  std::vector<std::thread> pool;
  for (int64_t w = 1; w < workers; ++w) {
    try {
      pool.emplace_back(work);
    } catch (const std::system_error&) {
      break;
    }
  }
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace calibformer::core
