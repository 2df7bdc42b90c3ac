#pragma once
/// @file A multi-threaded batch loader with bounded prefetch. Batch b of an epoch always holds
/// the same samples in the same order (a keyed shuffle of (seed, epoch)), whatever the number of
/// worker threads, so training is reproducible and resumable at any (epoch, batch).
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "calibformer/dataset/sample.h"

namespace calibformer::dataset {

struct LoaderOptions {
  int64_t batch_size = 8;
  int num_workers = 2;   ///< 0 = build batches on the calling thread
  int64_t prefetch = 4;  ///< batches built ahead of the consumer
  bool shuffle = true;
  bool drop_last = true;
  /// Optional shard of the sample order (data parallel): rank r of w takes every w-th batch.
  int rank = 0;
  int world_size = 1;
  /// @throws ConfigError naming the field.
  void validate() const;
};

/// The order of dataset indices of an epoch: a Fisher-Yates shuffle keyed on (seed, epoch).
std::vector<int64_t> epoch_order(size_t size, uint64_t seed, uint64_t epoch, bool shuffle);

class BatchLoader {
 public:
  BatchLoader(const SampleMaker* maker, LoaderOptions options);
  ~BatchLoader();
  BatchLoader(const BatchLoader&) = delete;
  BatchLoader& operator=(const BatchLoader&) = delete;

  /// Batches per epoch for this rank.
  int64_t batches_per_epoch() const;
  /// Starts (or restarts) an epoch at batch `first_batch` (for resuming mid-epoch).
  void start_epoch(uint64_t epoch, int64_t first_batch = 0);
  /// Next batch of the epoch, in order; false at the end of the epoch.
  /// Rethrows the error of a worker (naming the frame) on the consumer thread.
  bool next(Batch* batch);

 private:
  struct State;
  Batch build(int64_t batch) const;
  void stop_workers();
  void worker_loop();

  const SampleMaker* maker_;
  LoaderOptions options_;
  std::vector<int64_t> order_;
  uint64_t epoch_ = 0;
  std::unique_ptr<State> state_;
  std::vector<std::thread> workers_;
};

}  // namespace calibformer::dataset
