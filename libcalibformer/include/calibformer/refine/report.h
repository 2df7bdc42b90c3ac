#pragma once
/// @file Outputs of a refinement: calib.txt, result.json, report.md and overlays (docs/refine.md).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibformer/camera/camera.h"
#include "calibformer/io/camera_calib.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/io/rig.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/refiner.h"

namespace calibformer::refine {

/// Per-axis JSON of a camera-frame translation [m] as {"x", "y", "z"} in cm, and of rotation
/// angles [rad] as {"roll", "pitch", "yaw"} in degrees.
nlohmann::ordered_json axes_cm(const Eigen::Vector3d& t_m);
nlohmann::ordered_json axes_deg(const Eigen::Vector3d& r_rad);

/// What became of the refined estimate, for a one-line summary: "" when it is the result,
/// " (worse: the start is kept)", or " (not determined: the start is kept)".
const char* outcome_note(const RefineResult& result);

/// Everything a refinement's outputs say.
struct RefineRun {
  io::KittiCalib calib;   ///< the input calibration (format, projections)
  camera::Camera camera;  ///< the frames' camera (a pinhole for KITTI files)
  /// The input when it was a camera file: the result is written in its format too.
  std::optional<io::CameraCalib> camera_file;
  std::filesystem::path calib_file;  ///< the input calibration's path
  std::string start_source;          ///< where T_start came from, in words
  /// --images/--scans: how the frames were paired and the largest image-scan gap [ms].
  std::string pairing;
  double largest_pair_gap_ms = 0.0;
  std::optional<geometry::Pose> T_gt;  ///< the truth, when known
  /// With --perturb-*: the deviation's per-axis range and seed, to repeat the trial.
  struct Perturbation {
    double t_cm = 0.0, r_deg = 0.0;
    uint64_t seed = 0;
  };
  std::optional<Perturbation> perturbation;
  std::vector<FrameSource> sources;  ///< the frames asked for
  PreparedFrames prepared;           ///< what became of them (rejections, motion)
  PrepareOptions prepare;            ///< how the frames were prepared (deskew mode)
  SolveOptions solve;
  RefineResult result;
  double prepare_s = 0.0;  ///< reading, features and motion, wall time [s]
  double total_s = 0.0;    ///< the whole command [s]
};

/// result.json's object (keys in docs/refine.md).
nlohmann::ordered_json refine_result_json(const RefineRun& run);

/// The calibration file of the result, in the input's format (a raw calibration folder is
/// written in the odometry format): "odometry" or "object".
std::string output_calib_format(const io::KittiCalib& calib);

/// The result as a one-camera rig (io/rig.h): the run's camera inline with T_cam_lidar, the
/// first frame's image and scan folders, its scan format and elevation offset.
io::Rig result_rig(const RefineRun& run, const geometry::Pose& T_cam_lidar);

/// Writes the result's calibration into `dir`: in the input's format (calib.txt for a KITTI
/// file or a KITTI-360 perspective.txt; a camera file under its own name, with T_cam_lidar) and
/// always as rig.yaml. Returns the file names written.
std::vector<std::string> write_result_calibrations(const std::filesystem::path& dir,
                                                   const RefineRun& run,
                                                   const geometry::Pose& T_cam_lidar);

/// Writes the calibration files (write_result_calibrations), result.json (`result`),
/// report.md and the overlay PNGs into `dir`. A
/// non-empty `preamble` (markdown with its own title) heads report.md, and the refinement's
/// report follows as its section.
void write_refine_outputs(const std::filesystem::path& dir,
                          const RefineRun& run,
                          const nlohmann::ordered_json& result,
                          const std::string& preamble = "");

}  // namespace calibformer::refine
