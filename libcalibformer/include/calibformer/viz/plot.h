#pragma once
/// @file Line plots drawn with OpenCV (training curves), no plotting library needed.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace calibformer::viz {

struct Series {
  std::string name;
  std::vector<double> x, y;
  cv::Scalar colour_rgb{31, 119, 180};
};

/// Draws the series on shared axes (x linear, y log10 when `log_y`), with a legend and ticks.
/// Non-finite or (for log_y) non-positive points are skipped. Returns CV_8UC3 RGB.
cv::Mat plot_series(const std::string& title,
                    const std::string& x_label,
                    const std::vector<Series>& series,
                    bool log_y,
                    cv::Size size = {720, 400});

}  // namespace calibformer::viz
