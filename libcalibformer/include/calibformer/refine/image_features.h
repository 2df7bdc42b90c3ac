#pragma once
/// @file Camera features of the geometric refinement, at the image's full resolution.
/// grey: luma of the RGB image, histogram-equalised, in [0, 1]. Edge strength, one map per
/// orientation: the absolute horizontal (for edges that run vertically) or vertical (for edges
/// that run horizontally) Sobel derivative of the grey image after a small Gaussian blur,
/// divided by the `edge_percentile` quantile of the gradient magnitude and clipped to [0, 1].
/// A LiDAR edge sample is matched only with the gradient across its own orientation
/// (lidar_features.h), so the texture of the other direction does not pull it. Per stage (one
/// edge width w, coarse to fine) and orientation, the edge field is Levinson and Thrun's inverse
/// distance transform of the edge strength,
///   F(p) = max_q E(q) * gamma^(|p - q|_1),  gamma = exp(-1 / w),
/// lightly smoothed so that it has continuous derivatives, and the grey image blurred with
/// sigma = w * grey_blur_ratio for the NID term. Pixel centres are at integer coordinates.
///
/// The stage widths are in pixels, as measured on KITTI's and KITTI-360's pinholes, whose finest
/// stage spans 0.24 and 0.31 deg. A lens whose pixels span wider angles (a 180-deg fisheye:
/// 0.44-0.55 deg for 3 px) gets further stages (stage_widths_px), so that its finest field still
/// separates edges about as close in angle as those cameras' does
/// (docs/experiments/refine_finest_stage.md).
#include <vector>

#include <opencv2/core.hpp>

namespace calibformer::camera {
class Camera;
}

namespace calibformer::refine {

struct ImageFeatureOptions {
  std::vector<double> edge_widths_px = {24, 12, 6, 3};  ///< 1/e width of each stage's field [px]
  /// Largest angle the finest stage may span at the image centre before a lens gets a further
  /// stage at half its width [deg] (stage_widths_px).
  double max_finest_width_deg = 0.2;
  double min_stage_width_px = 1.5;  ///< no further stage narrower than this [px]
  double pre_blur_sigma_px = 1.0;   ///< Gaussian blur before the gradient [px]
  double edge_percentile = 0.98;    ///< gradient magnitude quantile mapped to edge strength 1
  double field_smoothing_px = 1.0;  ///< Gaussian sigma applied to each edge field [px]
  double grey_blur_ratio = 0.25;    ///< NID grey blur sigma = ratio * width (at least 0.5 px)
  /// @throws ConfigError naming the field, e.g. "refine.edge_widths_px[1] = 0, expected > 0".
  void validate() const;
};

/// One stage's maps, CV_32FC1 of the image's size.
struct ImageLevel {
  double edge_width_px = 0.0;
  cv::Mat edge_field[2];  ///< in [0, 1]; [0]: edges that run vertically, [1]: horizontally
  cv::Mat grey;           ///< in [0, 1]
};

/// The maps that the stages' maps are computed from. A frame does not keep them: a refinement
/// reads only the levels.
struct ImageBase {
  cv::Mat grey;              ///< CV_32FC1, equalised luma in [0, 1]
  cv::Mat edge_strength[2];  ///< CV_32FC1 in [0, 1], per orientation as ImageLevel::edge_field
};

struct ImageFeatures {
  int width = 0;
  int height = 0;
  std::vector<ImageLevel> levels;  ///< one per edge width, coarse to fine
};

/// The angle between the rays of the principal point and of the pixel to its right [rad]; NaN
/// where either pixel has no ray.
double centre_pixel_angle_rad(const camera::Camera& camera);

/// The stages for `camera`: options.edge_widths_px, followed by halves of the finest while the
/// finest spans more than max_finest_width_deg at the image centre and the half is at least
/// min_stage_width_px wide. A camera whose centre pixel has no ray keeps edge_widths_px.
std::vector<double> stage_widths_px(const ImageFeatureOptions& options,
                                    const camera::Camera& camera);

/// The grey image and edge strength of an 8-bit RGB image (CV_8UC3).
ImageBase compute_image_base(const cv::Mat& rgb, const ImageFeatureOptions& options);

/// Computes every stage's maps of an 8-bit RGB image (CV_8UC3). @throws ConfigError for bad
/// options.
ImageFeatures compute_image_features(const cv::Mat& rgb, const ImageFeatureOptions& options);

/// The inverse distance transform above, exact for the L1 distance (two separable max-decay
/// passes per axis). edge: CV_32FC1 with values >= 0; decay gamma in (0, 1).
cv::Mat inverse_distance_transform(const cv::Mat& edge, double decay);

/// The two edge-strength maps of a CV_32FC1 grey image (see the file comment).
void edge_strength(const cv::Mat& grey,
                   double pre_blur_sigma_px,
                   double percentile,
                   cv::Mat out[2]);

}  // namespace calibformer::refine
