#include "calibformer/core/progress.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include <unistd.h>

namespace calibformer::core {
namespace {
std::string format_seconds(double s) {
  if (s < 0 || s > 1e7) return "--:--";
  const auto total = static_cast<int64_t>(s + 0.5);
  char buf[32];
  if (total >= 3600) {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", static_cast<long>(total / 3600),
                  static_cast<long>(total / 60 % 60), static_cast<long>(total % 60));
  } else {
    std::snprintf(buf, sizeof(buf), "%02ld:%02ld", static_cast<long>(total / 60),
                  static_cast<long>(total % 60));
  }
  return buf;
}
}  // namespace

ProgressRate progress_rate(int64_t done, int64_t done_before, int64_t total, double elapsed_s) {
  const auto done_here = static_cast<double>(done - done_before);
  const double per_s = elapsed_s > 0 && done_here > 0 ? done_here / elapsed_s : 0.0;
  const double eta_s = per_s > 0 ? static_cast<double>(total - done) / per_s : -1.0;
  return {per_s, eta_s};
}

double bounded_eta(double eta_s, double time_left_s) {
  if (time_left_s < 0) return eta_s;
  if (eta_s < 0) return time_left_s;
  return std::min(eta_s, time_left_s);
}

ProgressBar::ProgressBar(std::string label, int64_t total, std::string unit, int64_t done_before)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      done_before_(done_before),
      done_(done_before),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_ - std::chrono::hours(1)) {}

void ProgressBar::update(int64_t done, const std::string& status) {
  done_ = done;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  if (since < (tty_ ? 0.2 : 5.0) && done_ < total_) return;
  last_draw_ = now;
  draw(status, false);
}

void ProgressBar::finish(const std::string& status) { draw(status, true); }

void ProgressBar::set_time_limit(double seconds) {
  time_limit_s_ = std::max(0.0, seconds) +
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressBar::draw(const std::string& status, bool final_line) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const auto [rate, rate_eta] = progress_rate(done_, done_before_, total_, elapsed);
  const double eta =
      bounded_eta(rate_eta, time_limit_s_ < 0 ? -1.0 : std::max(0.0, time_limit_s_ - elapsed));
  const double frac = total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 0;
  constexpr int kWidth = 24;
  std::string bar(kWidth, ' ');
  for (int i = 0; i < static_cast<int>(frac * kWidth) && i < kWidth; ++i) bar[i] = '#';
  std::fprintf(stderr, "%s%s [%s] %ld/%ld %.2f %s/s %s %s %s%s", tty_ ? "\r\033[K" : "",
               label_.c_str(), bar.c_str(), static_cast<long>(done_), static_cast<long>(total_),
               rate, unit_.c_str(), final_line ? "in" : "ETA",
               format_seconds(final_line ? elapsed : eta).c_str(), status.c_str(),
               (final_line || !tty_) ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace calibformer::core
