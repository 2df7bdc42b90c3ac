#pragma once
/// @file The network's camera input, the one path from an image file to the network that
/// training, evaluation and calibration share: an image larger than the padded size is first
/// scaled down (geometry::fit_image), then padded right/bottom to the padded size (zeros),
/// resized to the network size (OpenCV INTER_AREA, whose pixel-centre convention
/// `geometry::scale_intrinsics` matches), and converted to a normalised float tensor.
#include <cstdint>
#include <filesystem>

#include <opencv2/core.hpp>
#include <torch/types.h>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/input_geometry.h"

namespace calibformer::dataset {

/// ImageNet statistics the camera branch expects (RGB order).
inline constexpr float kImageNetMean[3] = {0.485f, 0.456f, 0.406f};
inline constexpr float kImageNetStd[3] = {0.229f, 0.224f, 0.225f};

/// Pads (right, bottom) and resizes a CV_8UC3 RGB image that fits the padded size to
/// net_width x net_height.
/// @throws ConfigError when the image is larger than the padded size.
cv::Mat pad_and_resize(const cv::Mat& rgb, const geometry::InputGeometry& geometry);

/// An image fitted to the network input and the LiDAR-image spec that matches it pixel for pixel.
struct NetworkImage {
  cv::Mat rgb;                    ///< CV_8UC3, net_width x net_height
  geometry::LidarImageSpec spec;  ///< project the scan with this to pair with `rgb`
  geometry::FittedImage fit;      ///< the pre-scale (identity for images that fit)
};

/// Fits a CV_8UC3 RGB image of any size with intrinsics K (geometry::fit_image, then
/// pad_and_resize). @throws ConfigError for an empty image.
NetworkImage fit_network_image(const cv::Mat& rgb,
                               const Eigen::Matrix3d& K,
                               const geometry::InputGeometry& geometry);

/// Reads an image for the network and fits it. expected_width/height > 0: the decoded size must
/// be that (the size a dataset index recorded from the PNG header).
/// @throws IoError / FormatError naming the file.
NetworkImage read_network_image(const std::filesystem::path& path,
                                const Eigen::Matrix3d& K,
                                const geometry::InputGeometry& geometry,
                                int64_t expected_width = 0,
                                int64_t expected_height = 0);

/// read_network_image for a camera of any lens model: a pinhole reads as with its K; any other
/// model's image is first resampled into its virtual pinhole (io::virtual_pinhole,
/// io::remap_to_pinhole), whose K the LiDAR image then uses. The decoded size must be the
/// camera's. @throws IoError / FormatError naming the file.
NetworkImage read_network_image(const std::filesystem::path& path,
                                const camera::Camera& camera,
                                const geometry::InputGeometry& geometry);

/// CV_8UC3 RGB -> [3, H, W] float32, (x / 255 - mean) / std per channel.
torch::Tensor image_to_tensor(const cv::Mat& rgb);

/// Writes the normalised [3, H, W] tensor of a CV_8UC3 RGB image into `out` (3 * H * W floats).
void image_to_tensor(const cv::Mat& rgb, float* out);

}  // namespace calibformer::dataset
