#pragma once
// Private: the run's CSV log and its PNG curves.
#include <filesystem>
#include <string>
#include <vector>

namespace calibformer::train::detail {

struct LogRow {
  int64_t step = 0;
  int64_t epoch = 0;
  double lr = 0, loss = 0, loss_t = 0, loss_r = 0, loss_p = 0, samples_per_s = 0;
  double val_t_cm = -1, val_r_deg = -1;  ///< -1 when no validation ran at this row
  double loss_m = 0;  ///< auxiliary matching loss (0 when off); last column, so older logs parse
};

/// log.csv with one row per logged step. On resume, rows after the checkpoint's step are dropped,
/// so the log matches the weights. Rewritten atomically on every flush.
class TrainingLog {
 public:
  TrainingLog(std::filesystem::path dir, int64_t resume_step, bool resume);
  void add(const LogRow& row);
  /// Writes log.csv and curves.png atomically.
  void flush() const;

 private:
  std::filesystem::path dir_;
  std::vector<LogRow> rows_;
};

}  // namespace calibformer::train::detail
