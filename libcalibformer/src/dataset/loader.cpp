#include "calibformer/dataset/loader.h"

#include <exception>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"
#include "calibformer/core/keyed_rng.h"

namespace calibformer::dataset {

void LoaderOptions::validate() const {
  const auto check = [](bool ok, const char* field, int64_t v, const char* expected) {
    if (!ok) throw ConfigError(c10::str("loader.", field, " = ", v, ", expected ", expected));
  };
  check(batch_size > 0, "batch_size", batch_size, "> 0");
  check(num_workers >= 0, "num_workers", num_workers, ">= 0");
  check(prefetch > 0, "prefetch", prefetch, "> 0");
  check(world_size > 0, "world_size", world_size, "> 0");
  check(rank >= 0 && rank < world_size, "rank", rank, "in [0, world_size)");
}

std::vector<int64_t> epoch_order(size_t size, uint64_t seed, uint64_t epoch, bool shuffle) {
  std::vector<int64_t> order(size);
  for (size_t i = 0; i < size; ++i) order[i] = static_cast<int64_t>(i);
  if (!shuffle) return order;
  core::KeyedRng rng(seed, {epoch, 0x5348554646ULL});  // "SHUFF"
  for (size_t i = size; i > 1; --i) std::swap(order[i - 1], order[rng.uniform_index(i)]);
  return order;
}

struct BatchLoader::State {
  std::mutex mutex;
  std::condition_variable cv;
  std::map<int64_t, Batch> ready;  // local batch number -> batch
  std::exception_ptr error;
  int64_t next_claim = 0;    // next local batch a worker builds
  int64_t next_deliver = 0;  // next local batch the consumer takes
  int64_t end = 0;           // local batches in this epoch
  bool stop = false;
};

BatchLoader::BatchLoader(const SampleMaker* maker, LoaderOptions options)
    : maker_(maker), options_(options), state_(std::make_unique<State>()) {
  options_.validate();
}

BatchLoader::~BatchLoader() { stop_workers(); }

int64_t BatchLoader::batches_per_epoch() const {
  const auto n = static_cast<int64_t>(maker_->dataset().size());
  const int64_t global = options_.drop_last ? n / options_.batch_size
                                            : (n + options_.batch_size - 1) / options_.batch_size;
  // Rank r takes global batches r, r + w, ...; every rank gets the same count (the rest dropped).
  return global / options_.world_size;
}

Batch BatchLoader::build(int64_t local_batch) const {
  const int64_t global = local_batch * options_.world_size + options_.rank;
  const int64_t begin = global * options_.batch_size;
  const int64_t end =
      std::min<int64_t>(begin + options_.batch_size, static_cast<int64_t>(order_.size()));
  std::vector<Sample> samples;
  for (int64_t i = begin; i < end; ++i) {
    samples.push_back(maker_->make(static_cast<size_t>(order_[static_cast<size_t>(i)]), epoch_));
  }
  return collate(samples);
}

void BatchLoader::stop_workers() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stop = true;
  }
  state_->cv.notify_all();
  for (auto& t : workers_) t.join();
  workers_.clear();
}

void BatchLoader::worker_loop() {
  State& s = *state_;
  for (;;) {
    int64_t b = 0;
    {
      std::unique_lock<std::mutex> lock(s.mutex);
      s.cv.wait(lock, [&] {
        return s.stop || s.error || s.next_claim >= s.end ||
               s.next_claim < s.next_deliver + options_.prefetch;
      });
      if (s.stop || s.error || s.next_claim >= s.end) return;
      b = s.next_claim++;
    }
    try {
      Batch batch = build(b);
      std::lock_guard<std::mutex> lock(s.mutex);
      s.ready.emplace(b, std::move(batch));
    } catch (...) {
      std::lock_guard<std::mutex> lock(s.mutex);
      if (!s.error) s.error = std::current_exception();
    }
    s.cv.notify_all();
  }
}

void BatchLoader::start_epoch(uint64_t epoch, int64_t first_batch) {
  stop_workers();
  epoch_ = epoch;
  order_ = epoch_order(maker_->dataset().size(), maker_->options().seed, epoch, options_.shuffle);
  state_ = std::make_unique<State>();
  state_->end = batches_per_epoch();
  state_->next_claim = state_->next_deliver = std::min(first_batch, state_->end);
  for (int i = 0; i < options_.num_workers; ++i) workers_.emplace_back([this] { worker_loop(); });
}

bool BatchLoader::next(Batch* batch) {
  State& s = *state_;
  if (options_.num_workers == 0) {
    if (s.next_deliver >= s.end) return false;
    *batch = build(s.next_deliver++);
    return true;
  }
  std::unique_lock<std::mutex> lock(s.mutex);
  if (s.next_deliver >= s.end) return false;
  s.cv.wait(lock, [&] { return s.error || s.ready.count(s.next_deliver) > 0; });
  if (s.error) std::rethrow_exception(s.error);
  auto it = s.ready.find(s.next_deliver);
  *batch = std::move(it->second);
  s.ready.erase(it);
  ++s.next_deliver;
  lock.unlock();
  s.cv.notify_all();
  return true;
}

}  // namespace calibformer::dataset
