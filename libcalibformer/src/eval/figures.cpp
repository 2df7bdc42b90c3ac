#include "calibformer/eval/figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "calibformer/io/image_io.h"
#include "calibformer/io/velodyne_io.h"
#include "calibformer/viz/overlay.h"

namespace calibformer::eval {
namespace {
const cv::Scalar kInk(30, 30, 30);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

std::string format_tick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), v >= 100 ? "%.0f" : (v >= 10 ? "%.1f" : "%.2f"), v);
  return buf;
}

void put_text(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.4) {
  cv::putText(img, text, at, kFont, scale, kInk, 1, cv::LINE_AA);
}

/// Counts per bin over [0, hi]; the last bin includes hi.
std::vector<int> bin_counts(const std::vector<double>& values, int bins, double hi) {
  std::vector<int> counts(static_cast<size_t>(bins), 0);
  for (const double v : values) {
    if (!std::isfinite(v)) continue;
    auto b = static_cast<int>(std::floor(v / hi * bins));
    ++counts[static_cast<size_t>(std::clamp(b, 0, bins - 1))];
  }
  return counts;
}

std::string error_label(const char* what, const geometry::PoseError& e) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "%s: %.2f cm, %.3f deg", what, e.translation_l2_cm,
                e.geodesic_deg);
  return buf;
}
}  // namespace

cv::Mat draw_histogram(const std::vector<double>& values, const HistogramStyle& style) {
  cv::Mat img(style.height, style.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 60, right = 36, top = 30, bottom = 50;
  const cv::Rect plot(left, top, style.width - left - right, style.height - top - bottom);
  const int bins = std::max(1, style.bins);
  double hi = 0.0;
  for (const double v : values) {
    if (std::isfinite(v)) hi = std::max(hi, v);
  }
  hi = hi > 0 ? hi : 1.0;
  const auto counts = bin_counts(values, bins, hi);
  const int max_count = std::max(1, *std::max_element(counts.begin(), counts.end()));
  const double bar_w = static_cast<double>(plot.width) / bins;
  for (int b = 0; b < bins; ++b) {
    const int h = static_cast<int>(
        std::lround(plot.height * counts[static_cast<size_t>(b)] / static_cast<double>(max_count)));
    const int x0 = plot.x + static_cast<int>(std::lround(b * bar_w));
    const int x1 = plot.x + static_cast<int>(std::lround((b + 1) * bar_w)) - 1;
    if (h > 0)
      cv::rectangle(img, cv::Point(x0, plot.br().y - h), cv::Point(x1, plot.br().y), style.colour,
                    cv::FILLED);
  }
  cv::line(img, {plot.x, plot.br().y}, {plot.br().x, plot.br().y}, kInk);  // x axis
  cv::line(img, {plot.x, plot.y}, {plot.x, plot.br().y}, kInk);            // y axis
  for (int k = 0; k <= 5; ++k) {                                           // x ticks
    const int x = plot.x + plot.width * k / 5;
    cv::line(img, {x, plot.br().y}, {x, plot.br().y + 4}, kInk);
    put_text(img, format_tick(hi * k / 5.0), {x - 12, plot.br().y + 18});
  }
  const int y_ticks = std::min(5, max_count);  // integer counts only
  for (int k = 0; k <= y_ticks; ++k) {
    const int y = plot.br().y - plot.height * k / y_ticks;
    cv::line(img, {plot.x - 4, y}, {plot.x, y}, kInk);
    put_text(img, std::to_string(max_count * k / y_ticks), {4, y + 4});
  }
  put_text(img, style.x_label, {plot.x, style.height - 10}, 0.45);
  put_text(img, style.title + ", frames per bin", {plot.x, 20}, 0.5);
  return img;
}

std::vector<size_t> evenly_spaced(size_t size, size_t count) {
  std::vector<size_t> out;
  count = std::min(count, size);
  if (count == 1) return {size / 2};
  for (size_t k = 0; k < count; ++k) out.push_back(k * (size - 1) / (count - 1));
  return out;
}

cv::Mat draw_qualitative(const dataset::KittiDataset& dataset, const FrameResult& frame) {
  const auto i = static_cast<size_t>(frame.index);
  const cv::Mat rgb = io::read_image_rgb(dataset.image_path(i));
  const auto scan = io::read_velodyne_bin(dataset.scan_path(i));
  const Eigen::Matrix3d& K = dataset.sequence_of(i).calib.K;
  const auto draw = [&](const geometry::Pose& T, const std::string& label) {
    cv::Mat m = viz::draw_lidar_overlay(rgb, scan.data(), scan.size(), K, T);
    viz::draw_label(m, label);
    return m;
  };
  const std::vector<cv::Mat> panels = {
      draw(frame.T_init, error_label("miscalibrated input", frame.initial)),
      draw(frame.T_est, error_label("prediction", frame.model)),
      draw(frame.T_gt, "ground truth " + frame.name)};
  return viz::tile_images(panels, 3);
}

}  // namespace calibformer::eval
