#include "training_log.h"

#include <cstdio>
#include <sstream>

#include "calibformer/core/file_util.h"
#include "calibformer/io/image_io.h"
#include "calibformer/viz/plot.h"

namespace calibformer::train::detail {
namespace fs = std::filesystem;
namespace {
constexpr const char* kHeader =
    "step,epoch,lr,loss,loss_t,loss_r,loss_p,samples_per_s,val_translation_cm,val_rotation_deg,"
    "loss_m";
}

TrainingLog::TrainingLog(fs::path dir, int64_t resume_step, bool resume) : dir_(std::move(dir)) {
  const fs::path csv = dir_ / "log.csv";
  if (!resume || !fs::exists(csv)) return;
  std::istringstream in(core::read_file(csv, std::uintmax_t{1} << 30, "training log"));
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    LogRow r;
    long step = 0, epoch = 0;
    if (std::sscanf(line.c_str(), "%ld,%ld,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &step, &epoch,
                    &r.lr, &r.loss, &r.loss_t, &r.loss_r, &r.loss_p, &r.samples_per_s, &r.val_t_cm,
                    &r.val_r_deg, &r.loss_m) < 10) {
      continue;
    }
    r.step = step;
    r.epoch = epoch;
    if (r.step <= resume_step) rows_.push_back(r);
  }
}

void TrainingLog::add(const LogRow& row) { rows_.push_back(row); }

void TrainingLog::flush() const {
  std::string text = std::string(kHeader) + "\n";
  char buf[512];
  viz::Series loss{"train loss", {}, {}, {31, 119, 180}};
  viz::Series val_t{"val translation [cm]", {}, {}, {214, 39, 40}};
  viz::Series val_r{"val rotation x10 [deg]", {}, {}, {44, 160, 44}};
  for (const auto& r : rows_) {
    std::snprintf(buf, sizeof(buf), "%ld,%ld,%.6e,%.6e,%.6e,%.6e,%.6e,%.3f,%.6f,%.6f,%.6e\n",
                  static_cast<long>(r.step), static_cast<long>(r.epoch), r.lr, r.loss, r.loss_t,
                  r.loss_r, r.loss_p, r.samples_per_s, r.val_t_cm, r.val_r_deg, r.loss_m);
    text += buf;
    loss.x.push_back(static_cast<double>(r.step));
    loss.y.push_back(r.loss);
    if (r.val_t_cm >= 0) {
      val_t.x.push_back(static_cast<double>(r.step));
      val_t.y.push_back(r.val_t_cm);
      val_r.x.push_back(static_cast<double>(r.step));
      val_r.y.push_back(10.0 * r.val_r_deg);
    }
  }
  core::write_file_atomic(dir_ / "log.csv", text);
  const cv::Mat top = viz::plot_series("training loss", "step", {loss}, true);
  const cv::Mat bottom = viz::plot_series("validation error", "step", {val_t, val_r}, true);
  cv::Mat both;
  cv::vconcat(top, bottom, both);
  io::write_image_rgb(dir_ / "curves.png", both);
}

}  // namespace calibformer::train::detail
