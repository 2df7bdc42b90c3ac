#pragma once
/// @file Writes synthetic sequences in the KITTI odometry layout:
///   DIR/sequences/NN/{image_2/000000.png, velodyne/000000.bin, calib.txt, times.txt}
///   DIR/poses/NN.txt, DIR/synth.json (parameters and each sequence's true T_cam_lidar).
/// Every file is written atomically (temporary + rename). A frame whose PNG and BIN both exist
/// is skipped, so re-running after a kill resumes and gives the same bytes as one full run.
#include <cstdint>
#include <filesystem>
#include <string>

#include "calibformer/synth/synth_config.h"

namespace calibformer::synth {

/// What a run did.
struct SynthSummary {
  int64_t frames_rendered = 0;
  int64_t frames_skipped = 0;  ///< already complete from an earlier run
  int64_t points_written = 0;  ///< LiDAR points in the rendered frames
  double seconds = 0.0;        ///< wall time of the run
};

/// The synth.json text of a configuration (parameters, seed, every sequence's true mount).
std::string format_synth_json(const SynthConfig& config);

/// Generates (or completes) the dataset in `out_dir`.
/// @param progress draw a progress bar on stderr
/// @throws ConfigError for an invalid config, or when out_dir/synth.json exists and describes
///         a different dataset; IoError when a file cannot be written.
SynthSummary write_synth_dataset(const SynthConfig& config,
                                 const std::filesystem::path& out_dir,
                                 bool progress = true);

/// "NN" folder name of a sequence; "NNNNNN" file stem of a frame.
std::string sequence_name(int64_t sequence);
std::string frame_name(int64_t frame);

}  // namespace calibformer::synth
