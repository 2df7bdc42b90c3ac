#pragma once
/// @file Evaluation reports: metrics.json, per_frame.csv, table.md (the paper's Table I layout),
/// error histograms and qualitative overlays. Every file is written atomically.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "calibformer/dataset/kitti_dataset.h"
#include "calibformer/eval/evaluator.h"
#include "calibformer/geometry/pose_error.h"

namespace calibformer::eval {

/// Aggregate metrics of one set of per-frame errors.
struct Metrics {
  geometry::ErrorSummary summary;
  double success_1cm_01deg = 0.0;  ///< fraction with l2 <= 1 cm and geodesic <= 0.1 deg
  double success_2cm_02deg = 0.0;
  double success_5cm_05deg = 0.0;
  double projection_ms = 0.0;  ///< mean latency per frame [ms]
  double network_ms = 0.0;
  double solve_ms = 0.0;
  double total_ms = 0.0;
  /// Means over the frames with matched cells of FrameResult::match (model block only).
  int64_t match_frames = 0;
  double match_error_rms_cells = 0.0;
  double match_truth_rms_cells = 0.0;
  /// match_error_rms_cells / match_truth_rms_cells (0 without matched cells).
  double match_error_ratio() const {
    return match_truth_rms_cells > 0 ? match_error_rms_cells / match_truth_rms_cells : 0.0;
  }
};

/// Metrics of the model's errors (`initial == false`) or of the initial deviation (`true`, whose
/// latencies are 0: nothing is computed).
Metrics compute_metrics(const std::vector<FrameResult>& frames, bool initial);

/// What produced a report (goes into metrics.json "run" and the table caption).
struct RunInfo {
  std::string checkpoint, data, preset, split, device, perturbations;
  std::string config_yaml;          ///< effective config of the checkpoint
  std::string dataset_description;  ///< e.g. "KITTI odometry sequence 00 (4541 frames)"
  int64_t iterations = 1, batch_size = 1;
  int64_t image_offset = 0;           ///< EvalOptions::image_offset (0: the true image-scan pairs)
  int64_t image_sequence_offset = 0;  ///< EvalOptions::image_sequence_offset
  std::string flow_solve = "off";     ///< to_string(EvalOptions::flow_solve)
  int64_t hypotheses = 1;             ///< EvalOptions::hypotheses
  double hypothesis_t_cm = 0.0, hypothesis_r_deg = 0.0;  ///< their range (with hypotheses > 1)
  int64_t feature_stride = 8;  ///< stride of the correlation's cells [network px]
  double cell_width_px = 0.0, cell_height_px = 0.0;  ///< one cell in original image pixels
  double max_translation_m = 0.5;  ///< deviation range the test deviations were drawn from
  double max_rotation_deg = 5.0;
};

/// metrics.json text: the model's block at the top level, "initial" and "run".
std::string metrics_json(const std::vector<FrameResult>& frames, const RunInfo& run);

/// per_frame.csv text: one row per frame, initial and model errors, T_est (t [m], q wxyz).
std::string per_frame_csv(const std::vector<FrameResult>& frames);

/// table.md text: our rows (initial deviation, this model) and the paper's rows of Table I for
/// the matching deviation setting (Table IV for the "raw" preset at +-0.5 m, +-5 deg).
std::string table_markdown(const std::vector<FrameResult>& frames,
                           const RunInfo& run,
                           const std::string& model_name = "This model");

struct ReportOptions {
  int64_t num_overlays = 3;  ///< qualitative frames, evenly spaced; 0 = none
  int histogram_bins = 30;
};

/// Writes metrics.json, per_frame.csv, table.md, histogram_translation.png,
/// histogram_rotation.png and overlay_<seq>_<frame>.png into `out_dir`.
/// @throws IoError when a file cannot be written.
void write_report(const std::filesystem::path& out_dir,
                  const std::vector<FrameResult>& frames,
                  const RunInfo& run,
                  const dataset::KittiDataset& dataset,
                  const ReportOptions& options = {});

}  // namespace calibformer::eval
