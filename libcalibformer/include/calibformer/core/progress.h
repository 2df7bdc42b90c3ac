#pragma once
/// @file A one-line progress bar on stderr: done/total, rate, ETA and free text.
#include <chrono>
#include <cstdint>
#include <string>

namespace calibformer::core {

/// Redraws at most every 0.2 s; when stderr is not a terminal it prints a line every 5 s.
class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total, std::string unit = "it");
  /// Sets the count of finished items and an optional status text (e.g. "loss 0.12").
  void update(int64_t done, const std::string& status = "");
  /// Prints the final line with the total time.
  void finish(const std::string& status = "");

 private:
  void draw(const std::string& status, bool final_line);
  std::string label_;
  std::string unit_;
  int64_t total_;
  int64_t done_ = 0;
  int64_t first_done_ = -1;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace calibformer::core
