#pragma once
/// @file Outputs of a refinement: calib.txt, result.json, report.md and overlays (docs/refine.md).
#include <filesystem>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibformer/data/kitti_calib.h"
#include "calibformer/refine/frames.h"
#include "calibformer/refine/refiner.h"

namespace calibformer::refine {

/// Everything a refinement's outputs say.
struct RefineRun {
  data::KittiCalib calib;                 ///< the input calibration (format, projections)
  std::string start_source;               ///< where T_start came from, in words
  std::optional<geometry::Pose> T_gt;     ///< the truth, when known
  /// With --perturb-*: the deviation's per-axis range and seed, to repeat the trial.
  struct Perturbation {
    double t_cm = 0.0, r_deg = 0.0;
    uint64_t seed = 0;
  };
  std::optional<Perturbation> perturbation;
  std::vector<FrameSource> sources;       ///< the frames asked for
  PreparedFrames prepared;                ///< what became of them (rejections, motion)
  SolveOptions solve;
  bool deskew = true;
  bool keep_compensated = true;           ///< --deskew auto (PrepareOptions::keep_compensated)
  RefineResult result;
  double prepare_s = 0.0;                 ///< reading, features and motion, wall time [s]
  double total_s = 0.0;                   ///< the whole command [s]
};

/// result.json's object (keys in docs/refine.md).
nlohmann::ordered_json refine_result_json(const RefineRun& run);

/// The calibration file of the result, in the input's format (a raw calibration folder is
/// written in the odometry format): "odometry" or "object".
std::string output_calib_format(const data::KittiCalib& calib);

/// Writes calib.txt, result.json (`result`), report.md and the overlay PNGs into `dir`. A
/// non-empty `preamble` (markdown with its own title) heads report.md, and the refinement's
/// report follows as its section.
void write_refine_outputs(const std::filesystem::path& dir, const RefineRun& run,
                          const nlohmann::ordered_json& result, const std::string& preamble = "");

}  // namespace calibformer::refine
