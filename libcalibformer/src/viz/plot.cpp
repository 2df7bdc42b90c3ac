#include "calibformer/viz/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

namespace calibformer::viz {
namespace {
std::string tick_label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf),
                std::abs(v) >= 1000 || (std::abs(v) < 0.01 && v != 0) ? "%.1e" : "%.3g", v);
  return buf;
}
}  // namespace

cv::Mat plot_series(const std::string& title,
                    const std::string& x_label,
                    const std::vector<Series>& series,
                    bool log_y,
                    cv::Size size) {
  cv::Mat img(size, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 70, right = 20, top = 40, bottom = 45;
  const cv::Rect area(left, top, size.width - left - right, size.height - top - bottom);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  const auto ty = [&](double y) { return log_y ? std::log10(y) : y; };
  const auto valid = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!log_y || y > 0);
  };
  for (const auto& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!valid(s.x[i], s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, ty(s.y[i]));
      y1 = std::max(y1, ty(s.y[i]));
    }
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  cv::rectangle(img, area, {0, 0, 0});
  if (x0 > x1) return img;  // nothing to draw
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) {
    y0 -= 0.5;
    y1 += 0.5;
  }
  const auto px = [&](double x) {
    return area.x + static_cast<int>((x - x0) / (x1 - x0) * area.width);
  };
  const auto py = [&](double y) {
    return area.y + area.height - static_cast<int>((ty(y) - y0) / (y1 - y0) * area.height);
  };
  for (int k = 0; k <= 4; ++k) {
    const double fy = y0 + (y1 - y0) * k / 4.0, fx = x0 + (x1 - x0) * k / 4.0;
    const int yy = area.y + area.height - static_cast<int>(area.height * k / 4.0);
    const int xx = area.x + static_cast<int>(area.width * k / 4.0);
    cv::line(img, {area.x, yy}, {area.x + area.width, yy}, {225, 225, 225});
    cv::putText(img, tick_label(log_y ? std::pow(10.0, fy) : fy), {4, yy + 4},
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, tick_label(fx), {xx - 15, area.y + area.height + 16}, cv::FONT_HERSHEY_SIMPLEX,
                0.4, {0, 0, 0}, 1, cv::LINE_AA);
  }
  cv::putText(img, x_label, {area.x + area.width / 2 - 20, size.height - 8},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  int legend_y = area.y + 18;
  for (const auto& s : series) {
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (valid(s.x[i], s.y[i])) pts.emplace_back(px(s.x[i]), py(s.y[i]));
    }
    if (pts.size() == 1) cv::circle(img, pts[0], 3, s.colour_rgb, cv::FILLED);
    if (pts.size() > 1) cv::polylines(img, pts, false, s.colour_rgb, 2, cv::LINE_AA);
    cv::line(img, {area.x + area.width - 150, legend_y - 4},
             {area.x + area.width - 125, legend_y - 4}, s.colour_rgb, 2);
    cv::putText(img, s.name, {area.x + area.width - 120, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                {0, 0, 0}, 1, cv::LINE_AA);
    legend_y += 18;
  }
  return img;
}

}  // namespace calibformer::viz
