#pragma once
/// @file The frames that `refine` and `calibrate` read: flags, selection and preparation.
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "calibformer/data/kitti_calib.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/refine/frames.h"

namespace calibformer::cli {

/// --sequence / --frames / --max-frames or --image / --cloud, --calib and --cloud-format.
struct FrameOptions {
  std::string sequence, frames, image, cloud, calib, cloud_format = "auto";
  int64_t max_frames = 40;
};

void add_frame_options(CLI::App* cmd, FrameOptions* options);

/// The calibration and the frames asked for. @throws ConfigError for contradicting flags.
struct FrameRequest {
  data::KittiCalib calib;
  std::vector<refine::FrameSource> sources;
  std::vector<refine::RejectedFrame> rejected;  ///< frames the listing rejected
};
FrameRequest resolve_frames(const FrameOptions& options);

/// Prepares the frames with a progress bar and warns about each rejected one (`command` names
/// the warnings). @throws Error when no frame is usable (exit 1; nothing is written).
refine::PreparedFrames prepare_with_progress(const FrameRequest& request,
                                             const geometry::Pose& T_start,
                                             const refine::PrepareOptions& options,
                                             const std::string& command);

/// The sources of the used frames, in the prepared frames' order.
std::vector<refine::FrameSource> used_sources(const FrameRequest& request,
                                              const refine::PreparedFrames& prepared);

/// "on" | "off". @throws ConfigError naming the flag.
bool parse_on_off(const std::string& flag, const std::string& value);

}  // namespace calibformer::cli
