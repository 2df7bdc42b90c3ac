#pragma once
/// @file Report figures drawn with OpenCV: error histograms and the qualitative overlay strip
/// (miscalibrated input | prediction | ground truth, as in the paper's qualitative figure).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/eval/evaluator.h"

namespace calibformer::eval {

struct HistogramStyle {
  std::string title;    ///< drawn above the plot
  std::string x_label;  ///< e.g. "translation error ||t(E)|| [cm]"
  int bins = 30;
  cv::Scalar colour{70, 130, 180};  ///< bar colour (RGB)
  int width = 640, height = 320;    ///< canvas [px]
};

/// A histogram of `values` over [0, max(values)] with axes, ticks, counts and labels (CV_8UC3 RGB).
cv::Mat draw_histogram(const std::vector<double>& values, const HistogramStyle& style);

/// Evenly spaced picks of `count` out of `size` (first and last included when count >= 2).
std::vector<size_t> evenly_spaced(size_t size, size_t count);

/// Three labelled overlays of `frame` side by side: T_init | T_est | T_gt (CV_8UC3 RGB).
/// @throws IoError / FormatError when the image or scan cannot be read.
cv::Mat draw_qualitative(const dataset::KittiDataset& dataset, const FrameResult& frame);

}  // namespace calibformer::eval
