#pragma once
/// @file A lens-model camera's image as a virtual pinhole camera sees it: what the network stage
/// reads, since the network takes pinhole images (docs/calibrate.md "Lens models").
#include <opencv2/core.hpp>

#include "calibformer/camera/camera.h"

namespace calibformer::io {

/// Half the horizontal field of view a virtual pinhole keeps at most [deg].
inline constexpr double kPinholeViewMaxHalfFovDeg = 50.0;

/// The virtual pinhole of `camera`: its image size and principal point, square pixels, and the
/// focal length f = max(fx, (width / 2) / tan(kPinholeViewMaxHalfFovDeg)), so it keeps the
/// centre's resolution and at most 100 deg across the width; it shares the camera's frame, so
/// T_cam_lidar is the same for both. A pinhole is its own view.
camera::Camera virtual_pinhole(const camera::Camera& camera);

/// `rgb` (CV_8UC3, the camera's image size) resampled into `pinhole` by cv::remap (bilinear):
/// each pinhole pixel takes the camera's pixel on its ray; a ray outside the camera's field of
/// view or image stays black. @throws InvalidArgument for another image type or size.
cv::Mat remap_to_pinhole(const cv::Mat& rgb,
                         const camera::Camera& camera,
                         const camera::Camera& pinhole);

}  // namespace calibformer::io
