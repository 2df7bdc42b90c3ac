// core::parallel_for: every item once, the same output on any thread count, errors rethrown.
#include "calibformer/core/parallel.h"

#include <atomic>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace calibformer {
namespace {

std::vector<int64_t> squares(int64_t n, int threads, int64_t chunk) {
  std::vector<int64_t> out(static_cast<size_t>(n), -1);
  core::parallel_for(n, threads, chunk, [&](int64_t i) { out[static_cast<size_t>(i)] = i * i; });
  return out;
}

TEST(ParallelForTest, EveryItemRunsOnceWhateverTheThreadsAndChunks) {
  const std::vector<int64_t> serial = squares(1001, 1, 1);
  for (int threads : {2, 3, 8}) {
    for (int64_t chunk : {0, 1, 7, 5000}) {
      EXPECT_EQ(squares(1001, threads, chunk), serial) << threads << " threads, chunk " << chunk;
    }
  }
  std::atomic<int> calls{0};
  core::parallel_for(100, 4, 3, [&](int64_t) { ++calls; });
  EXPECT_EQ(calls.load(), 100);
}

TEST(ParallelForTest, NoItemsCallNothing) {
  bool called = false;
  core::parallel_for(0, 4, 1, [&](int64_t) { called = true; });
  EXPECT_FALSE(called);
}

TEST(ParallelForTest, TheFirstErrorReachesTheCaller) {
  const auto run = [](int threads) {
    core::parallel_for(50, threads, 1, [](int64_t i) {
      if (i == 17) throw std::runtime_error("item 17");
    });
  };
  for (int threads : {1, 4}) {
    try {
      run(threads);
      ADD_FAILURE() << "no error on " << threads << " threads";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 17");
    }
  }
}

}  // namespace
}  // namespace calibformer
