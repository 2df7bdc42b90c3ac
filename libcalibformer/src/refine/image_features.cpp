#include "calibformer/refine/image_features.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "calibformer/camera/camera.h"
#include "calibformer/core/check.h"
#include "calibformer/core/error.h"
#include "calibformer/core/str.h"
#include "calibformer/core/units.h"

namespace calibformer::refine {
namespace {

constexpr int kHistogramBins = 4096;

/// The `q` quantile of the non-negative values of a CV_32FC1 map (histogram over [0, max]).
float quantile(const cv::Mat& m, double q) {
  double max_value = 0.0;
  cv::minMaxLoc(m, nullptr, &max_value);
  if (max_value <= 0.0) return 0.0F;
  std::vector<int64_t> counts(kHistogramBins, 0);
  const double scale = (kHistogramBins - 1) / max_value;
  for (int r = 0; r < m.rows; ++r) {
    const float* row = m.ptr<float>(r);
    for (int c = 0; c < m.cols; ++c) ++counts[static_cast<size_t>(row[c] * scale)];
  }
  const auto target = static_cast<int64_t>(q * static_cast<double>(m.total()));
  int64_t seen = 0;
  for (int b = 0; b < kHistogramBins; ++b) {
    seen += counts[static_cast<size_t>(b)];
    if (seen > target) return static_cast<float>((b + 1) / scale);
  }
  return static_cast<float>(max_value);
}

void gaussian_blur(const cv::Mat& in, cv::Mat& out, double sigma) {
  if (sigma <= 0.0) {
    out = in.clone();
    return;
  }
  cv::GaussianBlur(in, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
}

/// Max-decay pass along a row of `n` floats, forward then backward.
void decay_row(float* p, int n, float gamma) {
  for (int i = 1; i < n; ++i) p[i] = std::max(p[i], gamma * p[i - 1]);
  for (int i = n - 2; i >= 0; --i) p[i] = std::max(p[i], gamma * p[i + 1]);
}

/// The same down and up the columns, a whole row at a time (contiguous, so it vectorises).
void decay_columns(float* data, int rows, int cols, float gamma) {
  for (int r = 1; r < rows; ++r) {
    float* row = data + static_cast<ptrdiff_t>(r) * cols;
    const float* above = row - cols;
    for (int c = 0; c < cols; ++c) row[c] = std::max(row[c], gamma * above[c]);
  }
  for (int r = rows - 2; r >= 0; --r) {
    float* row = data + static_cast<ptrdiff_t>(r) * cols;
    const float* below = row + cols;
    for (int c = 0; c < cols; ++c) row[c] = std::max(row[c], gamma * below[c]);
  }
}

}  // namespace

void ImageFeatureOptions::validate() const {
  if (edge_widths_px.empty()) {
    throw ConfigError("refine.edge_widths_px is empty, expected at least one stage width");
  }
  for (size_t i = 0; i < edge_widths_px.size(); ++i) {
    if (!(edge_widths_px[i] > 0.0) || !std::isfinite(edge_widths_px[i])) {
      throw ConfigError(str("refine.edge_widths_px[", i, "] = ", edge_widths_px[i],
                            ", expected a finite width > 0 px"));
    }
  }
  if (!(pre_blur_sigma_px >= 0.0) || !(field_smoothing_px >= 0.0) || !(grey_blur_ratio >= 0.0)) {
    throw ConfigError(str("refine blur: pre_blur_sigma_px = ", pre_blur_sigma_px,
                          ", field_smoothing_px = ", field_smoothing_px,
                          ", grey_blur_ratio = ", grey_blur_ratio, ", expected >= 0"));
  }
  if (!(edge_percentile > 0.0 && edge_percentile < 1.0)) {
    throw ConfigError(str("refine.edge_percentile = ", edge_percentile, ", expected in (0, 1)"));
  }
  if (!(max_finest_width_deg > 0.0) || !std::isfinite(max_finest_width_deg) ||
      !(min_stage_width_px > 0.0) || !std::isfinite(min_stage_width_px)) {
    throw ConfigError(str("refine stages: max_finest_width_deg = ", max_finest_width_deg,
                          ", min_stage_width_px = ", min_stage_width_px,
                          ", expected finite values > 0"));
  }
}

double centre_pixel_angle_rad(const camera::Camera& camera) {
  Eigen::Vector3d centre, right;
  if (!camera.unproject(Eigen::Vector2d(camera.cx(), camera.cy()), &centre) ||
      !camera.unproject(Eigen::Vector2d(camera.cx() + 1.0, camera.cy()), &right)) {
    return std::nan("");
  }
  return std::atan2(centre.cross(right).norm(), centre.dot(right));
}

std::vector<double> stage_widths_px(const ImageFeatureOptions& options,
                                    const camera::Camera& camera) {
  options.validate();
  std::vector<double> widths = options.edge_widths_px;
  const double pixel_deg = centre_pixel_angle_rad(camera) * kRadToDeg;
  if (!std::isfinite(pixel_deg)) return widths;
  while (widths.back() * pixel_deg > options.max_finest_width_deg &&
         0.5 * widths.back() >= options.min_stage_width_px) {
    widths.push_back(0.5 * widths.back());
  }
  return widths;
}

cv::Mat inverse_distance_transform(const cv::Mat& edge, double decay) {
  CALIBFORMER_CHECK(edge.type() == CV_32FC1 && edge.isContinuous(),
                    "inverse_distance_transform: expected a continuous CV_32FC1 map");
  CALIBFORMER_CHECK(decay > 0.0 && decay < 1.0, "inverse_distance_transform: decay = ", decay,
                    ", expected in (0, 1)");
  cv::Mat field = edge.clone();
  const auto gamma = static_cast<float>(decay);
  auto* data = field.ptr<float>();
  for (int r = 0; r < field.rows; ++r) decay_row(data + r * field.cols, field.cols, gamma);
  decay_columns(data, field.rows, field.cols, gamma);
  return field;
}

void edge_strength(const cv::Mat& grey,
                   double pre_blur_sigma_px,
                   double percentile,
                   cv::Mat out[2]) {
  cv::Mat blurred, gx, gy, magnitude;
  gaussian_blur(grey, blurred, pre_blur_sigma_px);
  cv::Sobel(blurred, gx, CV_32F, 1, 0, 3, 0.125, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(blurred, gy, CV_32F, 0, 1, 3, 0.125, 0.0, cv::BORDER_REPLICATE);
  cv::magnitude(gx, gy, magnitude);
  const float q = quantile(magnitude, percentile);
  const float scale = q > 0.0F ? 1.0F / q : 1.0F;
  out[0] = cv::abs(gx) * scale;
  out[1] = cv::abs(gy) * scale;
  for (int k = 0; k < 2; ++k) cv::min(out[k], 1.0F, out[k]);
}

ImageBase compute_image_base(const cv::Mat& rgb, const ImageFeatureOptions& options) {
  CALIBFORMER_CHECK(rgb.type() == CV_8UC3, "compute_image_base: expected an 8-bit RGB image");
  ImageBase base;
  cv::Mat luma;
  cv::cvtColor(rgb, luma, cv::COLOR_RGB2GRAY);
  cv::equalizeHist(luma, luma);
  luma.convertTo(base.grey, CV_32F, 1.0 / 255.0);
  edge_strength(base.grey, options.pre_blur_sigma_px, options.edge_percentile, base.edge_strength);
  return base;
}

ImageFeatures compute_image_features(const cv::Mat& rgb, const ImageFeatureOptions& options) {
  options.validate();
  CALIBFORMER_CHECK(rgb.type() == CV_8UC3, "compute_image_features: expected an 8-bit RGB image");
  ImageFeatures f;
  f.width = rgb.cols;
  f.height = rgb.rows;
  // The base maps are temporaries: a frame keeps only its levels (every first write to fresh
  // memory costs time, and a sequence keeps every frame's levels). Each is released as soon as
  // the last map made from it is done, so that the peak stays near the kept maps' size.
  ImageBase base = compute_image_base(rgb, options);
  f.levels.resize(options.edge_widths_px.size());
  for (size_t s = 0; s < f.levels.size(); ++s) {
    f.levels[s].edge_width_px = options.edge_widths_px[s];
  }
  for (int k = 0; k < 2; ++k) {
    for (auto& level : f.levels) {
      const double decay = std::exp(-1.0 / level.edge_width_px);
      gaussian_blur(inverse_distance_transform(base.edge_strength[k], decay), level.edge_field[k],
                    options.field_smoothing_px);
    }
    base.edge_strength[k].release();
  }
  for (auto& level : f.levels) {
    gaussian_blur(base.grey, level.grey,
                  std::max(0.5, level.edge_width_px * options.grey_blur_ratio));
  }
  return f;
}

}  // namespace calibformer::refine
