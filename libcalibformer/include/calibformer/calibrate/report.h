#pragma once
/// @file Outputs of `calibformer calibrate`: calib.txt, result.json (refine's keys plus `stages`),
/// report.md with the stage table and overlays (docs/calibrate.md).
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calibformer/calibrate/calibrate.h"
#include "calibformer/refine/report.h"

namespace calibformer::calibrate {

/// Where the network stages came from (result.json "network").
struct NetworkSource {
  bool shipped = false;  ///< the shipped default model (docs/models.md), verified when loaded
  std::string sha256;    ///< the shipped model's, as verified against its manifest; else empty
};

/// Everything a calibration's outputs say. `refine_run` carries the input, the frames, the
/// start (its result.T_start) and the truth, as for `refine`.
struct CalibrateRun {
  refine::RefineRun refine_run;
  CalibrateResult result;
  std::vector<std::string> checkpoints;
  NetworkSource network;
  std::string device;
};

/// Fills refine_run.result from `result` (the start, the result, the scores, kept_start,
/// sigma), so that refine's keys describe the whole pipeline.
void summarise_into_refine_run(CalibrateRun& run);

/// result.json's object: refine's keys, plus `stages`, `checkpoints`, `network` {checkpoint
/// (the stages' paths, comma-separated), shipped, sha256 (null unless shipped)}, `warnings`.
nlohmann::ordered_json calibrate_result_json(const CalibrateRun& run);

/// Writes calib.txt, result.json, report.md and overlays into `dir`.
void write_calibrate_outputs(const std::filesystem::path& dir, const CalibrateRun& run);

}  // namespace calibformer::calibrate
