#pragma once
/// @file A one-line progress bar on stderr: done/total, rate, ETA and free text.
#include <chrono>
#include <cstdint>
#include <string>

namespace calibformer::core {

/// Rate and time left of a bar that started at done_before items (a resumed run starts at the
/// saved step, and those items were not done in elapsed_s).
struct ProgressRate {
  double per_s;  ///< items per second since the bar started; 0 before any
  double eta_s;  ///< seconds left at that rate; -1 while the rate is unknown
};
ProgressRate progress_rate(int64_t done, int64_t done_before, int64_t total, double elapsed_s);
/// The ETA of a run that stops at a time limit: the rate's ETA, but never past the limit
/// (time_left_s < 0: no limit). An unknown ETA (-1) under a limit is the time left.
double bounded_eta(double eta_s, double time_left_s);

/// Redraws at most every 0.2 s; when stderr is not a terminal it prints a line every 5 s.
class ProgressBar {
 public:
  /// done_before: items finished before this bar started (resumed work); they count towards
  /// done/total but not towards the rate.
  ProgressBar(std::string label, int64_t total, std::string unit = "it", int64_t done_before = 0);
  /// Sets the count of finished items and an optional status text (e.g. "loss 0.12").
  void update(int64_t done, const std::string& status = "");
  /// The work stops after `seconds` from now at the latest (e.g. train --max-minutes): the ETA
  /// never goes past it.
  void set_time_limit(double seconds);
  /// Prints the final line with the total time.
  void finish(const std::string& status = "");

 private:
  void draw(const std::string& status, bool final_line);
  std::string label_;
  std::string unit_;
  int64_t total_;
  int64_t done_before_;
  int64_t done_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  double time_limit_s_ = -1.0;  ///< seconds after start_; < 0: none
};

}  // namespace calibformer::core
