#pragma once
/// @file The network's camera input: pad right/bottom to the padded size (zeros), resize to the
/// network size (OpenCV INTER_AREA, whose pixel-centre convention `geometry::scale_intrinsics`
/// matches), and convert to a normalised float tensor.
#include <opencv2/core.hpp>
#include <torch/types.h>

#include "calibformer/geometry/input_geometry.h"

namespace calibformer::data {

/// ImageNet statistics the camera branch expects (RGB order).
inline constexpr float kImageNetMean[3] = {0.485f, 0.456f, 0.406f};
inline constexpr float kImageNetStd[3] = {0.229f, 0.224f, 0.225f};

/// Pads (right, bottom) and resizes a CV_8UC3 RGB image to net_width x net_height.
/// @throws ConfigError when the image is larger than the padded size.
cv::Mat pad_and_resize(const cv::Mat& rgb, const geometry::InputGeometry& geometry);

/// CV_8UC3 RGB -> [3, H, W] float32, (x / 255 - mean) / std per channel.
torch::Tensor image_to_tensor(const cv::Mat& rgb);

/// Writes the normalised [3, H, W] tensor of a CV_8UC3 RGB image into `out` (3 * H * W floats).
void image_to_tensor(const cv::Mat& rgb, float* out);

}  // namespace calibformer::data
