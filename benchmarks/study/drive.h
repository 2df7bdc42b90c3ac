#pragma once
/// @file The frames a refinement study refines: a sequence (a synthetic drive or KITTI-360) or
/// one KITTI object frame, prepared as the `refine` command prepares them, and the camera maps
/// the studies read again.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/io/kitti_calib.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/image_features.h"
#include "calibformer/refine/scan.h"

namespace calibformer::study {

/// How a study prepares its frames. Unset fields leave the source's or the command's default.
struct DriveOptions {
  /// Features and scan timing; load_drive and single_frame set `deskew` and `threads` per load.
  refine::PrepareOptions prepare;
  std::optional<std::pair<int64_t, int64_t>> frames;  ///< frames A:B of a sequence, half-open
  std::optional<int64_t> max_frames;                  ///< replaces the study's own frame count
  std::optional<double> elevation_offset_deg;         ///< every scan's elevation correction [deg]
  /// Scales the weight of the objects' tops: horizontal depth edges whose lower ring's return
  /// is the near one.
  std::optional<float> top_weight;
};

struct Drive {
  std::string name;
  io::KittiCalib calib;
  std::vector<refine::RefineFrame> frames;
  std::vector<refine::FrameSource> sources;  ///< the source of each of `frames`
  refine::ImageFeatureOptions image;  ///< the options the frames' features were computed with
  double features_s = 0.0, motion_s = 0.0;
};

/// The frames of a sequence folder, at most `max_frames` (unless options.max_frames), on two
/// threads. @throws IoError / FormatError / ConfigError naming the file or flag.
Drive load_drive(const std::filesystem::path& sequence,
                 bool deskew,
                 int64_t max_frames,
                 const DriveOptions& options);

/// One KITTI object frame (image, scan, calibration), not de-skewed; with `assumed_speed_m_s`
/// the scan is first de-skewed for that forward speed (written to a temporary scan).
Drive single_frame(const std::filesystem::path& image,
                   const std::filesystem::path& cloud,
                   const std::filesystem::path& calib,
                   const DriveOptions& options,
                   std::optional<double> assumed_speed_m_s);

/// The sequence folder of synthetic drive `d` under `root`: root/sequences/NN.
std::filesystem::path synthetic_sequence(const std::filesystem::path& root, int d);

/// De-skews `scan` for a forward speed [m/s] along LiDAR x (the default time model).
void deskew_forward(double speed_m_s, refine::Scan* scan);

/// The camera's base maps of a drive's frame (read again: a frame keeps only its levels).
refine::ImageBase image_base(const Drive& drive, size_t frame);

/// The naive edge score's map of a drive's frame: the gradient magnitude, blurred.
cv::Mat naive_map(const Drive& drive, size_t frame);
std::vector<cv::Mat> naive_maps(const Drive& drive);

}  // namespace calibformer::study
