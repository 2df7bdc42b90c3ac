#pragma once
/// @file The frames that `refine` and `calibrate` read: flags, selection and preparation.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "calibformer/data/kitti_calib.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/refine/report.h"
#include "commands.h"

namespace calibformer::cli {

/// --sequence / --frames / --max-frames or --image / --cloud, --calib, --cloud-format and
/// --lidar-elevation-offset-deg.
struct FrameOptions {
  std::string sequence, frames, image, cloud, calib, cloud_format = "auto";
  int64_t max_frames = 40;
  double lidar_elevation_offset_deg = 0.0;
};

void add_frame_options(CLI::App* cmd, FrameOptions* options);

/// The calibration and the frames asked for. @throws ConfigError for contradicting flags.
struct FrameRequest {
  data::KittiCalib calib;
  std::vector<refine::FrameSource> sources;
  std::vector<refine::RejectedFrame> rejected;  ///< frames the listing rejected
};
FrameRequest resolve_frames(const FrameOptions& options);

/// Fills `run` with the request's calibration and frames, the start (--init / --perturb-*),
/// the truth (the calibration when perturbed, or --gt) and the frames prepared at the start with
/// a progress bar, warning about each rejected one (`command` names the warnings).
/// @throws ConfigError for a bad start; Error when no frame is usable (exit 1; nothing written).
StartPose prepare_run(const FrameRequest& request, const StartOptions& start,
                      const std::string& gt, const refine::PrepareOptions& options,
                      const std::string& command, refine::RefineRun* run);

/// "on" | "off". @throws ConfigError naming the flag.
bool parse_on_off(const std::string& flag, const std::string& value);

/// "auto" -> nullopt, else as parse_on_off. @throws ConfigError naming `flag` for anything else.
std::optional<bool> parse_auto_on_off(const std::string& flag, const std::string& value);

/// Sets prepare->deskew and prepare->keep_compensated from --deskew auto|on|off.
/// @throws ConfigError naming the flag.
void apply_deskew_mode(const std::string& value, refine::PrepareOptions* prepare);

/// The --deskew flag's help, shared by refine and calibrate.
extern const char* const kDeskewHelp;

/// --bound-t-cm / --bound-r-deg: the largest change of the refinement per axis.
struct BoundOptions {
  double t_cm = 30.0, r_deg = 3.0;
};

void add_bound_options(CLI::App* cmd, BoundOptions* options);

/// Sets solve's bounds. @throws ConfigError naming the flag, its value and the range accepted.
void apply_bound_options(const BoundOptions& options, refine::SolveOptions* solve);

}  // namespace calibformer::cli
