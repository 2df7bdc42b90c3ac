#pragma once
/// @file The frames that `refine` and `calibrate` read: flags, selection and preparation.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "calibformer/camera/camera.h"
#include "calibformer/geometry/pose.h"
#include "calibformer/io/camera_calib.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/rig.h"
#include "calibformer/refine/pairing.h"
#include "calibformer/refine/report.h"

#include "commands.h"

namespace calibformer::cli {

/// --sequence / --frames / --max-frames or --image / --cloud, --calib, --cloud-format and
/// --lidar-elevation-offset-deg.
struct FrameOptions {
  std::string sequence, frames, image, cloud, calib, cloud_format = "auto";
  std::string images, scans;  ///< --images DIR --scans DIR (refine/pairing.h)
  double max_pair_gap_ms = refine::PairingOptions{}.max_pair_gap_ms;
  std::string rig;  ///< --rig FILE: every camera of a rig.yaml (io/rig.h)
  int64_t max_frames = refine::SequenceSelection{}.max_frames;
  double lidar_elevation_offset_deg = 0.0;
};

void add_frame_options(CLI::App* cmd, FrameOptions* options);

/// Whether `path` is a KITTI calibration (a raw calibration folder, or a text with KITTI's keys:
/// Tr, Tr_velo_to_cam, Tr_velo_cam or P_rect_02); anything else is read as a camera file.
bool is_kitti_calib(const std::filesystem::path& path);

/// The calibration and the frames asked for. @throws ConfigError for contradicting flags;
/// IoError / FormatError naming the calibration file and its key.
struct FrameRequest {
  /// The KITTI calibration, or for a camera file one made of its K and T_cam_lidar (the
  /// identity when the file holds none).
  io::KittiCalib calib;
  camera::Camera camera;  ///< the camera the frames were taken with
  /// The input calibration when it is a camera file (ROS, OpenCV, Kalibr, KITTI-360;
  /// io/camera_calib.h): the result is written back in its format.
  std::optional<io::CameraCalib> camera_file;
  std::filesystem::path calib_path;
  std::vector<refine::FrameSource> sources;
  std::vector<refine::RejectedFrame> rejected;  ///< frames the listing rejected
  std::string pairing;  ///< --images/--scans: how they were paired (refine/pairing.h)
  double largest_pair_gap_ms = 0.0;
};
FrameRequest resolve_frames(const FrameOptions& options);

/// One request a camera of the rig `options.rig` names (its images folder and the rig's scans,
/// paired by file name; times from times.txt beside the scans folder where there is one), each
/// listing at most `max_frames` frames and at most `budget_frames`. The rig's scan format and
/// elevation offset apply. @throws ConfigError for flags --rig excludes; IoError /
/// FormatError naming the rig file and key.
std::vector<FrameRequest> resolve_rig_frames(const FrameOptions& options,
                                             const io::Rig& rig,
                                             int64_t budget_frames);

/// Frames of `first_image`'s size that fit the 3.5 GB feature budget.
int64_t frames_in_budget(const std::filesystem::path& first_image);

/// Fills `run` with the request's calibration and frames, the start (--init / --perturb-*),
/// the truth (the calibration when perturbed, or --gt) and the frames prepared at the start with
/// a progress bar, warning about each rejected one (`command` names the warnings).
/// @throws ConfigError for a bad start; Error when no frame is usable (exit 1; nothing written).
/// `progress` false: no progress bar (cameras prepared in parallel), warnings still printed.
StartPose prepare_run(const FrameRequest& request,
                      const StartOptions& start,
                      const std::string& gt,
                      const refine::PrepareOptions& options,
                      const std::string& command,
                      refine::RefineRun* run,
                      bool progress = true);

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
/// Their defaults are refine::SolveOptions', in the flags' units.
struct BoundOptions {
  double t_cm = refine::SolveOptions{}.bound_translation_m * 100.0;
  double r_deg = refine::SolveOptions{}.bound_rotation_rad * 180.0 / M_PI;
};

void add_bound_options(CLI::App* cmd, BoundOptions* options);

/// Sets solve's bounds. @throws ConfigError naming the flag, its value and the range accepted.
void apply_bound_options(const BoundOptions& options, refine::SolveOptions* solve);

}  // namespace calibformer::cli
